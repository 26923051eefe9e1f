#include "crazyflie/crtp.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

namespace maf::crazyflie {

namespace {

constexpr std::uint8_t link_bits = 0x0C;  // cflib sets bits 3-2 on everything it sends

std::string name_of(const packet& p) {
    return fmt::format("port {} channel {}", p.port, p.channel);
}

void expect(const packet& p, std::uint8_t port, std::uint8_t channel, const char* what) {
    if (!p.is(port, channel)) {
        throw crtp_error(fmt::format("{}: expected port {} channel {}, found {}", what, port, channel, name_of(p)));
    }
}

}  // namespace

std::vector<std::uint8_t> packet::bytes() const {
    std::vector<std::uint8_t> out;
    out.reserve(payload.size() + 1);
    out.push_back(static_cast<std::uint8_t>((port & 0x0FU) << 4U | link_bits | (channel & 0x03U)));
    out.insert(out.end(), payload.begin(), payload.end());
    return out;
}

packet packet::parse(std::span<const std::uint8_t> bytes) {
    if (bytes.empty()) {
        throw crtp_error("CRTP packet: empty, expected a header byte");
    }
    if (bytes.size() > max_payload + 1) {
        throw crtp_error(fmt::format("CRTP packet: {} bytes, at most {} allowed", bytes.size(), max_payload + 1));
    }
    packet p;
    p.port = static_cast<std::uint8_t>(bytes[0] >> 4U);
    p.channel = static_cast<std::uint8_t>(bytes[0] & 0x03U);
    p.payload.assign(bytes.begin() + 1, bytes.end());
    return p;
}

void reader::need(std::size_t n) const {
    if (left() < n) {
        throw crtp_error(fmt::format("{}: {} bytes, expected at least {}", what_, bytes_.size(), at_ + n));
    }
}

std::uint8_t reader::u8() {
    need(1);
    return bytes_[at_++];
}

std::uint16_t reader::u16() {
    need(2);
    const auto v = static_cast<std::uint16_t>(bytes_[at_] | bytes_[at_ + 1] << 8U);
    at_ += 2;
    return v;
}

std::uint32_t reader::u24() {
    need(3);
    const std::uint32_t v = bytes_[at_] | static_cast<std::uint32_t>(bytes_[at_ + 1]) << 8U |
                            static_cast<std::uint32_t>(bytes_[at_ + 2]) << 16U;
    at_ += 3;
    return v;
}

std::uint32_t reader::u32() {
    need(4);
    std::uint32_t v = 0;
    for (int k = 3; k >= 0; --k) {
        v = v << 8U | bytes_[at_ + static_cast<std::size_t>(k)];
    }
    at_ += 4;
    return v;
}

float reader::f32() {
    return std::bit_cast<float>(u32());
}

std::string reader::cstring() {
    const auto* begin = bytes_.data() + at_;
    const auto* end = bytes_.data() + bytes_.size();
    const auto* zero = std::find(begin, end, std::uint8_t{0});
    if (zero == end) {
        throw crtp_error(fmt::format("{}: a name without its terminating zero", what_));
    }
    std::string s(begin, zero);
    at_ += s.size() + 1;
    return s;
}

std::span<const std::uint8_t> reader::rest() {
    const auto out = bytes_.subspan(at_);
    at_ = bytes_.size();
    return out;
}

void reader::finish() const {
    if (left() != 0) {
        throw crtp_error(fmt::format("{}: {} bytes, expected {}", what_, bytes_.size(), at_));
    }
}

writer& writer::u8(std::uint8_t v) {
    bytes_.push_back(v);
    return *this;
}
writer& writer::u16(std::uint16_t v) {
    return u8(static_cast<std::uint8_t>(v)).u8(static_cast<std::uint8_t>(v >> 8U));
}
writer& writer::u24(std::uint32_t v) {
    return u8(static_cast<std::uint8_t>(v))
        .u8(static_cast<std::uint8_t>(v >> 8U))
        .u8(static_cast<std::uint8_t>(v >> 16U));
}
writer& writer::u32(std::uint32_t v) {
    return u16(static_cast<std::uint16_t>(v)).u16(static_cast<std::uint16_t>(v >> 16U));
}
writer& writer::f32(float v) {
    return u32(std::bit_cast<std::uint32_t>(v));
}
writer& writer::cstring(const std::string& s) {
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    return u8(0);
}
writer& writer::raw(std::span<const std::uint8_t> b) {
    bytes_.insert(bytes_.end(), b.begin(), b.end());
    return *this;
}
packet writer::to(std::uint8_t port, std::uint8_t channel) const {
    if (bytes_.size() > max_payload) {
        throw crtp_error(fmt::format("CRTP payload of {} bytes, at most {} allowed", bytes_.size(), max_payload));
    }
    return {port, channel, bytes_};
}

// ---- TOC -------------------------------------------------------------------------------------------

packet toc_info_request(std::uint8_t port) {
    return writer().u8(toc_info_v2).to(port, 0);
}
packet toc_item_request(std::uint8_t port, std::uint16_t id) {
    return writer().u8(toc_item_v2).u16(id).to(port, 0);
}

packet encode(std::uint8_t port, const toc_info& info) {
    writer w;
    w.u8(toc_info_v2).u16(info.count).u32(info.crc);
    if (port == ports::log) {
        w.u8(info.max_blocks).u8(info.max_ops);
    }
    return w.to(port, 0);
}

toc_info decode_toc_info(const packet& p) {
    if (p.channel != 0 || (p.port != ports::log && p.port != ports::param)) {
        throw crtp_error("TOC info: expected port 5 or 2 channel 0, found " + name_of(p));
    }
    reader r(p.payload, "TOC info");
    if (r.u8() != toc_info_v2) {
        throw crtp_error("TOC info: expected command 0x03");
    }
    toc_info info;
    info.count = r.u16();
    info.crc = r.u32();
    if (p.port == ports::log) {
        info.max_blocks = r.u8();
        info.max_ops = r.u8();
    }
    r.finish();
    return info;
}

packet encode(std::uint8_t port, const toc_item& item) {
    return writer().u8(toc_item_v2).u16(item.id).u8(item.type).cstring(item.group).cstring(item.name).to(port, 0);
}

std::optional<toc_item> decode_toc_item(const packet& p) {
    if (p.channel != 0 || (p.port != ports::log && p.port != ports::param)) {
        throw crtp_error("TOC item: expected port 5 or 2 channel 0, found " + name_of(p));
    }
    reader r(p.payload, "TOC item");
    if (r.u8() != toc_item_v2) {
        throw crtp_error("TOC item: expected command 0x02");
    }
    if (r.left() == 0) {
        return std::nullopt;
    }
    toc_item item;
    item.id = r.u16();
    item.type = r.u8();
    item.group = r.cstring();
    item.name = r.cstring();
    r.finish();
    return item;
}

// ---- Values ------------------------------------------------------------------------------------------

namespace {

/// `f` in IEEE binary16, as the firmware's FP16: too small flushes to zero, too large is infinity.
std::uint16_t half_of(float f) {
    const auto bits = std::bit_cast<std::uint32_t>(f);
    const auto sign = static_cast<std::uint16_t>((bits >> 16U) & 0x8000U);
    const int exponent = static_cast<int>((bits >> 23U) & 0xFFU) - 127 + 15;
    if (exponent <= 0) {
        return sign;
    }
    if (exponent >= 31) {
        return static_cast<std::uint16_t>(sign | 0x7C00U);
    }
    return static_cast<std::uint16_t>(sign | static_cast<unsigned>(exponent) << 10U | (bits & 0x7FFFFFU) >> 13U);
}

/// The binary16 `h` as a float (subnormals included).
float float_of_half(std::uint16_t h) {
    const float sign = (h & 0x8000U) != 0 ? -1.0F : 1.0F;
    const int exponent = (h >> 10U) & 0x1F;
    const auto mantissa = static_cast<float>(h & 0x3FFU);
    if (exponent == 0) {
        return sign * std::ldexp(mantissa, -24);
    }
    if (exponent == 31) {
        return mantissa == 0 ? sign * std::numeric_limits<float>::infinity() : std::numeric_limits<float>::quiet_NaN();
    }
    return sign * std::ldexp(1024.0F + mantissa, exponent - 25);
}

}  // namespace

value_kind log_value_kind(std::uint8_t type) noexcept {
    static constexpr std::array<value_kind, 9> kinds{value_kind::none, value_kind::u8,  value_kind::u16,
                                                     value_kind::u32,  value_kind::i8,  value_kind::i16,
                                                     value_kind::i32,  value_kind::f32, value_kind::f16};
    return type < kinds.size() ? kinds[type] : value_kind::none;
}

value_kind param_value_kind(std::uint8_t type) noexcept {
    static constexpr std::array<value_kind, 16> kinds{
        value_kind::i8,   value_kind::i16,  value_kind::i32,  value_kind::i64, value_kind::none, value_kind::f16,
        value_kind::f32,  value_kind::f64,  value_kind::u8,   value_kind::u16, value_kind::u32,  value_kind::u64,
        value_kind::none, value_kind::none, value_kind::none, value_kind::none};
    return kinds[type & 0x0FU];
}

std::size_t value_size(value_kind kind) noexcept {
    switch (kind) {
        case value_kind::u8:
        case value_kind::i8:
            return 1;
        case value_kind::u16:
        case value_kind::i16:
        case value_kind::f16:
            return 2;
        case value_kind::u32:
        case value_kind::i32:
        case value_kind::f32:
            return 4;
        case value_kind::u64:
        case value_kind::i64:
        case value_kind::f64:
            return 8;
        case value_kind::none:
            break;
    }
    return 0;
}

bool value_supported(value_kind kind) noexcept {
    return kind != value_kind::none && value_size(kind) <= 4;
}

double read_value(reader& r, value_kind kind) {
    switch (kind) {
        case value_kind::u8:
            return r.u8();
        case value_kind::u16:
            return r.u16();
        case value_kind::u32:
            return r.u32();
        case value_kind::i8:
            return static_cast<std::int8_t>(r.u8());
        case value_kind::i16:
            return static_cast<std::int16_t>(r.u16());
        case value_kind::i32:
            return static_cast<std::int32_t>(r.u32());
        case value_kind::f16:
            return float_of_half(r.u16());
        case value_kind::f32:
            return r.f32();
        default:
            throw crtp_error(fmt::format("a value of {} bytes is not supported", value_size(kind)));
    }
}

void write_value(writer& w, value_kind kind, double v) {
    const auto whole = std::isfinite(v) ? static_cast<std::int64_t>(std::clamp(v, -2147483648.0, 4294967295.0)) : 0;
    switch (kind) {
        case value_kind::u8:
        case value_kind::i8:
            w.u8(static_cast<std::uint8_t>(whole));
            break;
        case value_kind::u16:
        case value_kind::i16:
            w.u16(static_cast<std::uint16_t>(whole));
            break;
        case value_kind::u32:
        case value_kind::i32:
            w.u32(static_cast<std::uint32_t>(whole));
            break;
        case value_kind::f16:
            w.u16(half_of(static_cast<float>(v)));
            break;
        case value_kind::f32:
            w.f32(static_cast<float>(v));
            break;
        default:
            throw crtp_error(fmt::format("a value of {} bytes is not supported", value_size(kind)));
    }
}

// ---- Log ---------------------------------------------------------------------------------------------

packet encode(const log_request& r) {
    writer w;
    w.u8(r.command);
    switch (r.command) {
        case log_command::reset:
            break;
        case log_command::create_v2:
        case log_command::append_v2:
            w.u8(r.block);
            for (const auto& e : r.entries) {
                w.u8(static_cast<std::uint8_t>(e.type << 4U | e.type)).u16(e.id);
            }
            break;
        case log_command::start_v2:
            w.u8(r.block).u16(r.period_ms);
            break;
        case log_command::start:
            w.u8(r.block).u8(static_cast<std::uint8_t>(std::min(r.period_ms / 10, 255)));
            break;
        default:
            w.u8(r.block);
    }
    return w.to(ports::log, 1);
}

log_request decode_log_request(const packet& p) {
    expect(p, ports::log, 1, "log settings");
    reader r(p.payload, "log settings");
    log_request out;
    out.command = r.u8();
    switch (out.command) {
        case log_command::reset:
            break;
        case log_command::create_v2:
        case log_command::append_v2: {
            out.block = r.u8();
            std::size_t bytes = 0;
            while (r.left() > 0) {
                const std::uint8_t type = r.u8() & 0x0FU;
                const std::uint16_t id = r.u16();
                if (log_type_size(type) == 0) {
                    throw crtp_error(fmt::format("log settings: unknown log type {}", type));
                }
                bytes += log_type_size(type);
                out.entries.push_back({type, id});
            }
            if (bytes > 26) {
                throw crtp_error(fmt::format("log settings: a block of {} bytes, at most 26 fit", bytes));
            }
            break;
        }
        case log_command::start_v2:
            out.block = r.u8();
            out.period_ms = r.u16();
            break;
        case log_command::start:
            out.block = r.u8();
            out.period_ms = static_cast<std::uint16_t>(r.u8() * 10);
            break;
        case log_command::stop:
        case log_command::remove:
            out.block = r.u8();
            break;
        default:
            throw crtp_error(fmt::format("log settings: unknown command {:#04x}", out.command));
    }
    r.finish();
    return out;
}

packet encode(const log_reply& r) {
    return writer().u8(r.command).u8(r.block).u8(r.error).to(ports::log, 1);
}

log_reply decode_log_reply(const packet& p) {
    expect(p, ports::log, 1, "log reply");
    reader r(p.payload, "log reply");
    log_reply out{r.u8(), r.u8(), r.u8()};
    r.finish();
    return out;
}

packet encode(const log_data& d) {
    return writer().u8(d.block).u24(d.timestamp_ms & 0xFFFFFFU).raw(d.values).to(ports::log, 2);
}

log_data decode_log_data(const packet& p) {
    expect(p, ports::log, 2, "log data");
    reader r(p.payload, "log data");
    log_data out;
    out.block = r.u8();
    out.timestamp_ms = r.u24();
    const auto rest = r.rest();
    out.values.assign(rest.begin(), rest.end());
    return out;
}

// ---- Parameters ----------------------------------------------------------------------------------------

packet param_read_request(std::uint16_t id) {
    return writer().u16(id).to(ports::param, 1);
}

std::uint16_t decode_param_read_request(const packet& p) {
    expect(p, ports::param, 1, "param read");
    reader r(p.payload, "param read");
    const auto id = r.u16();
    r.finish();
    return id;
}

packet encode_param_read_reply(const param_value& v) {
    return writer().u16(v.id).u8(v.status).raw(v.value).to(ports::param, 1);
}

param_value decode_param_read_reply(const packet& p) {
    expect(p, ports::param, 1, "param read reply");
    reader r(p.payload, "param read reply");
    param_value out;
    out.id = r.u16();
    out.status = r.u8();
    const auto rest = r.rest();
    out.value.assign(rest.begin(), rest.end());
    return out;
}

packet param_write_request(std::uint16_t id, std::span<const std::uint8_t> value) {
    return writer().u16(id).raw(value).to(ports::param, 2);
}

param_value decode_param_write(const packet& p) {
    expect(p, ports::param, 2, "param write");
    reader r(p.payload, "param write");
    param_value out;
    out.id = r.u16();
    const auto rest = r.rest();
    out.value.assign(rest.begin(), rest.end());
    return out;
}

// ---- Commander -------------------------------------------------------------------------------------------

packet encode(const setpoint& s) {
    writer w;
    w.u8(s.type);
    if (s.type != setpoint_type::stop) {
        w.f32(s.a).f32(s.b).f32(s.c).f32(s.d);
    }
    return w.to(ports::setpoint, 0);
}

setpoint decode_setpoint(const packet& p) {
    expect(p, ports::setpoint, 0, "setpoint");
    reader r(p.payload, "setpoint");
    setpoint s;
    s.type = r.u8();
    if (s.type == setpoint_type::velocity_world || s.type == setpoint_type::hover ||
        s.type == setpoint_type::hover_legacy) {
        s.a = r.f32();
        s.b = r.f32();
        s.c = r.f32();
        s.d = r.f32();
    } else if (s.type != setpoint_type::stop) {
        throw crtp_error(fmt::format("setpoint: type {} is not stop (0), hover (5 or 10) or velocity (8)", s.type));
    }
    r.finish();
    return s;
}

setpoint hover_setpoint(std::uint8_t protocol, float vx, float vy, float yaw_rate, float z) {
    return protocol < first_protocol_with_hover ? setpoint{setpoint_type::hover_legacy, vx, vy, -yaw_rate, z}
                                                : setpoint{setpoint_type::hover, vx, vy, yaw_rate, z};
}

packet notify_setpoint_stop(std::uint32_t remain_valid_ms) {
    return writer().u8(0).u32(remain_valid_ms).to(ports::setpoint, 1);
}

packet encode(const high_level& h) {
    writer w;
    w.u8(h.command).u8(h.group_mask);
    if (h.command == high_level_command::takeoff_2 || h.command == high_level_command::land_2) {
        w.f32(h.height).f32(h.yaw).u8(h.use_current_yaw ? 1 : 0).f32(h.duration_s);
    }
    return w.to(ports::high_level, 0);
}

double planner_progress(double tau) noexcept {
    const double t = std::clamp(tau, 0.0, 1.0);
    const double t4 = t * t * t * t;
    return t4 * (35 - 84 * t + 70 * t * t - 20 * t * t * t);
}

packet emergency_stop_request() {
    return writer().u8(3).to(ports::localization, 1);
}

high_level decode_high_level(const packet& p) {
    expect(p, ports::high_level, 0, "high-level command");
    reader r(p.payload, "high-level command");
    high_level h;
    h.command = r.u8();
    h.group_mask = r.u8();
    if (h.command == high_level_command::takeoff_2 || h.command == high_level_command::land_2) {
        h.height = r.f32();
        h.yaw = r.f32();
        h.use_current_yaw = r.u8() != 0;
        h.duration_s = r.f32();
    } else if (h.command != high_level_command::stop) {
        throw crtp_error(fmt::format("high-level command: {} is not stop (3), takeoff_2 (7) or land_2 (8)", h.command));
    }
    r.finish();
    return h;
}

// ---- Connecting ----------------------------------------------------------------------------------------------

packet name_request() {
    return writer().u8(0).to(ports::link, 1);
}

packet name_reply(const std::string& name) {
    std::vector<std::uint8_t> bytes(max_payload, 0);
    std::memcpy(bytes.data(), name.data(), std::min(name.size(), max_payload));
    return {ports::link, 1, bytes};
}

packet arming_request(bool arm, std::uint8_t protocol) {
    return protocol >= first_protocol_with_supervisor ? writer().u8(1).u8(arm ? 1 : 0).to(ports::supervisor, 1)
                                                      : writer().u8(1).u8(arm ? 1 : 0).to(ports::platform, 0);
}

std::optional<arming_reply> decode_arming_reply(const packet& p) {
    const bool supervisor = p.is(ports::supervisor, 1) && p.payload.size() >= 3 && p.payload[0] == 0x81;
    const bool platform = p.is(ports::platform, 0) && p.payload.size() >= 3 && p.payload[0] == 0x01;
    if (!supervisor && !platform) {
        return std::nullopt;
    }
    return arming_reply{p.payload[1] != 0, p.payload[2] != 0};
}

packet protocol_version_request() {
    return writer().u8(0).to(ports::platform, 1);
}
packet protocol_version_reply(std::uint8_t version) {
    return writer().u8(0).u32(version).to(ports::platform, 1);
}

std::uint8_t decode_protocol_version(const packet& p) {
    expect(p, ports::platform, 1, "protocol version");
    reader r(p.payload, "protocol version");
    if (r.u8() != 0) {
        throw crtp_error("protocol version: expected command 0");
    }
    const auto v = r.u8();
    if (r.left() > 3) {
        throw crtp_error(fmt::format("protocol version: {} bytes, expected 2 to 5", p.payload.size()));
    }
    return v;  // the firmware's int: the rest of its bytes are 0 for any version there is
}

packet memory_count_request() {
    return writer().u8(1).to(ports::memory, 0);
}

}  // namespace maf::crazyflie
