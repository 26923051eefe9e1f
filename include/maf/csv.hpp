#pragma once
// Small helpers for CSV records that pandas and numpy read without options.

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

}  // namespace maf
