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

TEST(virtual_crazyradio, a_crazyradio_2_refuses_channels_above_100_and_250k_with_a_clear_message) {
    // Its firmware never transmits there, so every packet went unacked and the drone seemed off or out of range.
    const auto open_on = [](std::uint16_t firmware, const std::string& uri) {
        radio_address a = parse_radio_uri(uri);
        auto drone = std::make_shared<radio_crazyflie>(a, true_state{}, faults{}, radio_faults{}, 1);
        auto dongle = std::make_shared<virtual_crazyradio>(std::vector{drone}, firmware);
        radio_pool radios;
        radios.provide(0, dongle);
        client c(open_link(uri, radios), {100ms, 3, {}});
        c.connect();
        return c.protocol_version();
    };
    for (const auto& [uri, why] : {std::pair{"radio://0/110/2M/E7E7E7E7E7",
                                             "a Crazyradio 2.0 (firmware 5.2) transmits only on channels 0 to 100, "
                                             "not 110: give the drone a channel of at most 100"},
                                   std::pair{"radio://0/80/250K/E7E7E7E7E7",
                                             "a Crazyradio 2.0 (firmware 5.2) does not transmit at 250K: give the "
                                             "drone and its URI 1M or 2M"}}) {
        try {
            static_cast<void>(open_on(0x0502, uri));
            FAIL() << uri << " connected";
        } catch (const link_error& e) {
            EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
        }
        // The virtual Crazyradio 2.0 sends nothing there either, as its firmware: without the check the connect
        // failed with no answer.
        radio_address a = parse_radio_uri(uri);
        auto drone = std::make_shared<radio_crazyflie>(a, true_state{}, faults{}, radio_faults{}, 1);
        virtual_crazyradio dongle({drone}, 0x0502);
        dongle.control(radio_request::set_channel, static_cast<std::uint16_t>(a.channel), {});
        dongle.control(radio_request::set_data_rate, static_cast<std::uint16_t>(a.rate), {});
        dongle.control(radio_request::set_address, 0, a.address);
        EXPECT_EQ(dongle.transfer(std::vector<std::uint8_t>{0xFF}), std::vector<std::uint8_t>{0x00}) << uri;
        virtual_crazyradio pa({drone}, 0x0053);
        pa.control(radio_request::set_channel, static_cast<std::uint16_t>(a.channel), {});
        pa.control(radio_request::set_data_rate, static_cast<std::uint16_t>(a.rate), {});
        pa.control(radio_request::set_address, 0, a.address);
        EXPECT_EQ(pa.transfer(std::vector<std::uint8_t>{0xFF}).at(0) & 0x01U, 0x01U) << "a PA reaches it: " << uri;
    }
    EXPECT_EQ(open_on(0x0502, "radio://0/100/2M/E7E7E7E7E7"), current_protocol) << "channel 100 at 2M works";
}

/// A virtual Crazyradio tuned by hand to a drone at `uri`, as the radio link would, with `ard`.
void tune(virtual_crazyradio& dongle, const std::string& uri, std::uint16_t ard) {
    const radio_address a = parse_radio_uri(uri);
    dongle.control(radio_request::set_channel, static_cast<std::uint16_t>(a.channel), {});
    dongle.control(radio_request::set_data_rate, static_cast<std::uint16_t>(a.rate), {});
    dongle.control(radio_request::set_address, 0, a.address);
    dongle.control(radio_request::set_ard, ard, {});
}

TEST(virtual_crazyradio, checks_its_settings_and_misses_an_ack_payload_too_long_for_the_retransmit_delay) {
    // The model ignored ack enable, ARD and power: a dongle set up as no hardware would work still flew.
    const std::string uri = "radio://0/80/2M/E7E7E7E7E7";
    auto drone = std::make_shared<radio_crazyflie>(parse_radio_uri(uri), true_state{}, faults{}, radio_faults{}, 1);
    virtual_crazyradio dongle({drone});
    EXPECT_THROW(dongle.control(radio_request::set_power, 4, {}), link_error);
    EXPECT_THROW(dongle.control(radio_request::set_arc, 16, {}), link_error);
    EXPECT_THROW(dongle.control(radio_request::set_ard, 0x40, {}), link_error);
    const bytes name_request = packet{ports::link, 1, {0}}.bytes();  // answered with "Bitcraze Crazyflie"
    const bytes poll{0xFF};
    const auto is_name = [](const bytes& reply) {
        return reply.size() > 10 && std::string(reply.begin() + 2, reply.end()).find("Bitcraze") != std::string::npos;
    };
    // 250 us: at 2M an ack of 15 payload bytes fits, the name's 20 do not; the retry's empty ack is heard.
    tune(dongle, uri, 0x00);
    ASSERT_EQ(dongle.transfer(name_request).at(0) & 0x01U, 0x01U);
    const auto missed = dongle.transfer(poll);
    EXPECT_EQ(missed.at(0), 0x11U) << "acked at the first retry";
    EXPECT_FALSE(is_name(missed));
    // 500 us, or the ack-payload mode the radio link sets (0x80 + 32): the name comes back with the first ack.
    for (const std::uint16_t ard : {std::uint16_t{0x01}, std::uint16_t{0xA0}}) {
        tune(dongle, uri, ard);
        ASSERT_EQ(dongle.transfer(name_request).at(0) & 0x01U, 0x01U);
        const auto heard = dongle.transfer(poll);
        EXPECT_EQ(heard.at(0), 0x01U) << ard;
        EXPECT_TRUE(is_name(heard)) << ard;
    }
    // Acks off: the packet goes out once and nothing comes back, though the drone took it.
    dongle.control(radio_request::ack_enable, 0, {});
    EXPECT_EQ(dongle.transfer(name_request), bytes{0x00});
    dongle.control(radio_request::ack_enable, 1, {});
    EXPECT_TRUE(is_name(dongle.transfer(poll))) << "its answer waited for the next uplink";
}

TEST(virtual_crazyradio, a_broadcast_reaches_every_drone_on_its_channel_and_rate_unacked_and_no_other) {
    std::vector<std::shared_ptr<radio_crazyflie>> drones;
    for (const char* uri : {"radio://0/80/2M/E7E7E7E7E7", "radio://0/80/2M/E7E7E7E7E8", "radio://0/90/2M/E7E7E7E7E9",
                            "radio://0/80/1M/E7E7E7E7EA"}) {
        drones.push_back(
            std::make_shared<radio_crazyflie>(parse_radio_uri(uri), true_state{}, faults{}, radio_faults{}, 1));
    }
    auto dongle = std::make_shared<virtual_crazyradio>(drones);
    radio_pool radios;
    radios.provide(0, dongle);
    const auto l = open_link("radio://0/80/2M/E7E7E7E7E7", radios);
    EXPECT_EQ(l->broadcast_domain(), "radio://0/80/2M");
    const auto before = dongle->requests().size();
    l->broadcast(encode(high_level{high_level_command::takeoff_2, all_groups, 0.4F, 0, true, 1}));
    EXPECT_TRUE(test::eventually([&] { return drones[1]->state().z > 0.35; }, 3s))
        << "a drone without a link of its own";
    EXPECT_GT(drones[0]->state().z, 0.35);
    EXPECT_EQ(drones[2]->state().z, 0) << "another channel";
    EXPECT_EQ(drones[3]->state().z, 0) << "another rate";
    const auto r = dongle->requests();
    const bytes since(r.begin() + static_cast<std::ptrdiff_t>(before), r.end());
    EXPECT_EQ(std::count(since.begin(), since.end(), radio_request::ack_enable), 2)
        << "acks off for the broadcast, then on again";
    EXPECT_EQ(std::count(since.begin(), since.end(), radio_request::set_address), 2)
        << "to the broadcast address, then back to the drone's";
    EXPECT_THROW(open_link("udp://127.0.0.1:9", radios)->broadcast(emergency_stop_request()), link_error)
        << "UDP links cannot broadcast";
}

TEST(radio_crazyflie, keeps_what_it_sends_in_the_firmware_queue_and_hands_the_radio_one_packet_per_uplink) {
    // The model queued its packets straight into the radio's 8: a burst of logs between two polls was dropped.
    const std::string uri = "radio://0/80/2M/E7E7E7E7E7";
    radio_crazyflie drone(parse_radio_uri(uri), true_state{}, faults{}, radio_faults{}, 1);
    const auto air = [&](const packet& p) { return drone.air(p.bytes()).value_or(bytes{}); };
    for (const std::uint8_t block : {std::uint8_t{1}, std::uint8_t{2}}) {
        static_cast<void>(air(encode(log_request{log_command::create_v2, block, {{7, 0}}, 0})));
        static_cast<void>(air(encode(log_request{log_command::start_v2, block, {}, 10})));
    }
    const packet null{ports::link, 3, {}};
    for (int i = 0; i < 8; ++i) {
        static_cast<void>(air(null));  // the four answers and what came since
    }
    std::this_thread::sleep_for(150ms);  // two blocks at 100 Hz: about 30 packets, no poll meanwhile
    EXPECT_EQ(drone.dropped(), 0U) << "the CRTP queue holds 200";
    int logs = 0;
    int acks = 0;
    for (; acks < 60 && logs < 25; ++acks) {
        const auto ack = air(null);
        logs += ack.size() > 1 && (ack[0] >> 4U) == ports::log ? 1 : 0;
    }
    EXPECT_GE(logs, 25) << "every log packet comes, one per poll";
    EXPECT_GE(acks, 25);
}

TEST(virtual_crazyradio, five_clients_connect_at_once_on_one_dongle_and_download_the_tables_of_contents_once) {
    // Each client downloaded both tables of contents itself, one after the other on the air.
    radio_rig rig(5);
    const auto tocs = std::make_shared<toc_store>();
    std::vector<std::unique_ptr<client>> clients;
    for (std::size_t i = 0; i < 5; ++i) {
        clients.push_back(
            std::make_unique<client>(open_link(radio_rig::uri(i), rig.radios), client_options{250ms, 20, {}, tocs}));
    }
    std::vector<std::thread> threads;
    for (auto& c : clients) {
        threads.emplace_back([&c] { c->connect(); });
    }
    for (auto& t : threads) {
        t.join();
    }
    for (const auto& c : clients) {
        EXPECT_TRUE(c->has_log("stateEstimate.x"));
        EXPECT_EQ(c->read_param("deck.bcLighthouse4"), 1);
    }
    EXPECT_EQ(tocs->downloads(), 2U) << "the log and the parameter TOC, once each for the five";
}

TEST(virtual_crazyradio, twenty_percent_loss_each_way_is_absorbed_by_retries_and_safelink) {
    radio_rig rig(1, {0.2});
    const test::temp_dir cache;
    static_cast<void>(connect_log_and_fly(rig, 0, cache.path()));
}

}  // namespace
}  // namespace maf::crazyflie
