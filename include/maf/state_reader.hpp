#pragma once
// A fast path for decoding a state from the bytes of its envelope, for the state types that hundreds of
// processes read every period.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace maf {

/// Whether an envelope's bytes are MessagePack: its map of two (type and state) starts with 0x82, where JSON
/// starts with '{' or a blank.
[[nodiscard]] inline bool is_msgpack_envelope(std::string_view bytes) noexcept {
    return !bytes.empty() && static_cast<unsigned char>(bytes.front()) == 0x82;
}

/// Reads a `T` straight from the bytes of its envelope (`{"type": ..., "state": {...}}`, JSON or MessagePack)
/// with nlohmann's SAX parser, without building a json value first: about 4 times faster for MessagePack, and a
/// quarter faster for JSON. A state type opts in with a nested `reader` deriving from `state_reader<T>` that
/// takes its fields; `codec_of<T>` then uses it before `from_json`. The fields it may take are numbers,
/// strings and arrays of numbers; anything it does not take (an unknown or missing field, a nested object, the
/// wrong type name, bad bytes) makes `read` return null, and the caller falls back on `from_json`, which
/// reads the value or names what is wrong with it. So the reader need not check anything `from_json` checks.
template <class T>
class state_reader : public nlohmann::json_sax<nlohmann::json> {
public:
    using json = nlohmann::json;

    /// The state in `bytes` (JSON or MessagePack, see is_msgpack_envelope), or null.
    template <class Reader>
    [[nodiscard]] static std::shared_ptr<const void> read(std::string_view bytes) {
        Reader reader;
        state_reader& r = reader;
        const bool parsed =
            json::sax_parse(bytes.begin(), bytes.end(), &r,
                            is_msgpack_envelope(bytes) ? json::input_format_t::msgpack : json::input_format_t::json);
        if (!parsed || !r.typed_ || !r.stated_ || r.depth_ != 0 || !r.complete()) {
            return nullptr;
        }
        return std::make_shared<const T>(std::move(r.state));
    }

protected:
    /// A number field of the state.
    virtual bool number(std::string_view key, double value) = 0;
    /// A string field of the state.
    virtual bool text(std::string_view key, std::string& value) = 0;
    /// The start of an array field; its elements come to `element`.
    virtual bool array(std::string_view key) = 0;
    /// A number in the array field `key`.
    virtual bool element(std::string_view key, double value) = 0;
    /// True once every field `from_json` needs was read.
    [[nodiscard]] virtual bool complete() const = 0;

    T state{};

public:
    // nlohmann's SAX interface, as the parser calls it.
    bool null() final { return false; }
    bool boolean(bool /*value*/) final { return false; }
    bool number_integer(number_integer_t v) final { return value_number(static_cast<double>(v)); }
    bool number_unsigned(number_unsigned_t v) final { return value_number(static_cast<double>(v)); }
    bool number_float(number_float_t v, const string_t& /*text*/) final { return value_number(v); }
    bool string(string_t& v) final {
        if (depth_ == 1 && key_ == "type") {
            typed_ = v == T::type_name;
            return typed_;
        }
        return depth_ == 2 && text(key_, v);
    }
    bool binary(binary_t& /*value*/) final { return false; }
    bool start_object(std::size_t /*elements*/) final {
        if (depth_ == 1 && key_ != "state") {
            return false;
        }
        stated_ = stated_ || depth_ == 1;
        return ++depth_ <= 2;
    }
    bool key(string_t& k) final {
        key_ = k;
        return depth_ == 2 || k == "type" || k == "state";
    }
    bool end_object() final {
        --depth_;
        return true;
    }
    bool start_array(std::size_t /*elements*/) final {
        if (depth_ != 2 || !array(key_)) {
            return false;
        }
        ++depth_;
        return true;
    }
    bool end_array() final {
        --depth_;
        return true;
    }
    bool parse_error(std::size_t /*position*/, const std::string& /*token*/,
                     const nlohmann::detail::exception& /*error*/) final {
        return false;
    }

private:
    bool value_number(double v) {
        if (depth_ == 2) {
            return number(key_, v);
        }
        return depth_ == 3 && element(key_, v);
    }

    std::string key_;
    int depth_ = 0;  // 1: the envelope, 2: the state, 3: an array field
    bool typed_ = false;
    bool stated_ = false;
};

}  // namespace maf
