#pragma once
// A virtual Crazyradio and the radio of virtual Crazyflies, so that the radio link (radio.hpp: the dongle's
// requests, safelink, acks and retries) is tested end to end without hardware. Written from Bitcraze's
// sources: the Crazyflie's radio from crazyflie2-nrf-firmware src/esb.c, the dongle from the Crazyradio
// firmware's USB protocol (docs/crazyflie-protocol.md, sections 2 and 3).

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "crazyflie/radio.hpp"
#include "crazyflie/virtual_crazyflie.hpp"

namespace maf::crazyflie {

/// The Crazyflie's nRF51 radio (esb.c): the ack payload each received packet is answered with, safelink's
/// 1-bit counters, which take a packet once however often it is resent and resend a downlink packet until
/// the next uplink says it arrived, and the queue of packets waiting to go down (8 deep).
class esb_radio {
public:
    static constexpr std::size_t queue_length = 8;  // TXQ_LEN
    /// One packet received with a good CRC: the bytes of the ack. A packet the Crazyflie takes (new, or any
    /// without safelink) is appended to `taken`; a repeat is not.
    [[nodiscard]] std::vector<std::uint8_t> receive(std::span<const std::uint8_t> bytes, std::vector<packet>& taken);
    /// Queues a downlink packet; false when the queue is full (the packet is dropped).
    bool queue(const packet& p);
    [[nodiscard]] bool safelink() const noexcept { return has_safelink_; }
    /// Uplink packets with a payload acked but not taken, as repeats of the last one taken (under safelink);
    /// without loss there are none, since nothing is resent.
    [[nodiscard]] std::uint64_t repeats() const noexcept { return repeats_; }

private:
    enum class sent { ack, service, queued };
    void setup_tx(bool retry);

    bool has_safelink_ = false;
    std::uint64_t repeats_ = 0;
    bool curr_up_ = true;
    bool curr_down_ = true;
    std::deque<std::vector<std::uint8_t>> tx_;
    std::vector<std::uint8_t> service_;  // the answer to a safelink request; empty: none
    sent last_ = sent::ack;
    std::vector<std::uint8_t> last_bytes_{0xF3};
};

/// Radio-level faults: each transmission (a packet or its ack) is lost with `loss`; between `dropout_from_s`
/// and `dropout_to_s` (seconds since the drone started) everything is.
struct radio_faults {
    double loss = 0;
    double dropout_from_s = -1;
    double dropout_to_s = -1;
};

/// A virtual Crazyflie on the radio: the firmware's model (crazyflie_model) behind an esb_radio, on a
/// channel, rate and address, flown by a thread of its own every 2 ms. What the model sends waits in the
/// firmware's CRTP queue (200 deep, crtp.c) and goes on to the radio one packet per uplink packet received
/// (radiolink.c: "if a radio packet is received, one can be sent"), so the downlink keeps the pace of the polls.
class radio_crazyflie {
public:
    radio_crazyflie(const radio_address& address, true_state start, faults firmware, radio_faults air,
                    std::uint64_t seed, virtual_crazyflie::recorder record = {});
    radio_crazyflie(const radio_crazyflie&) = delete;
    radio_crazyflie& operator=(const radio_crazyflie&) = delete;
    ~radio_crazyflie();

    [[nodiscard]] const radio_address& address() const noexcept { return address_; }
    /// One transmission from a dongle tuned to this drone: the ack's bytes, or nullopt when the packet or
    /// its ack was lost.
    [[nodiscard]] std::optional<std::vector<std::uint8_t>> air(std::span<const std::uint8_t> bytes);
    /// One transmission to the broadcast address on its channel and rate: taken unless lost, never acked, and
    /// outside safelink.
    void hear_broadcast(std::span<const std::uint8_t> bytes);
    [[nodiscard]] true_state state() const;
    /// Whether a client turned safelink on.
    [[nodiscard]] bool safelink() const;
    static constexpr std::size_t crtp_queue_length = 200;  // CRTP_TX_QUEUE_SIZE
    /// Downlink packets dropped because the firmware's CRTP queue was full.
    [[nodiscard]] std::uint64_t dropped() const;
    /// Uplink packets its radio took for repeats (esb_radio::repeats).
    [[nodiscard]] std::uint64_t repeats() const;
    [[nodiscard]] link_figures figures() const;
    [[nodiscard]] const std::string& uri() const noexcept { return uri_; }

private:
    void run();
    [[nodiscard]] double now_s() const;
    [[nodiscard]] bool lost();                    // under mutex_
    void send_down(std::vector<packet> packets);  // under mutex_: into the CRTP queue
    radio_address address_;
    radio_faults air_;
    virtual_crazyflie::recorder record_;
    std::string uri_;
    std::chrono::steady_clock::time_point boot_;
    mutable std::mutex mutex_;
    std::mt19937_64 rng_;
    crazyflie_model model_;
    esb_radio radio_;
    std::deque<packet> crtp_;  ///< waiting for the radio
    std::uint64_t dropped_ = 0;
    std::uint64_t broadcasts_ = 0;  ///< packets heard on the broadcast address
    bool quit_ = false;
    std::thread thread_;
};

/// A Crazyradio as its USB requests see it: vendor requests tune it (values out of range are refused), a bulk
/// transfer sends one packet with up to ARC retries and answers with the status byte (bit 0 ack, bits 7-4
/// the retransmissions) and the ack payload, or 0x00 when no ack came: with acks disabled, always; to the
/// broadcast address, always, every drone on the channel and rate hearing each copy sent; with an
/// ARD in microseconds too short for the ack's payload (nRF24 timing), the ack is missed and the packet resent. Each
/// transfer takes 2 ms, as Bitcraze documents for the dongle (about 500 packets per second). The requests it got
/// are kept, in order, for tests.
class virtual_crazyradio final : public crazyradio_usb {
public:
    /// `firmware`: bcdDevice, 0x0053 for the Crazyradio PA's 0.53; from 0x0300 a Crazyradio 2.0, which sends
    /// nothing on channels above 100 or at 250K.
    explicit virtual_crazyradio(std::vector<std::shared_ptr<radio_crazyflie>> drones, std::uint16_t firmware = 0x0053);
    [[nodiscard]] std::uint16_t firmware() const override { return firmware_; }
    void control(std::uint8_t request, std::uint16_t value, std::span<const std::uint8_t> data) override;
    [[nodiscard]] std::vector<std::uint8_t> transfer(std::span<const std::uint8_t> bytes) override;
    /// From now on every request and transfer fails as libusb's do for a dongle pulled out of its port.
    void unplug();
    /// The vendor requests so far (request numbers), in order.
    [[nodiscard]] std::vector<std::uint8_t> requests() const;

private:
    std::vector<std::shared_ptr<radio_crazyflie>> drones_;
    std::uint16_t firmware_;
    mutable std::mutex mutex_;
    radio_address tuned_;
    unsigned arc_ = 3;
    bool unplugged_ = false;
    bool acks_ = true;          ///< ack enable
    std::uint16_t ard_ = 0xA0;  ///< auto retransmit delay: (n + 1) x 250 us, or 0x80 + the ack payload length
    std::vector<std::uint8_t> requests_;
};

}  // namespace maf::crazyflie
