#include "maf/config.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <list>
#include <set>

#include <fmt/format.h>

#include "maf/errors.hpp"

namespace maf {

namespace {

constexpr std::size_t max_json_file_bytes = std::size_t{64} << 20U;
constexpr int max_nesting = 64;

/// The deepest nesting of `text`'s arrays and objects is at most `max_nesting`: nlohmann's parser and the
/// values it makes recurse, and 100,000 levels overflowed the stack. Returns the byte where it is exceeded,
/// or npos. Brackets in strings do not count.
std::size_t too_deep(const std::string& text) {
    int depth = 0;
    bool in_string = false;
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (in_string) {
            if (c == '\\') {
                ++i;
            } else if (c == '"') {
                in_string = false;
            }
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            if (++depth > max_nesting) {
                return i;
            }
        } else if (c == ']' || c == '}') {
            --depth;
        }
    }
    return std::string::npos;
}

std::pair<std::size_t, std::size_t> line_and_column(const std::string& text, std::size_t byte) {
    std::size_t line = 1;
    std::size_t column = 1;
    for (std::size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
        if (text[i] == '\n') {
            ++line;
            column = 1;
        } else {
            ++column;
        }
    }
    return {line, column};
}

}  // namespace

json parse_json_text(const std::string& text, const std::string& name) {
    const auto invalid = [&](std::size_t byte, const std::string& why) {
        const auto [line, column] = line_and_column(text, byte);
        return config_error("", fmt::format("{}: invalid JSON at line {}, column {}: {}", name, line, column, why));
    };
    if (const auto deep = too_deep(text); deep != std::string::npos) {
        throw invalid(deep, fmt::format("arrays and objects nested deeper than {} levels", max_nesting));
    }
    try {
        return json::parse(text);
    } catch (const json::parse_error& e) {
        std::string what = e.what();
        if (const auto colon = what.find(": "); colon != std::string::npos) {
            what = what.substr(colon + 2);  // drop nlohmann's "[json.exception...] parse error at ..." prefix
        }
        throw invalid(e.byte, what);
    } catch (const json::exception& e) {  // a number too large for a double (1e309), say
        throw config_error("", fmt::format("{}: invalid JSON: {}", name, e.what()));
    }
}

json read_json_file(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        throw config_error("", fmt::format("cannot read {}: {}", file.string(), errno_text(errno)));
    }
    // In chunks, up to the limit: /dev/zero or a huge file is refused, not read forever.
    std::string text;
    std::array<char, 1U << 16U> chunk{};
    while (in.read(chunk.data(), chunk.size()) || in.gcount() > 0) {
        text.append(chunk.data(), static_cast<std::size_t>(in.gcount()));
        if (text.size() > max_json_file_bytes) {
            throw config_error("", fmt::format("{} is larger than {} MiB: not a maf JSON file", file.string(),
                                               max_json_file_bytes >> 20U));
        }
    }
    return parse_json_text(text, file.string());
}

config_error::config_error(std::string path, const std::string& message)
    : std::runtime_error(path.empty() ? message : path + ": " + message), path_(std::move(path)) {}

std::string describe(const json& value) {
    switch (value.type()) {
        case json::value_t::null:
            return "null";
        case json::value_t::boolean:
            return fmt::format("boolean {}", value.get<bool>());
        case json::value_t::string:
            return fmt::format("string {}", value.dump());
        case json::value_t::number_integer:
        case json::value_t::number_unsigned:
        case json::value_t::number_float:
            return fmt::format("number {}", value.dump());
        case json::value_t::array:
            return fmt::format("an array of {} elements", value.size());
        case json::value_t::object:
            return "an object";
        default:
            return "a binary value";
    }
}

namespace {

std::size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) {
        row[j] = j;
    }
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diagonal = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                              std::tolower(static_cast<unsigned char>(b[j - 1]));
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
            diagonal = up;
        }
    }
    return row[b.size()];
}

}  // namespace

std::string closest_match(std::string_view word, const std::vector<std::string>& candidates) {
    std::string best;
    std::size_t best_distance = std::max<std::size_t>(2, word.size() / 4) + 1;  // a typo, not another word
    for (const auto& c : candidates) {
        const std::size_t d = edit_distance(word, c);
        if (d < best_distance) {
            best_distance = d;
            best = c;
        }
    }
    return best;
}

namespace {

bool is_whole_number(double d) {
    return std::isfinite(d) && std::floor(d) == d && std::abs(d) < 1e15;
}

/// `key` below the dotted path `parent`.
std::string dotted(const std::string& parent, std::string_view key) {
    return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

}  // namespace

std::string shown_default(const json& value) {
    if (value.is_string()) {
        return value.get<std::string>();
    }
    if (value.is_number_float() && is_whole_number(value.get<double>())) {
        return fmt::format("{:.0f}", value.get<double>());
    }
    return value.dump();
}

config_key described_key(std::string name, std::string type, std::string shown, std::string doc) {
    return {std::move(name), std::move(type), nullptr, std::move(shown), std::move(doc)};
}

struct config_reader::node {
    const json* value;
    std::string path;
    std::set<std::string, std::less<>> known;
    std::string relative;  ///< dotted from the root reader, as declarations name keys
};

struct config_reader::tree {
    std::list<node> nodes;  // a list keeps node addresses stable
    std::filesystem::path directory;
    std::shared_ptr<const config_keys> keys;
    std::string owner;
};

void config_reader::declare(std::shared_ptr<const config_keys> keys, std::string owner) {
    tree_->keys = std::move(keys);
    tree_->owner = std::move(owner);
}

bool config_reader::tree_declares() const noexcept {
    return tree_->keys != nullptr;
}

void config_reader::check_declared(std::string_view key, std::string_view type, const json* fallback,
                                   bool required) const {
    if (!tree_declares()) {
        return;
    }
    const std::string name = dotted(node_->relative, key);
    const auto& keys = *tree_->keys;
    const auto it = std::find_if(keys.begin(), keys.end(), [&](const config_key& k) { return k.name == name; });
    const auto bug = [&](const std::string& what) {
        return std::logic_error(fmt::format("{} reads its config key \"{}\" {}; declare it in its config_keys()",
                                            tree_->owner, name, what));
    };
    if (it == keys.end()) {
        throw bug("without declaring it");
    }
    // A generic read ("a JSON value") takes any declared type; "an integer" matches "an integer, or [n, n]".
    if (!type.empty() && type != config_type_name<json>() && !it->type.starts_with(type)) {
        throw bug(fmt::format("as {}, declared as {}", type, it->type));
    }
    if (fallback != nullptr && !it->fallback.is_null() && *fallback != it->fallback) {
        throw bug(fmt::format("with the default {}, declared as {}", fallback->dump(), it->fallback.dump()));
    }
    if (fallback == nullptr && required && it->shown != "required") {
        throw bug(fmt::format("as required, declared with the default {}", it->shown));
    }
    if (fallback != nullptr && it->shown == "required") {
        throw bug("with a default, declared as required");
    }
}

config_reader::config_reader(const json& n, std::string path, std::filesystem::path directory)
    : tree_(std::make_shared<tree>()) {
    tree_->directory = std::move(directory);
    if (!n.is_null() && !n.is_object()) {
        throw config_error(path, "expected an object, found " + describe(n));
    }
    node_ = &tree_->nodes.emplace_back(node{&n, std::move(path), {}, {}});
}

config_reader::config_reader(std::shared_ptr<tree> t, node* n) : tree_(std::move(t)), node_(n) {}

std::vector<std::string> config_reader::keys() const {
    std::vector<std::string> out;
    if (node_->value->is_object()) {
        for (const auto& [key, unused] : node_->value->items()) {
            out.push_back(key);
        }
    }
    return out;
}

const std::filesystem::path& config_reader::directory() const noexcept {
    return tree_->directory;
}

const std::string& config_reader::path() const noexcept {
    return node_->path;
}

std::string config_reader::path_of(std::string_view key) const {
    return dotted(node_->path, key);
}

const json* config_reader::lookup(std::string_view key) {
    node_->known.emplace(key);
    if (!node_->value->is_object()) {
        return nullptr;
    }
    const auto it = node_->value->find(key);
    return it == node_->value->end() ? nullptr : &*it;
}

bool config_reader::is_whole(double d) {
    return std::isfinite(d) && std::floor(d) == d;
}

void config_reader::check_integer_range(const json& value, std::string_view key, long double min,
                                        long double max) const {
    const long double v = value.is_number_unsigned()  ? static_cast<long double>(value.get<std::uint64_t>())
                          : value.is_number_integer() ? static_cast<long double>(value.get<std::int64_t>())
                                                      : static_cast<long double>(value.get<double>());
    if (v < min || v > max) {
        throw config_error(path_of(key), fmt::format("{} is out of range: expected an integer from {:.0Lf} to {:.0Lf}",
                                                     describe(value), min, max));
    }
}

void config_reader::check_magnitude(const json& value, std::string_view key) const {
    constexpr double largest = 1e12;
    const double v = value.get<double>();
    if (!(std::abs(v) <= largest)) {
        throw config_error(path_of(key), fmt::format("{} is out of range: no number maf reads is beyond ±{:g}",
                                                     describe(value), largest));
    }
}

void config_reader::check_type(const json& value, std::string_view key, std::string_view expected, bool ok) const {
    if (!ok) {
        throw config_error(path_of(key), fmt::format("expected {}, found {}", expected, describe(value)));
    }
}

void config_reader::check(bool condition, std::string_view key, const std::string& message) const {
    if (!condition) {
        throw config_error(path_of(key), message);
    }
}

double config_reader::positive(std::string_view key, double fallback) {
    const double v = optional<double>(key, fallback);
    check(v > 0, key, fmt::format("must be greater than 0, found {}", v));
    return v;
}

config_reader config_reader::object(std::string_view key) {
    static const json empty = json::object();
    check_declared(key, {}, nullptr, false);
    const json* value = lookup(key);
    if (value != nullptr && !value->is_object()) {
        throw config_error(path_of(key), "expected an object, found " + describe(*value));
    }
    const std::string path = path_of(key);
    for (node& existing : tree_->nodes) {
        if (existing.path == path) {  // asked for again: the known keys accumulate in one node
            return config_reader(tree_, &existing);
        }
    }
    node& child =
        tree_->nodes.emplace_back(node{value == nullptr ? &empty : value, path, {}, dotted(node_->relative, key)});
    return config_reader(tree_, &child);
}

void config_reader::missing(std::string_view key) const {
    std::vector<std::string> unasked;
    if (node_->value->is_object()) {
        for (const auto& [k, unused] : node_->value->items()) {
            if (!node_->known.contains(k)) {
                unasked.push_back(k);
            }
        }
    }
    const std::string typo = closest_match(key, unasked);
    if (!typo.empty()) {
        throw config_error(path_of(typo),
                           fmt::format("unknown key \"{}\"; did you mean \"{}\"? (a required key)", typo, key));
    }
    throw config_error(path_of(key), "required key is missing");
}

void config_reader::finish() const {
    for (const node& n : tree_->nodes) {
        if (!n.value->is_object()) {
            continue;
        }
        for (const auto& [key, unused] : n.value->items()) {
            if (n.known.contains(key)) {
                continue;
            }
            std::vector<std::string> known(n.known.begin(), n.known.end());
            const std::string suggestion = closest_match(key, known);
            std::string message = suggestion.empty()
                                      ? fmt::format("unknown key \"{}\"", key)
                                      : fmt::format("unknown key \"{}\"; did you mean \"{}\"?", key, suggestion);
            if (suggestion.empty() && !known.empty()) {
                message += fmt::format(" (known keys: {})", fmt::join(known, ", "));
            }
            if (tree_declares()) {
                message += fmt::format("; `maf plugins --details {}` lists every key", tree_->owner);
            }
            throw config_error(dotted(n.path, key), message);
        }
    }
}

}  // namespace maf
