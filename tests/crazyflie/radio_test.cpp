// The radio link (radio.cpp: the dongle's requests, safelink, acks, retries) end to end against a virtual
// Crazyradio and virtual Crazyflies on the radio (virtual_radio.hpp), and the Crazyflie's radio alone.

#include "crazyflie/virtual_radio.hpp"

#include <gtest/gtest.h>

#include <iostream>
#include <thread>

#include <fmt/format.h>

#include "crazyflie/client.hpp"
#include "position_log.hpp"
#include "support.hpp"

namespace maf::crazyflie {
namespace {

using namespace std::chrono_literals;
using bytes = std::vector<std::uint8_t>;

TEST(esb_radio, takes_a_resent_packet_once_and_resends_a_downlink_packet_until_it_arrived) {
    esb_radio r;
    std::vector<packet> taken;
    EXPECT_EQ(r.receive(bytes{0xFF, 0x05, 0x01}, taken), (bytes{0xFF, 0x05, 0x01})) << "safelink's echo";
    EXPECT_TRUE(r.safelink());
    EXPECT_TRUE(taken.empty());
    ASSERT_TRUE(r.queue(packet{ports::log, 2, {1, 2, 3}}));
    // The client starts with up 0, down 0 (bits 3 and 2 of the header); a ping on port 15.
    const bytes ping0{0xF0, 7};
    const auto first = r.receive(ping0, taken);
    ASSERT_EQ(taken.size(), 1U);
    EXPECT_EQ(first, (bytes{0xF3})) << "the empty ack, down bit 0 (the queued packet was popped after the echo)";
    ASSERT_TRUE(r.queue(packet{ports::log, 2, {4, 5, 6}}));
    const bytes ping1{0xFC, 7};  // up 1, down 1: the client took the empty ack
    const auto data = r.receive(ping1, taken);
    EXPECT_EQ(taken.size(), 2U);
    EXPECT_EQ(data, (bytes{0x56, 4, 5, 6})) << "the log packet, down bit 1";
    // The ack was lost: the dongle sends the same bytes again; nothing new is taken, the packet comes again.
    EXPECT_EQ(r.receive(ping1, taken), data);
    EXPECT_EQ(taken.size(), 2U);
    // A poll with the next bits takes it as arrived: the empty ack follows.
    EXPECT_EQ(r.receive(bytes{0xF3}, taken), (bytes{0xF3}));
}

/// Virtual Crazyflies on radio://0/80/2M/E7E7E7E7E7, E8, ... and the pool that reaches them.
struct radio_rig {
    explicit radio_rig(std::size_t count, radio_faults on_air = {}) : air(on_air) {
        std::vector<std::shared_ptr<radio_crazyflie>> list;
        for (std::size_t i = 0; i < count; ++i) {
            radio_address a = parse_radio_uri(uri(i));
            drones.push_back(std::make_shared<radio_crazyflie>(a, true_state{0.5, -0.25, 0, 0}, faults{}, air, i));
        }
        dongle = std::make_shared<virtual_crazyradio>(drones);
        radios.provide(0, dongle);
    }
    static std::string uri(std::size_t i) { return fmt::format("radio://0/80/2M/E7E7E7E7{:02X}", 0xE7 + i); }
    radio_faults air;
    std::vector<std::shared_ptr<radio_crazyflie>> drones;
    std::shared_ptr<virtual_crazyradio> dongle;
    radio_pool radios;
};

/// Connects a client to drone `i` of `rig`, streams its position and, with `fly`, flies it to 0.5 m; the
/// seconds the connect took.
double connect_log_and_fly(radio_rig& rig, std::size_t i, const std::filesystem::path& cache, bool fly = true) {
    client c(open_link(radio_rig::uri(i), rig.radios), {250ms, 20, cache});
    const auto start = std::chrono::steady_clock::now();
    const auto repeats_before = rig.drones[i]->repeats();
    c.connect();
    const double connect_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_TRUE(rig.drones[i]->safelink());
    if (rig.air.loss == 0 && rig.air.dropout_from_s < 0) {
        // Without loss nothing is resent, so the Crazyflie takes no packet for a repeat: the raw poll in flight
        // when safelink turned on made the protocol-version request one, dropped and resent after 250 ms.
        EXPECT_EQ(rig.drones[i]->repeats(), repeats_before) << "uplink packets the Crazyflie took for repeats";
    }
    EXPECT_EQ(c.read_param("deck.bcLighthouse4"), 1);
    const position_log log(c);
    EXPECT_TRUE(test::eventually([&] { return log.frames() > 20; }, 3s)) << log.frames() << " log packets";
    EXPECT_NEAR(log.x(), 0.5, 1e-6);
    if (!fly) {
        return connect_s;
    }
    const auto end = std::chrono::steady_clock::now() + 1500ms;
    while (std::chrono::steady_clock::now() < end) {
        c.send(encode(hover_setpoint(c.protocol_version(), 0, 0, 0, 0.5F)));
        std::this_thread::sleep_for(20ms);
    }
    EXPECT_NEAR(rig.drones[i]->state().z, 0.5, 0.05) << "the setpoints arrived";
    return connect_s;
}

TEST(virtual_crazyradio, a_client_connects_with_safelink_streams_logs_and_flies_over_the_radio) {
    radio_rig rig(1);
    const test::temp_dir cache;
    const double cold = connect_log_and_fly(rig, 0, cache.path());
    // The dongle was configured in cflib's order before the first packet.
    const auto r = rig.dongle->requests();
    ASSERT_GE(r.size(), 8U);
    const bytes order{radio_request::set_data_rate, radio_request::set_channel, radio_request::set_cont_carrier,
                      radio_request::set_address,   radio_request::set_power,   radio_request::set_arc,
                      radio_request::set_ard,       radio_request::ack_enable};
    EXPECT_EQ(bytes(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(order.size())), order);
    const double cached = connect_log_and_fly(rig, 0, cache.path(), false);  // landed by the watchdog by now
    std::cout << "connect over the virtual radio with safelink: " << cold << " s with the TOC download, " << cached
              << " s with the TOC cached\n";
}

TEST(virtual_crazyradio, a_firmware_0_3_dongle_gets_only_the_requests_it_knows_and_still_flies) {
    radio_rig rig(1);
    rig.dongle = std::make_shared<virtual_crazyradio>(rig.drones, 0x0003);
    rig.radios.provide(0, rig.dongle);
    const test::temp_dir cache;
    static_cast<void>(connect_log_and_fly(rig, 0, cache.path()));
    const auto r = rig.dongle->requests();
    ASSERT_GE(r.size(), 2U);
    EXPECT_EQ(bytes(r.begin(), r.begin() + 2), (bytes{radio_request::set_data_rate, radio_request::set_channel}));
    EXPECT_EQ(std::count(r.begin(), r.end(), radio_request::set_arc), 0) << "cflib's init for 0.3";
}

TEST(virtual_crazyradio, twenty_percent_loss_each_way_is_absorbed_by_retries_and_safelink) {
    radio_rig rig(1, {0.2});
    const test::temp_dir cache;
    static_cast<void>(connect_log_and_fly(rig, 0, cache.path()));
}

}  // namespace
}  // namespace maf::crazyflie
