// The client against the virtual Crazyflie over real UDP sockets: connect, parameters, logs, flight.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <deque>
#include <fstream>
#include <map>

#include <thread>

#include "crazyflie/client.hpp"
#include "crazyflie/pilot.hpp"
#include "crazyflie/radio.hpp"
#include "crazyflie/virtual_crazyflie.hpp"
#include "position_log.hpp"
#include "support.hpp"

namespace maf::crazyflie {
namespace {

using namespace std::chrono_literals;

TEST(crazyflie_client, connects_reads_parameters_streams_logs_and_flies_the_virtual_crazyflie) {
    const int port = test::free_port();
    virtual_crazyflie drone(port, {0.5, -0.25, 0, 0}, {}, 1);
    test::temp_dir cache;
    radio_pool radios;
    client c(open_link(drone.uri(), radios), {250ms, 8, cache.path()});
    c.connect();
    EXPECT_EQ(c.protocol_version(), 12);
    EXPECT_EQ(c.read_param("deck.bcLighthouse4"), 1);
    c.write_param("kalman.resetEstimation", 1);
    c.write_param("kalman.resetEstimation", 0);
    EXPECT_THROW(c.write_param("deck.bcLighthouse4", 0), link_error) << "read-only";
    EXPECT_THROW(static_cast<void>(c.read_param("no.such")), link_error);
    const position_log log(c);
    EXPECT_TRUE(test::eventually([&] { return log.frames() > 10; }, 3s));
    EXPECT_NEAR(log.x(), 0.5, 1e-6);
    // Climb to 0.5 m, then move +x at 0.3 m/s for a second, with hover setpoints at 50 Hz.
    const auto fly = [&](float vx, std::chrono::milliseconds for_how_long) {
        const auto end = std::chrono::steady_clock::now() + for_how_long;
        while (std::chrono::steady_clock::now() < end) {
            c.send(encode(setpoint{setpoint_type::hover, vx, 0, 0, 0.5F}));
            std::this_thread::sleep_for(20ms);
        }
    };
    fly(0, 1500ms);
    EXPECT_TRUE(drone.state().flying);
    EXPECT_NEAR(drone.state().z, 0.5, 0.05);
    fly(0.3F, 1000ms);
    EXPECT_GT(drone.state().x, 0.65);
    EXPECT_NEAR(drone.state().y, -0.25, 0.01);
    EXPECT_EQ(drone.kalman_resets_for_test(), 1);
    // Silence: the watchdog levels out, then locks the drone after 2 s.
    std::this_thread::sleep_for(2500ms);
    EXPECT_TRUE(drone.state().locked);
    EXPECT_FALSE(drone.state().flying);

    // A second client finds the TOCs in the cache (no TOC item requests needed: same CRC).
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(cache.path()), std::filesystem::directory_iterator{}),
              2);
}

TEST(crazyflie_client, a_silent_drone_is_a_clear_error) {
    const int port = test::free_port();  // nothing listens
    radio_pool radios;
    client c(open_link("udp://127.0.0.1:" + std::to_string(port), radios), {50ms, 2, {}});
    try {
        c.connect();
        FAIL() << "connected to nothing";
    } catch (const link_error& e) {
        EXPECT_NE(std::string(e.what()).find("no answer to the protocol version after 2 tries"), std::string::npos)
            << e.what();
        EXPECT_NE(std::string(e.what()).find("is a simulator listening there? `maf crazyflie-sim --port PORT`"),
                  std::string::npos)
            << "a udp:// drone is a simulated one: " << e.what();
    }
}

/// A link whose driver thread has failed, as a Crazyradio link does when the drone is gone.
class lost_link final : public link {
public:
    void send(const packet&) override {}
    std::optional<packet> receive(std::chrono::milliseconds) override {
        throw link_error("radio://0/80/2M/E7: link lost");
    }
    const std::string& uri() const noexcept override { return uri_; }

private:
    std::string uri_ = "radio://0/80/2M/E7";
};

TEST(crazyflie_client, an_error_in_the_link_reaches_the_caller) {
    client c(std::make_unique<lost_link>(), {50ms, 3, {}});
    try {
        c.connect();
        FAIL() << "connected over a lost link";
    } catch (const link_error& e) {
        EXPECT_NE(std::string(e.what()).find("link lost"), std::string::npos) << e.what();
    }
    EXPECT_THROW(c.send(encode(setpoint{})), link_error) << "and every later send";
}

TEST(crazyflie_link, uris_are_checked_and_a_missing_crazyradio_says_what_to_check) {
    radio_pool radios;
    EXPECT_THROW(static_cast<void>(open_link("tcp://x", radios)), link_error);
    EXPECT_THROW(static_cast<void>(open_link("radio://0/126/2M/E7E7E7E7E7", radios)), link_error) << "channel > 125";
    // No Crazyradio on this machine (the test needs none): the error names the device and the udev rule.
    try {
        static_cast<void>(open_link("radio://0/80/2M/E7E7E7E7E7", radios));
        GTEST_SKIP() << "a Crazyradio is plugged in";
    } catch (const link_error& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("radio://0/80/2M/E7E7E7E7E7"), std::string::npos) << what;
        EXPECT_NE(what.find("1915:7777"), std::string::npos) << what;
        EXPECT_NE(what.find("udev"), std::string::npos) << what;
    }
}

TEST(crazyradio, uris_acks_and_safelink) {
    const auto a = parse_radio_uri("radio://1/80/250K/E7E7E7E70A");
    EXPECT_EQ(a.dongle, 1U);
    EXPECT_EQ(a.channel, 80U);
    EXPECT_EQ(a.rate, 0U);
    EXPECT_EQ(a.address, (std::array<std::uint8_t, 5>{0xE7, 0xE7, 0xE7, 0xE7, 0x0A}));
    EXPECT_EQ(parse_radio_uri("radio://0/2/2M/A").address, (std::array<std::uint8_t, 5>{0, 0, 0, 0, 0x0A}))
        << "left-padded to 10 digits";
    EXPECT_THROW(static_cast<void>(parse_radio_uri("radio://0/80/3M/E7E7E7E7E7")), link_error);
    // What cflib leaves to its defaults: channel 2, 2M, address E7E7E7E7E7 (the address was required).
    const std::array<std::uint8_t, 5> e7{0xE7, 0xE7, 0xE7, 0xE7, 0xE7};
    EXPECT_EQ(parse_radio_uri("radio://0/80/2M").address, e7);
    EXPECT_EQ(parse_radio_uri("radio://0/80").rate, 2U);
    EXPECT_EQ(parse_radio_uri("radio://0/80/1M").rate, 1U);
    EXPECT_EQ(parse_radio_uri("radio://0").channel, 2U);
    EXPECT_EQ(parse_radio_uri("radio://0/80/E7E7E7E7E8").address[4], 0xE8);

    const auto ack = parse_radio_ack(std::vector<std::uint8_t>{0x31, 0xF3});
    EXPECT_TRUE(ack.ack);
    EXPECT_EQ(ack.retransmissions, 3U) << "bits 7-4";
    EXPECT_EQ(ack.payload, std::vector<std::uint8_t>{0xF3});
    EXPECT_FALSE(parse_radio_ack(std::vector<std::uint8_t>{0x00}).ack) << "the 2.0 without an ack";
    EXPECT_FALSE(parse_radio_ack({}).ack);

    safelink s;
    const packet p{ports::log, 1, {5}};
    EXPECT_EQ(s.stamp(p)[0], 0x51) << "both bits 0 at first";
    s.acked();
    EXPECT_EQ(s.stamp(p)[0], 0x59) << "the up bit flips after an acked uplink";
    EXPECT_TRUE(s.accept(std::vector<std::uint8_t>{0x50}));  // down bit 0: expected
    EXPECT_FALSE(s.accept(std::vector<std::uint8_t>{0x50})) << "a repeat is dropped";
    EXPECT_TRUE(s.accept(std::vector<std::uint8_t>{0x54}));
    EXPECT_EQ(s.stamp(p)[0], 0x59) << "expects down bit 0 again";
}

TEST(crazyflie_model, ignores_garbage_and_answers_the_connect_table) {
    crazyflie_model m({}, false);
    EXPECT_TRUE(m.handle(packet{ports::setpoint, 0, {8, 1}}, 0).empty()) << "a short setpoint is dropped";
    EXPECT_EQ(m.handle(name_request(), 0).at(0).payload.size(), 30U);
    EXPECT_EQ(decode_protocol_version(m.handle(protocol_version_request(), 0).at(0)), 12);
    const auto deck = decode_param_read_reply(m.handle(param_read_request(0), 0).at(0));
    EXPECT_EQ(deck.value, std::vector<std::uint8_t>{0}) << "no Lighthouse deck";
    EXPECT_TRUE(m.handle(param_write_request(0, std::vector<std::uint8_t>{1}), 0).empty()) << "read-only: no reply";
}

TEST(crazyflie_model, old_firmware_reads_type_10_as_motors_off_and_flies_type_5) {
    const auto fly = [](std::uint8_t protocol, const setpoint& sp) {
        crazyflie_model m({0, 0, 0, 0}, true, protocol);
        for (double t = 0; t < 2; t += 0.02) {
            static_cast<void>(m.handle(encode(sp), t));
            static_cast<void>(m.advance(t));
        }
        return m.state();
    };
    EXPECT_EQ(decode_protocol_version(crazyflie_model({}, true, 8).handle(protocol_version_request(), 0).at(0)), 8);
    // A climb to 0.5 m turning counter-clockwise at 20 deg/s, as each firmware is to be told.
    const auto today = fly(12, hover_setpoint(12, 0, 0, 20, 0.5F));
    EXPECT_NEAR(today.z, 0.5, 0.02);
    EXPECT_GT(today.yaw_deg, 30) << "counter-clockwise";
    const auto old = fly(8, hover_setpoint(8, 0, 0, 20, 0.5F));
    EXPECT_NEAR(old.z, 0.5, 0.02);
    EXPECT_NEAR(old.yaw_deg, today.yaw_deg, 1) << "type 5 with the yaw rate negated turns the same way";
    const auto wrong = fly(8, setpoint{setpoint_type::hover, 0, 0, 20, 0.5F});
    EXPECT_FALSE(wrong.flying) << "protocol 8 firmware reads type 10 as a zero setpoint";
    EXPECT_EQ(wrong.z, 0);
}

TEST(crazyflie_model, a_bolt_spins_its_motors_only_once_armed_through_the_supervisor) {
    const auto climb = [](crazyflie_model& m) {
        for (double t = 0; t < 1.5; t += 0.02) {
            static_cast<void>(m.handle(encode(hover_setpoint(12, 0, 0, 0, 0.5F)), t));
            static_cast<void>(m.advance(t));
        }
        return m.state().z;
    };
    crazyflie_model bolt({}, true, 12, true, true);
    EXPECT_EQ(climb(bolt), 0) << "not armed: the motors stay off";
    const auto reply = decode_arming_reply(bolt.handle(arming_request(true), 2).at(0));
    ASSERT_TRUE(reply.has_value());
    EXPECT_TRUE(reply->success);
    EXPECT_TRUE(reply->armed);
    crazyflie_model armed({}, true, 12, true, true);
    static_cast<void>(armed.handle(arming_request(true), 0));
    EXPECT_NEAR(climb(armed), 0.5, 0.05);
    EXPECT_TRUE(crazyflie_model({}, true, 8).handle(arming_request(true), 0).empty()) << "no supervisor before 12";
}

TEST(crazyflie_model, a_bolt_arms_only_on_the_ground_spins_up_and_disarms_unflown_after_30_s) {
    namespace bit = supervisor_info;
    const auto supervisor = [](crazyflie_model& m, double t) {
        static_cast<void>(m.handle(encode(log_request{log_command::create_v2, 9, {{2, 8}}, 0}), t));
        static_cast<void>(m.handle(encode(log_request{log_command::start_v2, 9, {}, 10}), t));
        std::uint16_t last = 0xFFFF;
        for (const auto& p : m.advance(t)) {
            if (const auto d = decode_log_data(p); d.block == 9) {
                last = static_cast<std::uint16_t>(d.values.at(0) | d.values.at(1) << 8U);
            }
        }
        return last;
    };
    crazyflie_model bolt({}, true, 12, true, true);
    EXPECT_EQ(supervisor(bolt, 0), bit::can_arm);
    ASSERT_TRUE(decode_arming_reply(bolt.handle(arming_request(true), 1).at(0))->success);
    EXPECT_EQ(supervisor(bolt, 1.2), bit::is_armed) << "spinning up";
    EXPECT_EQ(supervisor(bolt, 1.6), bit::is_armed | bit::can_fly);
    for (double t = 1.6; t < 31.5; t += 0.5) {
        bolt.heard(t);
        static_cast<void>(bolt.advance(t));
    }
    EXPECT_EQ(supervisor(bolt, 31.5), bit::can_arm) << "30 s armed without flying: disarmed";
    static_cast<void>(bolt.handle(encode(hover_setpoint(12, 0, 0, 0, 0.5F)), 31.6));
    static_cast<void>(bolt.advance(32.5));
    EXPECT_EQ(bolt.state().z, 0) << "the motors stay off";

    crazyflie_model flying({}, true, 12, true, true);
    static_cast<void>(flying.handle(arming_request(true), 0));
    for (double t = 0; t < 2; t += 0.02) {
        static_cast<void>(flying.handle(encode(hover_setpoint(12, 0, 0, 0, 0.5F)), t));
        static_cast<void>(flying.advance(t));
    }
    ASSERT_TRUE(flying.state().flying);
    EXPECT_EQ(supervisor(flying, 2), bit::is_armed | bit::can_fly | bit::is_flying);
    ASSERT_TRUE(decode_arming_reply(flying.handle(arming_request(false), 2).at(0))->success);
    const auto refused = decode_arming_reply(flying.handle(arming_request(true), 2.02).at(0));
    EXPECT_FALSE(refused->success) << "no arming in the air";
    EXPECT_FALSE(refused->armed);
    crazyflie_model brushed({}, true, 12);
    EXPECT_EQ(supervisor(brushed, 0) & (bit::auto_arm | bit::can_fly), bit::auto_arm | bit::can_fly)
        << "a brushed Crazyflie arms itself";
}

TEST(crazyflie_model, a_bolt_before_protocol_12_is_armed_through_the_platform_port) {
    const auto climb = [](crazyflie_model& m, std::uint8_t protocol) {
        for (double t = 0; t < 1.5; t += 0.02) {
            static_cast<void>(m.handle(encode(hover_setpoint(protocol, 0, 0, 0, 0.5F)), t));
            static_cast<void>(m.advance(t));
        }
        return m.state().z;
    };
    // cflib's fallback and platformservice.c: port 13 channel 0 `01, arm`, answered `01, success, is_armed`.
    EXPECT_EQ(arming_request(true, 8).port, ports::platform);
    EXPECT_EQ(arming_request(true, 8).channel, 0);
    EXPECT_EQ(arming_request(true, 12).port, ports::supervisor);
    crazyflie_model bolt({}, true, 8, true, true);
    EXPECT_EQ(climb(bolt, 8), 0) << "protocol 8 with CONFIG_MOTORS_REQUIRE_ARMING: not armed, the motors stay off";
    const auto replies = bolt.handle(arming_request(true, 8), 2);
    ASSERT_EQ(replies.size(), 1U);
    const auto reply = decode_arming_reply(replies[0]);
    ASSERT_TRUE(reply.has_value());
    EXPECT_TRUE(reply->success);
    EXPECT_TRUE(reply->armed);
    crazyflie_model armed({}, true, 8, true, true);
    static_cast<void>(armed.handle(arming_request(true, 8), 0));
    EXPECT_NEAR(climb(armed, 8), 0.5, 0.05);
    // Before protocol 6 there is no arming: the command comes back as it went, which is no reply.
    crazyflie_model old({}, true, 5, true, true);
    const auto echo = old.handle(arming_request(true, 5), 0);
    ASSERT_EQ(echo.size(), 1U);
    EXPECT_FALSE(decode_arming_reply(echo[0]).has_value());
    EXPECT_NEAR(climb(old, 5), 0.5, 0.05) << "firmware before 2023.06 does not wait to be armed";
}

/// Advances `m` from `from_s` to `to_s` in 20 ms steps, sending each step what `each` returns (nullopt: nothing).
template <class F>
void fly(crazyflie_model& m, double from_s, double to_s, F&& each) {
    for (double t = from_s; t < to_s; t += 0.02) {
        if (const std::optional<packet> p = each(t)) {
            static_cast<void>(m.handle(*p, t));
        }
        m.heard(t);
        static_cast<void>(m.advance(t));
    }
}
const auto nothing = [](double) { return std::optional<packet>{}; };

TEST(crazyflie_model, the_high_level_commander_takes_off_and_lands_its_group_where_no_low_level_setpoint_outranks_it) {
    crazyflie_model m({});
    const auto answer = m.handle(encode(high_level{high_level_command::takeoff_2, all_groups, 0.5F, 0, true, 2}), 0);
    ASSERT_EQ(answer.size(), 1U);
    EXPECT_EQ(answer[0].payload, (std::vector<std::uint8_t>{high_level_command::takeoff_2, 0, 0, 0}));
    fly(m, 0, 1, nothing);
    EXPECT_GT(m.state().z, 0.15) << "half way by the planner's polynomial, and the height lags behind";
    EXPECT_LT(m.state().z, 0.35);
    fly(m, 1, 3, nothing);
    EXPECT_NEAR(m.state().z, 0.5, 0.01);
    const auto again = m.handle(encode(high_level{high_level_command::takeoff_2, all_groups, 0.5F, 0, true, 2}), 3);
    EXPECT_EQ(again.at(0).payload.at(3), 1) << "planner.c: a take-off only from idle";

    // A low-level setpoint outranks it and stops its planner; a landing it is sent then waits for notify_setpoint_stop.
    fly(m, 3, 4, [](double) { return std::optional<packet>{encode(hover_setpoint(12, 0, 0, 0, 0.8F))}; });
    EXPECT_NEAR(m.state().z, 0.8, 0.02);
    static_cast<void>(m.handle(encode(high_level{high_level_command::land_2, all_groups, 0.05F, 0, true, 1}), 4));
    fly(m, 4, 4.4, nothing);
    EXPECT_NEAR(m.state().z, 0.8, 0.02) << "the last low-level setpoint still holds it";
    static_cast<void>(m.handle(notify_setpoint_stop(0), 4.4));
    fly(m, 4.4, 6, nothing);
    EXPECT_LT(m.state().z, 0.03) << "landed, then idle: the motors went off";
    EXPECT_FALSE(m.state().flying);
    EXPECT_FALSE(m.state().locked);

    // hlCommander.groupmask (parameter 2 of the model's table) keeps it out of other groups' commands.
    crazyflie_model grouped({});
    static_cast<void>(grouped.handle(param_write_request(2, std::vector<std::uint8_t>{0b0100}), 0));
    static_cast<void>(grouped.handle(encode(high_level{high_level_command::takeoff_2, 0b0011, 0.5F, 0, true, 1}), 0));
    fly(grouped, 0, 2, nothing);
    EXPECT_EQ(grouped.state().z, 0) << "groups 1 and 2 only";
    static_cast<void>(grouped.handle(encode(high_level{high_level_command::takeoff_2, 0b0110, 0.5F, 0, true, 1}), 2));
    fly(grouped, 2, 4, nothing);
    EXPECT_NEAR(grouped.state().z, 0.5, 0.01) << "group 3 among them";

    crazyflie_model bolt({}, true, 12, true, true);
    const auto busy = bolt.handle(encode(high_level{high_level_command::takeoff_2, all_groups, 0.5F, 0, true, 1}), 0);
    EXPECT_EQ(busy.at(0).payload.at(3), 16) << "EBUSY: the supervisor blocks a drone that may not fly";
}

TEST(crazyflie_model, the_localization_emergency_stop_cuts_the_motors_and_locks_it) {
    crazyflie_model m({});
    fly(m, 0, 2, [](double) { return std::optional<packet>{encode(hover_setpoint(12, 0, 0, 0, 0.5F))}; });
    ASSERT_TRUE(m.state().flying);
    EXPECT_TRUE(m.handle(emergency_stop_request(), 2).empty()) << "unanswered";
    fly(m, 2, 3, [](double) { return std::optional<packet>{encode(hover_setpoint(12, 0, 0, 0, 0.5F))}; });
    EXPECT_EQ(m.state().z, 0) << "setpoints no longer spin the motors";
    EXPECT_TRUE(m.state().locked);
    EXPECT_EQ(emergency_stop_request().bytes(), (std::vector<std::uint8_t>{0x6D, 3}));
}

TEST(crtp, the_planners_take_off_and_landing_profile) {
    EXPECT_EQ(planner_progress(-1), 0);
    EXPECT_DOUBLE_EQ(planner_progress(0.5), 0.5);
    EXPECT_NEAR(planner_progress(0.4), 0.29, 0.005);
    EXPECT_DOUBLE_EQ(planner_progress(1), 1);
    EXPECT_EQ(planner_progress(2), 1);
    for (double t = 0; t < 1; t += 0.01) {
        EXPECT_LE(planner_progress(t), planner_progress(t + 0.01)) << "never back";
    }
}

TEST(crazyflie_model, starts_blocks_as_cflib_does_and_appends_to_them) {
    crazyflie_model m({0.25, 0, 0, 0}, true);
    const auto reply = [&](const log_request& r) { return decode_log_reply(m.handle(encode(r), 0).at(0)); };
    EXPECT_EQ(reply({log_command::create_v2, 1, {{7, 0}}, 0}).error, 0);
    EXPECT_EQ(reply({log_command::append_v2, 1, {{7, 1}, {7, 2}, {7, 3}}, 0}).error, 0);
    EXPECT_EQ(reply({log_command::append_v2, 2, {{7, 1}}, 0}).error, 2) << "no block 2";
    EXPECT_EQ(reply({log_command::append_v2, 1, {{7, 0}, {7, 0}, {7, 0}}, 0}).error, 7) << "past 26 bytes";
    // cflib starts with command 0x03, the period in 10 ms units: 0x05 is 50 ms.
    const packet start{ports::log, 1, {log_command::start, 1, 0x05}};
    EXPECT_EQ(decode_log_request(start).period_ms, 50);
    EXPECT_EQ(decode_log_reply(m.handle(start, 0).at(0)).error, 0);
    std::vector<log_data> data;
    for (double t = 0; t < 1.0; t += 0.01) {
        for (const auto& p : m.advance(t)) {
            data.push_back(decode_log_data(p));
        }
    }
    EXPECT_NEAR(static_cast<double>(data.size()), 20, 1) << "one packet per 50 ms";
    ASSERT_FALSE(data.empty());
    EXPECT_EQ(data.front().values.size(), 16U) << "the four appended floats";
}

TEST(crazyflie_model, sends_each_log_variable_in_the_type_it_was_asked_for) {
    // A block of 26 one-byte variables once made the model write 104 bytes and throw (found by fuzz.sim).
    crazyflie_model m({1.5, -2.25, 0, 0}, true);
    const auto ask = [&](std::uint8_t command, std::uint8_t block, std::size_t int8s) {
        const log_request r{command, block, std::vector<log_entry>(int8s, log_entry{4, 1}), 0};  // y as an int8
        return decode_log_reply(m.handle(encode(r), 0).at(0)).error;
    };
    ASSERT_EQ(ask(log_command::create_v2, 1, 9), 0);  // 9 fit in a request
    ASSERT_EQ(ask(log_command::append_v2, 1, 9), 0);
    ASSERT_EQ(ask(log_command::append_v2, 1, 8), 0);
    const std::vector<log_entry> mixed{{1, 0}, {5, 1}, {3, 0}, {7, 1}, {8, 0}, {6, 1}};  // x and y, six types
    ASSERT_EQ(decode_log_reply(m.handle(encode(log_request{log_command::create_v2, 2, mixed, 0}), 0).at(0)).error, 0);
    for (const std::uint8_t block : {std::uint8_t{1}, std::uint8_t{2}}) {
        ASSERT_EQ(decode_log_reply(m.handle(encode(log_request{log_command::start_v2, block, {}, 10}), 0).at(0)).error,
                  0);
    }
    std::map<std::uint8_t, std::vector<std::uint8_t>> last;
    for (double t = 0; t < 0.1; t += 0.01) {
        for (const auto& p : m.advance(t)) {
            const auto d = decode_log_data(p);
            last[d.block] = d.values;
        }
    }
    ASSERT_EQ(last[1].size(), 26U);
    EXPECT_EQ(static_cast<std::int8_t>(last[1][0]), -2) << "y = -2.25 as an int8";
    // uint8 1, int16 -2, uint32 1, float -2.25, FP16 1.5 (0x3E00), int32 -2: 1 + 2 + 4 + 4 + 2 + 4 bytes.
    const std::vector<std::uint8_t> want{1,    0xFE, 0xFF, 1,    0,    0,    0,    0x00, 0x00,
                                         0x10, 0xC0, 0x00, 0x3E, 0xFE, 0xFF, 0xFF, 0xFF};
    EXPECT_EQ(last[2], want);
}

/// When (s after a Kalman reset at 1 s) a drone modelled with `settles` satisfies an estimate_watch fed from its
/// kalman.varPX/Y/Z and lighthouse.status log every 500 ms, as CFDrone2D logs them; -1 within 20 s. `spread_only`
/// gets whether the spread alone, as it was judged before, passed.
double settles_after(bool settles, std::string& problem, bool& spread_only) {
    crazyflie_model m({}, true, current_protocol, settles);
    const std::vector<log_entry> entries{{7, 4}, {7, 5}, {7, 6}, {1, 7}};
    EXPECT_EQ(decode_log_reply(m.handle(encode(log_request{log_command::create_v2, 1, entries, 0}), 0).at(0)).error, 0);
    static_cast<void>(m.handle(param_write_request(1, std::vector<std::uint8_t>{1}), 1.0));
    static_cast<void>(m.handle(param_write_request(1, std::vector<std::uint8_t>{0}), 1.1));
    EXPECT_EQ(
        decode_log_reply(m.handle(encode(log_request{log_command::start_v2, 1, {}, variance_period_ms}), 1.1).at(0))
            .error,
        0);
    estimate_watch watch(0.001, true);
    std::deque<double> px;
    for (double t = 1.1; t < 21; t += 0.05) {
        m.heard(t);  // the radio's polls
        for (const auto& p : m.advance(t)) {
            const auto d = decode_log_data(p);
            reader r(d.values, "log data");
            const double x = read_value(r, value_kind::f32), y = read_value(r, value_kind::f32),
                         z = read_value(r, value_kind::f32);
            watch.add({x, y, z}, static_cast<std::uint8_t>(read_value(r, value_kind::u8)));
            px.push_back(x);
            if (px.size() > variance_samples) {
                px.pop_front();
            }
            spread_only =
                px.size() == variance_samples &&
                *std::max_element(px.begin(), px.end()) - *std::min_element(px.begin(), px.end()) < settled_spread;
            problem = watch.problem();
            if (problem.empty()) {
                return t - 1.0;
            }
        }
    }
    return -1;
}

TEST(crazyflie_model, without_a_fix_its_variances_sit_flat_at_the_ceiling_which_the_spread_alone_took_for_settled) {
    std::string problem;
    bool spread_only = false;
    const double after = settles_after(true, problem, spread_only);
    EXPECT_GE(after, 4.5) << "10 samples 500 ms apart";
    EXPECT_LE(after, 6.0) << "the variances fall from 100 below 0.001 within a second";
    EXPECT_EQ(settles_after(false, problem, spread_only), -1);
    EXPECT_TRUE(spread_only) << "flat at 100: a spread of 0";
    EXPECT_EQ(problem, "lighthouse.status is 0 (no base station received, not 2: sweeps sent to the estimator)");
}

TEST(crazyflie_model, deletes_every_log_block_when_one_is_due_a_second_after_the_last_packet) {
    // log.c resets the log subsystem when a block runs while radiolink.c has heard nothing for 1 s.
    const auto run = [](bool polled) {
        crazyflie_model m({}, true);
        for (const std::uint8_t block : {std::uint8_t{1}, std::uint8_t{2}}) {
            static_cast<void>(m.handle(encode(log_request{log_command::create_v2, block, {{7, 0}}, 0}), 0));
            static_cast<void>(m.handle(encode(log_request{log_command::start_v2, block, {}, 100}), 0));
        }
        int packets = 0;
        for (double t = 0; t < 3; t += 0.01) {
            if (polled) {
                m.heard(t);
            }
            packets += static_cast<int>(m.advance(t).size());
        }
        const auto restart = m.handle(encode(log_request{log_command::start_v2, 1, {}, 100}), 3);
        return std::pair{packets, decode_log_reply(restart.at(0)).error};
    };
    const auto [polled, polled_restart] = run(true);
    EXPECT_NEAR(polled, 60, 2) << "two blocks at 10 Hz for 3 s";
    EXPECT_EQ(polled_restart, 0);
    const auto [silent, silent_restart] = run(false);
    EXPECT_NEAR(silent, 20, 2) << "until the first block due after 1 s of silence";
    EXPECT_EQ(silent_restart, 2) << "ENOENT: the blocks are gone and must be created again";
}

TEST(toc_store, drones_of_one_firmware_share_one_download_and_a_failed_one_is_tried_again) {
    const test::temp_dir dir;
    toc_store store(dir.path());
    std::atomic<int> downloads{0};
    const auto download = [&] {
        ++downloads;
        std::this_thread::sleep_for(50ms);  // long enough for the others to ask meanwhile
        return toc_store::toc{{"kalman.varPX", toc_item{4, 7, "kalman", "varPX"}}};
    };
    std::vector<std::thread> clients;
    std::vector<std::size_t> sizes(8);
    for (std::size_t i = 0; i < sizes.size(); ++i) {
        clients.emplace_back([&, i] { sizes[i] = store.get("log", 0xABCD, 1, download).size(); });
    }
    for (auto& t : clients) {
        t.join();
    }
    EXPECT_EQ(downloads, 1) << "one download for eight drones";
    EXPECT_EQ(store.downloads(), 1U);
    EXPECT_EQ(sizes, std::vector<std::size_t>(8, 1U));
    toc_store next_run(dir.path());
    EXPECT_EQ(next_run.get("log", 0xABCD, 1, download).at("kalman.varPX").id, 4) << "read back from disk";
    EXPECT_EQ(next_run.downloads(), 0U);

    toc_store fresh;
    EXPECT_THROW(static_cast<void>(fresh.get("param", 1, 1, []() -> toc_store::toc { throw link_error("lost"); })),
                 link_error);
    EXPECT_EQ(fresh.get("param", 1, 1, download).size(), 1U) << "the next client fetches it";

    // A damaged cache file is fetched again, never an error: an item without its name, of the wrong type, too big.
    for (const char* damaged : {R"([{"id": 4, "type": 7, "group": "kalman"}])",
                                R"([{"id": "4", "type": 7, "group": "kalman", "name": "varPX"}])",
                                R"([{"id": 70000, "type": 7, "group": "kalman", "name": "varPX"}])", R"([4])"}) {
        std::filesystem::path file;
        for (const auto& f : std::filesystem::directory_iterator(dir.path())) {
            file = f.path();  // the one TOC cached above
        }
        std::ofstream(file) << damaged;
        toc_store reread(dir.path());
        EXPECT_EQ(reread.get("log", 0xABCD, 1, download).at("kalman.varPX").id, 4) << damaged;
        EXPECT_EQ(reread.downloads(), 1U) << damaged;
    }
}

TEST(virtual_crazyflie, the_first_peer_keeps_the_link_and_other_senders_are_refused) {
    const int port = test::free_port();
    virtual_crazyflie drone(port, {0, 0, 0, 0}, {}, 1);
    radio_pool radios;
    auto c = std::make_unique<client>(open_link(drone.uri(), radios), client_options{250ms, 8, {}});
    c->connect();
    const position_log log(*c);
    // A stray sender: its pings neither reach the drone nor take the link away from the client.
    auto stray = open_link(drone.uri(), radios);
    const auto ping = [&](std::chrono::milliseconds wait) {
        stray->send(packet{ports::link, 0, {1, 2, 3}});
        return stray->receive(wait).has_value();
    };
    for (int i = 0; i < 20; ++i) {
        EXPECT_FALSE(ping(20ms)) << i;
    }
    EXPECT_GE(drone.refused(), 20U);
    const int before = log.frames();
    EXPECT_TRUE(test::eventually([&] { return log.frames() > before + 5; }, 2s)) << "the client still gets its logs";
    c.reset();  // the client goes quiet; 2 s later the link is free for the next one
    EXPECT_TRUE(test::eventually([&] { return ping(50ms); }, 5s));
}

}  // namespace
}  // namespace maf::crazyflie
