#pragma once
// Typed access to a component's JSON configuration, with errors that name the JSON path.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

namespace maf {

using json = nlohmann::json;

/// A configuration mistake: `path()` is the JSON path (e.g. `agents[2].params.config.delay`).
/// maf reports it before anything starts and exits with status 2.
class config_error : public std::runtime_error {
public:
    config_error(std::string path, const std::string& message);
    [[nodiscard]] const std::string& path() const noexcept { return path_; }

private:
    std::string path_;
};

/// Short human description of a JSON value's type and content, for error messages ("string \"abc\"").
[[nodiscard]] std::string describe(const json& value);

/// Parses JSON text as maf reads its files: at most 64 levels of arrays and objects (deeper overflowed the
/// parser's stack), and a mistake as a config_error saying `name`, the line and the column.
[[nodiscard]] json parse_json_text(const std::string& text, const std::string& name);

/// Reads and parses a JSON file of at most 64 MiB (so /dev/zero or a huge file is refused, not read for
/// ever), as parse_json_text does.
[[nodiscard]] json read_json_file(const std::filesystem::path& file);

/// The closest of `candidates` to `word` if it is close enough to be a likely typo, else empty.
[[nodiscard]] std::string closest_match(std::string_view word, const std::vector<std::string>& candidates);

/// The wording of a config value's type in errors and in `maf plugins --details`: "a number", "a string" ...
template <class T>
[[nodiscard]] constexpr std::string_view config_type_name() {
    if constexpr (std::is_same_v<T, bool>) {
        return "a boolean";
    } else if constexpr (std::is_integral_v<T> && std::is_unsigned_v<T>) {
        return "a non-negative integer";
    } else if constexpr (std::is_integral_v<T>) {
        return "an integer";
    } else if constexpr (std::is_floating_point_v<T>) {
        return "a number";
    } else if constexpr (std::is_same_v<T, std::string>) {
        return "a string";
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
        return "an array of strings";
    } else {
        return "a JSON value";
    }
}

/// One key of a class's config, declared once. The reader of a class that declares its keys checks every read
/// against them (a read of an undeclared key, or with another type or default, is a std::logic_error: a bug
/// of the class), and `maf plugins --details` lists them, so the two cannot drift apart.
struct config_key {
    std::string name;   ///< dotted below nested objects: "initial_position.uniform.seed"
    std::string type;   ///< as config errors word it: "a number", or free text for an object or a list
    json fallback;      ///< the default the reads must use; null: none that is a constant
    std::string shown;  ///< the default as listed: "0.35", "required", "the run's seed", "none"
    std::string doc;    ///< one line
};

/// The keys a class declares, in the order `maf plugins --details` lists them (`static config_keys
/// config_keys();` on the class, which the registry picks up).
using config_keys = std::vector<config_key>;

/// A default as `maf plugins --details` shows it: strings bare, 100.0 as 100.
[[nodiscard]] std::string shown_default(const json& value);

/// A key with a constant default.
template <class T>
[[nodiscard]] config_key key_of(std::string name, const T& fallback, std::string doc) {
    json value = fallback;
    std::string shown = shown_default(value);
    return {std::move(name), std::string(config_type_name<T>()), std::move(value), std::move(shown), std::move(doc)};
}

/// A key without which the config is an error.
template <class T>
[[nodiscard]] config_key required_key(std::string name, std::string doc) {
    return {std::move(name), std::string(config_type_name<T>()), nullptr, "required", std::move(doc)};
}

/// A key whose type or default words cannot hold: an object, a list, a default that depends on the run.
[[nodiscard]] config_key described_key(std::string name, std::string type, std::string shown, std::string doc);

/// Reads one JSON object. Every key a component asks for (present or not) becomes a known key;
/// `finish()` then rejects the keys nobody asked for, suggesting the closest known one.
/// Child readers made by `object()` are finished together with their root.
class config_reader {
public:
    /// `node` must be an object or null (null reads as an empty object). `directory` is the folder of the
    /// experiment file the config came from (empty: the document had no file).
    config_reader(const json& node, std::string path, std::filesystem::path directory = {});

    /// Checks every later read of this reader and its children against `keys`, the declaration of `owner`
    /// (null: `owner` declares none, and reads are not checked).
    void declare(std::shared_ptr<const config_keys> keys, std::string owner);

    template <class T>
    [[nodiscard]] T required(std::string_view key) {
        check_declared(key, config_type_name<T>(), nullptr);
        const json* value = lookup(key);
        if (value == nullptr) {
            missing(key);
        }
        return convert<T>(*value, key);
    }

    /// Throws the config_error of a required `key` that is absent: "required key is missing", or, when the
    /// object has a key nobody asked for that is a likely typo of it, that key as unknown with "did you mean".
    [[noreturn]] void missing(std::string_view key) const;

    template <class T>
    [[nodiscard]] T optional(std::string_view key, T fallback) {
        if (tree_declares()) {
            const json fallback_json = fallback;
            check_declared(key, config_type_name<T>(), &fallback_json);
        }
        const json* value = lookup(key);
        return value == nullptr ? fallback : convert<T>(*value, key);
    }

    template <class T>
    [[nodiscard]] std::optional<T> maybe(std::string_view key) {
        check_declared(key, config_type_name<T>(), nullptr, false);
        const json* value = lookup(key);
        if (value == nullptr) {
            return std::nullopt;
        }
        return convert<T>(*value, key);
    }

    /// A number that must be > 0 (delays, periods, rates).
    [[nodiscard]] double positive(std::string_view key, double fallback);

    /// Reader for a nested object; a missing key reads as an empty object.
    [[nodiscard]] config_reader object(std::string_view key);

    /// Throws a config_error at `key` unless `condition` holds.
    void check(bool condition, std::string_view key, const std::string& message) const;

    /// Marks `key` as known and returns it raw (nullptr when absent).
    [[nodiscard]] const json* raw(std::string_view key) {
        check_declared(key, {}, nullptr, false);
        return lookup(key);
    }
    /// Every key of this object present in the file, sorted; listing them makes none of them known.
    [[nodiscard]] std::vector<std::string> keys() const;
    /// The folder of the experiment file (where files its config names are looked for); empty: none.
    [[nodiscard]] const std::filesystem::path& directory() const noexcept;

    [[nodiscard]] std::string path_of(std::string_view key) const;
    [[nodiscard]] const std::string& path() const noexcept;

    /// Rejects unknown keys in this reader and in every child reader made from it.
    void finish() const;

private:
    struct node;
    struct tree;
    config_reader(std::shared_ptr<tree> tree, node* n);

    const json* lookup(std::string_view key);
    [[nodiscard]] bool tree_declares() const noexcept;
    /// Against the declaration, if any: `type` (empty: any), the default `fallback` (nullptr: a read without
    /// one, which must be `required` unless `required` is false).
    void check_declared(std::string_view key, std::string_view type, const json* fallback, bool required = true) const;

    template <class T>
    T convert(const json& value, std::string_view key) const {
        check_type(value, key, config_type_name<T>(), accepts<T>(value));
        if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
            // 1e30 or 3e19 as a seed would otherwise wrap to one value, silently.
            check_integer_range(value, key, static_cast<long double>(std::numeric_limits<T>::min()),
                                static_cast<long double>(std::numeric_limits<T>::max()));
        } else if constexpr (std::is_floating_point_v<T>) {
            check_magnitude(value, key);
        }
        return value.get<T>();
    }

    template <class T>
    static bool accepts(const json& v) {
        if constexpr (std::is_same_v<T, bool>) {
            return v.is_boolean();
        } else if constexpr (std::is_integral_v<T> && std::is_unsigned_v<T>) {
            return v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0) ||
                   (v.is_number_float() && is_whole(v.get<double>()) && v.get<double>() >= 0);
        } else if constexpr (std::is_integral_v<T>) {
            return v.is_number_integer() || (v.is_number_float() && is_whole(v.get<double>()));
        } else if constexpr (std::is_floating_point_v<T>) {
            return v.is_number();
        } else if constexpr (std::is_same_v<T, std::string>) {
            return v.is_string();
        } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
            if (!v.is_array()) {
                return false;
            }
            for (const auto& e : v) {
                if (!e.is_string()) {
                    return false;
                }
            }
            return true;
        } else {
            return true;
        }
    }

    static bool is_whole(double d);
    void check_integer_range(const json& value, std::string_view key, long double min, long double max) const;
    /// No quantity maf reads (positions, delays in ms, degrees, gains) is beyond 1e12: a larger one is a typo or
    /// an attack, and turned into nanoseconds or radians it overflows or becomes NaN.
    void check_magnitude(const json& value, std::string_view key) const;
    void check_type(const json& value, std::string_view key, std::string_view expected, bool ok) const;

    std::shared_ptr<tree> tree_;
    node* node_;
};

}  // namespace maf
