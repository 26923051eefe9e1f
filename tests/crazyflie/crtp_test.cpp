#include <gtest/gtest.h>

#include <cmath>

#include "crazyflie/crtp.hpp"

namespace maf::crazyflie {
namespace {

using bytes = std::vector<std::uint8_t>;

packet parsed(const bytes& b) {
    return packet::parse(b);
}

template <class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const crtp_error& e) {
        return e.what();
    }
    return "";
}

TEST(crtp, headers_as_cflib_writes_them_and_receivers_mask_them) {
    EXPECT_EQ((packet{5, 1, {}}.bytes()), bytes{0x5D});
    const packet p = parsed({0x5D, 1, 2});
    EXPECT_EQ(p.port, 5);
    EXPECT_EQ(p.channel, 1);
    EXPECT_EQ(p.payload, (bytes{1, 2}));
    EXPECT_TRUE(parsed({0xF3}).is_null());
    EXPECT_TRUE(parsed({0xFF}).is_null());
    EXPECT_NE(error_of([] { (void)packet::parse({}); }).find("empty"), std::string::npos);
    EXPECT_NE(error_of([] { (void)packet::parse(bytes(32, 0)); }).find("32 bytes"), std::string::npos);
    EXPECT_NE(error_of([] { (void)writer().raw(bytes(31, 0)).to(5, 0); }).find("31 bytes"), std::string::npos);
}

TEST(crtp, log_toc_info_and_items) {
    EXPECT_EQ(toc_info_request(ports::log).bytes(), (bytes{0x5C, 0x03}));
    EXPECT_EQ(toc_item_request(ports::log, 0x0102).bytes(), (bytes{0x5C, 0x02, 0x02, 0x01}));
    const bytes info{0x5C, 0x03, 0x04, 0x00, 0x78, 0x56, 0x34, 0x12, 16, 128};
    EXPECT_EQ(encode(ports::log, toc_info{4, 0x12345678, 16, 128}).bytes(), info);
    const auto decoded = decode_toc_info(parsed(info));
    EXPECT_EQ(decoded.count, 4);
    EXPECT_EQ(decoded.crc, 0x12345678U);
    EXPECT_NE(error_of([] {
                  (void)decode_toc_info(parsed({0x5C, 0x03, 0x04, 0x00, 0x78}));
              }).find("expected at least"),
              std::string::npos);
    const bytes item{0x5C, 0x02, 0x01, 0x00, 0x07, 's', 't', 'a', 't', 'e', 'E',
                     's',  't',  'i',  'm',  'a',  't', 'e', 0,   'y', 0};
    EXPECT_EQ(encode(ports::log, toc_item{1, 7, "stateEstimate", "y"}).bytes(), item);
    const auto it = decode_toc_item(parsed(item));
    ASSERT_TRUE(it);
    EXPECT_EQ(it->full_name(), "stateEstimate.y");
    EXPECT_FALSE(decode_toc_item(parsed({0x5C, 0x02})));  // out of range
    bytes unterminated = item;
    unterminated.pop_back();
    EXPECT_NE(error_of([&] { (void)decode_toc_item(parsed(unterminated)); }).find("terminating zero"),
              std::string::npos);
}

TEST(crtp, param_toc_info_has_no_block_limits) {
    const bytes info{0x2C, 0x03, 0x02, 0x00, 0xEF, 0xBE, 0xAD, 0xDE};
    EXPECT_EQ(encode(ports::param, toc_info{2, 0xDEADBEEF}).bytes(), info);
    EXPECT_EQ(decode_toc_info(parsed(info)).count, 2);
    EXPECT_NE(error_of([] {
                  (void)decode_toc_info(parsed({0x2C, 0x03, 0x02, 0x00, 0xEF, 0xBE, 0xAD, 0xDE, 1}));
              }).find("expected 7"),
              std::string::npos);
}

TEST(crtp, log_blocks) {
    const log_request create{log_command::create_v2, 1, {{7, 0}, {7, 1}, {7, 2}, {7, 3}}, 0};
    const bytes created{0x5D, 0x06, 0x01, 0x77, 0, 0, 0x77, 1, 0, 0x77, 2, 0, 0x77, 3, 0};
    EXPECT_EQ(encode(create).bytes(), created);
    const auto back = decode_log_request(parsed(created));
    ASSERT_EQ(back.entries.size(), 4U);
    EXPECT_EQ(back.entries[2].id, 2);
    EXPECT_EQ(back.entries[2].type, 7);
    const bytes start{0x5D, 0x08, 0x01, 0x64, 0x00};
    EXPECT_EQ(encode(log_request{log_command::start_v2, 1, {}, 100}).bytes(), start);
    EXPECT_EQ(decode_log_request(parsed(start)).period_ms, 100);
    EXPECT_EQ(encode(log_request{log_command::reset, 0, {}, 0}).bytes(), (bytes{0x5D, 0x05}));
    EXPECT_EQ(encode(log_reply{log_command::create_v2, 1, 17}).bytes(), (bytes{0x5D, 0x06, 0x01, 0x11}));
    EXPECT_EQ(decode_log_reply(parsed({0x5D, 0x06, 0x01, 0x11})).error, 17);
    EXPECT_NE(error_of([] {
                  (void)decode_log_request(parsed({0x5D, 0x06, 0x01, 0x77, 0}));
              }).find("expected at least"),
              std::string::npos);
    EXPECT_NE(error_of([] {
                  (void)decode_log_request(parsed({0x5D, 0x06, 0x01, 0x99, 0, 0}));
              }).find("log type 9"),
              std::string::npos);
    bytes too_big{0x5D, 0x06, 0x01};
    for (std::uint8_t i = 0; i < 7; ++i) {  // 28 bytes of floats
        too_big.insert(too_big.end(), {0x77, i, 0});
    }
    EXPECT_NE(error_of([&] { (void)decode_log_request(parsed(too_big)); }).find("28 bytes"), std::string::npos);
    EXPECT_NE(error_of([] {
                  (void)decode_log_request(parsed({0x5D, 0x42}));
              }).find("unknown command"),
              std::string::npos);

    const log_data d{1, 0x123456, {0, 0, 0x80, 0x3F}};
    const bytes data{0x5E, 0x01, 0x56, 0x34, 0x12, 0, 0, 0x80, 0x3F};
    EXPECT_EQ(encode(d).bytes(), data);
    const auto dd = decode_log_data(parsed(data));
    EXPECT_EQ(dd.timestamp_ms, 0x123456U);
    EXPECT_EQ(dd.values.size(), 4U);
    EXPECT_NE(error_of([] {
                  (void)decode_log_data(parsed({0x5E, 0x01, 0x56}));
              }).find("expected at least"),
              std::string::npos);
    EXPECT_NE(error_of([] {
                  (void)decode_log_data(parsed({0x5D, 0x01, 0x56, 0, 0}));
              }).find("expected port 5 channel 2"),
              std::string::npos);
}

/// `v` written as `kind` and read back.
double round_trip(value_kind kind, double v) {
    writer w;
    write_value(w, kind, v);
    const auto payload = w.to(0, 0).payload;
    EXPECT_EQ(payload.size(), value_size(kind));
    reader r(payload, "value");
    return read_value(r, kind);
}

TEST(crtp, values_of_every_log_and_parameter_type_in_one_codec) {
    const std::vector<std::pair<std::uint8_t, value_kind>> logs{
        {1, value_kind::u8},  {2, value_kind::u16}, {3, value_kind::u32}, {4, value_kind::i8},
        {5, value_kind::i16}, {6, value_kind::i32}, {7, value_kind::f32}, {8, value_kind::f16}};
    for (const auto& [type, kind] : logs) {
        EXPECT_EQ(log_value_kind(type), kind) << int(type);
        EXPECT_EQ(log_type_size(type), value_size(kind));
        EXPECT_EQ(round_trip(kind, 100), 100) << int(type);
    }
    EXPECT_EQ(log_value_kind(0), value_kind::none);
    EXPECT_EQ(log_value_kind(9), value_kind::none);
    EXPECT_EQ(round_trip(value_kind::i8, -5), -5);
    EXPECT_EQ(round_trip(value_kind::i32, -2147483648.0), -2147483648.0);
    EXPECT_EQ(round_trip(value_kind::u16, 70000), 70000 - 65536) << "its low bytes, as the firmware's cast";
    EXPECT_EQ(round_trip(value_kind::u8, 1e300), 255) << "clamped to 32 bits first";
    EXPECT_EQ(round_trip(value_kind::u8, NAN), 0);
    EXPECT_FLOAT_EQ(static_cast<float>(round_trip(value_kind::f32, 0.1)), 0.1F);
    // FP16 as the firmware encodes it: 1 is 0x3C00, -2 is 0xC000; 65504 is its largest, beyond is infinity.
    writer half;
    write_value(half, value_kind::f16, 1);
    write_value(half, value_kind::f16, -2);
    EXPECT_EQ(half.to(0, 0).payload, (bytes{0x00, 0x3C, 0x00, 0xC0}));
    EXPECT_EQ(round_trip(value_kind::f16, 65504), 65504);
    EXPECT_TRUE(std::isinf(round_trip(value_kind::f16, 1e6)));
    EXPECT_EQ(round_trip(value_kind::f16, 1e-9), 0) << "too small flushes to zero";
    EXPECT_NEAR(round_trip(value_kind::f16, 0.55), 0.55, 0.55 / 1024);
    EXPECT_EQ(param_value_kind(0x48), value_kind::u8) << "read-only u8";
    EXPECT_EQ(param_value_kind(0x06), value_kind::f32);
    EXPECT_EQ(param_value_kind(0x05), value_kind::f16);
    EXPECT_EQ(param_value_kind(0x07), value_kind::f64);
    EXPECT_EQ(param_type_size(0x07), 8U);
    EXPECT_FALSE(value_supported(value_kind::f64));
    EXPECT_NE(error_of([] {
                  writer w;
                  write_value(w, value_kind::u64, 1);
              }).find("not supported"),
              std::string::npos);
}

TEST(crtp, parameters) {
    EXPECT_EQ(param_read_request(0x0001).bytes(), (bytes{0x2D, 0x01, 0x00}));
    EXPECT_EQ(decode_param_read_request(parsed({0x2D, 0x01, 0x00})), 1);
    EXPECT_EQ(encode_param_read_reply({1, 0, {1}}).bytes(), (bytes{0x2D, 0x01, 0x00, 0x00, 0x01}));
    const auto v = decode_param_read_reply(parsed({0x2D, 0x01, 0x00, 0x00, 0x01}));
    EXPECT_EQ(v.value, bytes{1});
    EXPECT_EQ(param_write_request(1, bytes{0}).bytes(), (bytes{0x2E, 0x01, 0x00, 0x00}));
    EXPECT_EQ(decode_param_write(parsed({0x2E, 0x01, 0x00, 0x00})).value, bytes{0});
    EXPECT_EQ(param_type_size(0x48), 1U);  // read-only u8
    EXPECT_EQ(param_type_size(0x06), 4U);
    EXPECT_NE(error_of([] {
                  (void)decode_param_read_request(parsed({0x2D, 0x01}));
              }).find("expected at least"),
              std::string::npos);
}

TEST(crtp, setpoints_and_high_level_commands) {
    const bytes hover{0x7C, 0x0A, 0, 0, 0x80, 0x3F, 0, 0, 0, 0xBF, 0, 0, 0xA0, 0x40, 0xCD, 0xCC, 0x0C, 0x3F};
    EXPECT_EQ(encode(setpoint{setpoint_type::hover, 1.0F, -0.5F, 5.0F, 0.55F}).bytes(), hover);
    const auto s = decode_setpoint(parsed(hover));
    EXPECT_FLOAT_EQ(s.b, -0.5F);
    EXPECT_FLOAT_EQ(s.d, 0.55F);
    EXPECT_EQ(encode(setpoint{}).bytes(), (bytes{0x7C, 0x00}));
    EXPECT_EQ(notify_setpoint_stop(0).bytes(), (bytes{0x7D, 0, 0, 0, 0, 0}));
    bytes short_hover = hover;
    short_hover.pop_back();
    EXPECT_NE(error_of([&] { (void)decode_setpoint(parsed(short_hover)); }).find("expected at least"),
              std::string::npos);
    EXPECT_NE(error_of([] { (void)decode_setpoint(parsed({0x7C, 0x03})); }).find("type 3"), std::string::npos);
    // Firmware before 2025.02 (protocol 8) has no type 10: hover goes as type 5, its yaw rate negated.
    const auto legacy = hover_setpoint(8, 1.0F, -0.5F, 5.0F, 0.55F);
    EXPECT_EQ(legacy.type, setpoint_type::hover_legacy);
    EXPECT_FLOAT_EQ(legacy.c, -5.0F);
    EXPECT_EQ(encode(legacy).bytes()[1], 0x05);
    EXPECT_EQ(decode_setpoint(parsed(encode(legacy).bytes())).type, setpoint_type::hover_legacy);
    EXPECT_EQ(hover_setpoint(9, 1.0F, -0.5F, 5.0F, 0.55F).type, setpoint_type::hover);
    EXPECT_FLOAT_EQ(hover_setpoint(12, 1.0F, -0.5F, 5.0F, 0.55F).c, 5.0F);
    const high_level takeoff{high_level_command::takeoff_2, 0, 0.5F, 0, true, 2.0F};
    const bytes t{0x8C, 7, 0, 0, 0, 0, 0x3F, 0, 0, 0, 0, 1, 0, 0, 0, 0x40};
    EXPECT_EQ(encode(takeoff).bytes(), t);
    EXPECT_FLOAT_EQ(decode_high_level(parsed(t)).height, 0.5F);
    EXPECT_EQ(encode(high_level{high_level_command::stop}).bytes(), (bytes{0x8C, 3, 0}));
}

TEST(crtp, connecting) {
    EXPECT_EQ(name_request().bytes(), (bytes{0xFD, 0x00}));
    const auto name = name_reply("Bitcraze Crazyflie");
    EXPECT_EQ(name.payload.size(), 30U);
    EXPECT_EQ(name.payload[0], 'B');
    EXPECT_EQ(name.payload[29], 0);
    EXPECT_EQ(protocol_version_request().bytes(), (bytes{0xDD, 0x00}));
    EXPECT_EQ(decode_protocol_version(parsed({0xDD, 0x00, 12})), 12);
    // The firmware writes an int after the command (platformservice.c): five bytes, which connect refused.
    EXPECT_EQ(protocol_version_reply(12).bytes(), (bytes{0xDD, 0x00, 12, 0, 0, 0}));
    EXPECT_EQ(decode_protocol_version(parsed({0xDD, 0x00, 8, 0, 0, 0})), 8);
    EXPECT_THROW(static_cast<void>(decode_protocol_version(parsed({0xDD, 0x00, 8, 0, 0, 0, 0}))), crtp_error);
    EXPECT_EQ(memory_count_request().bytes(), (bytes{0x4C, 0x01}));
}

}  // namespace
}  // namespace maf::crazyflie
