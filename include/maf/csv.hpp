#pragma once
// Small helpers for records: CSV that pandas and numpy read without options, and file names.

#include <string>
#include <string_view>

namespace maf {

/// `field` as one CSV field (RFC 4180): quoted when it holds a comma, quote or line break.
[[nodiscard]] inline std::string csv_field(std::string_view field) {
    if (field.find_first_of(",\"\r\n") == std::string_view::npos) {
        return std::string(field);
    }
    std::string out = "\"";
    for (const char c : field) {
        if (c == '"') {
            out += '"';
        }
        out += c;
    }
    out += '"';
    return out;
}

/// The characters a record's file name keeps: ASCII letters, digits, '.', '-' and '_'.
[[nodiscard]] constexpr bool is_file_name_char(char c) noexcept {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '-' ||
           c == '_';
}

/// The file name an agent's records get: its id with every character `is_file_name_char` refuses replaced by
/// '_' (a CFDrone2D's id is a URI such as udp://127.0.0.1:19850).
[[nodiscard]] inline std::string file_stem(std::string_view agent_id) {
    std::string out(agent_id);
    for (char& c : out) {
        if (!is_file_name_char(c)) {
            c = '_';
        }
    }
    return out;
}

}  // namespace maf
