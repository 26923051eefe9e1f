#include "crazyflie/virtual_radio.hpp"
#include "maf/timing.hpp"

#include <algorithm>
#include <array>

#include <fmt/format.h>

namespace maf::crazyflie {

namespace {

using namespace std::chrono_literals;

// One exchange (bulk OUT, then IN with the ack) takes 2 ms: "this protocol permits to transfer about 500 packets per
// second" (Bitcraze, the Crazyradio USB and radio protocol, wiki.bitcraze.io doc:crazyradio:usb).
constexpr auto transfer_time = 2ms;
constexpr auto flight_step = 2ms;

}  // namespace

// ---- esb_radio: crazyflie2-nrf-firmware src/esb.c, esbInterruptHandler() and setupTx() ----------------

std::vector<std::uint8_t> esb_radio::receive(std::span<const std::uint8_t> bytes, std::vector<packet>& taken) {
    if (bytes.empty()) {
        return last_bytes_;
    }
    // A safelink request, FF 05 01 (or 00): answered with its echo, and both counters reset.
    if (bytes.size() == 3 && (bytes[0] & 0xF3U) == 0xF3U && bytes[1] == 0x05) {
        has_safelink_ = bytes[2] != 0;
        service_.assign(bytes.begin(), bytes.end());
        setup_tx(false);
        curr_down_ = true;
        curr_up_ = true;
        return last_bytes_;
    }
    // A new packet: its up bit differs from the last one taken. A resent one is acked, not taken again.
    if (!has_safelink_ || ((bytes[0] & 0x08U) != 0) != curr_up_) {
        try {
            taken.push_back(packet::parse(bytes));
        } catch (const crtp_error&) {
            // the firmware passes it on, and the STM32 drops it
        }
        curr_up_ = !curr_up_;
    } else if (bytes.size() > 1) {
        ++repeats_;  // a packet with a payload that will not be taken; a poll (header only) costs nothing
    }
    // The down bit says whether the last ack payload arrived: then the next one, else the same again.
    if (!has_safelink_ || ((bytes[0] & 0x04U) != 0) != curr_down_) {
        curr_down_ = !curr_down_;
        setup_tx(false);
    } else {
        setup_tx(true);
    }
    return last_bytes_;
}

void esb_radio::setup_tx(bool retry) {
    if (retry) {
        return;  // last_bytes_ goes again
    }
    if (last_ != sent::ack && !tx_.empty()) {
        tx_.pop_front();  // what was sent arrived (also after the service packet: esb.c pops then too)
    }
    if (last_ == sent::service) {
        service_.clear();
    }
    if (!service_.empty()) {
        last_bytes_ = service_;
        last_ = sent::service;
    } else if (!tx_.empty()) {
        auto& next = tx_.front();
        if (has_safelink_) {
            next[0] = static_cast<std::uint8_t>((next[0] & 0xF3U) | (curr_down_ ? 0x04U : 0U));
        }
        last_bytes_ = next;
        last_ = sent::queued;
    } else {
        last_bytes_ = {static_cast<std::uint8_t>(0xF3U | (curr_down_ ? 0x04U : 0U))};  // the empty ack
        last_ = sent::ack;
    }
}

bool esb_radio::queue(const packet& p) {
    if (tx_.size() >= queue_length) {
        return false;
    }
    tx_.push_back(p.bytes());
    return true;
}

// ---- radio_crazyflie ----------------------------------------------------------------------------------

radio_crazyflie::radio_crazyflie(const radio_address& address, true_state start, faults firmware, radio_faults air,
                                 std::uint64_t seed, virtual_crazyflie::recorder record)
    : address_(address),
      air_(air),
      record_(std::move(record)),
      boot_(std::chrono::steady_clock::now()),
      rng_(seed),
      model_(start, firmware.lighthouse_deck, firmware.protocol, firmware.estimate_settles, firmware.needs_arming) {
    model_.low_battery_from(firmware.low_battery_at_s);
    std::string hex;
    for (const auto b : address.address) {
        hex += fmt::format("{:02X}", b);
    }
    static constexpr std::array<const char*, 3> rates{"250K", "1M", "2M"};
    uri_ = fmt::format("radio://{}/{}/{}/{}", address.dongle, address.channel, rates.at(address.rate), hex);
    thread_ = std::thread([this] { run(); });
}

radio_crazyflie::~radio_crazyflie() {
    {
        const std::lock_guard lock(mutex_);
        quit_ = true;
    }
    thread_.join();
}

double radio_crazyflie::now_s() const {
    return seconds_since(boot_);
}

bool radio_crazyflie::lost() {
    const double t = now_s();
    if (t >= air_.dropout_from_s && t < air_.dropout_to_s) {
        return true;
    }
    return air_.loss > 0 && std::uniform_real_distribution<double>(0, 1)(rng_) < air_.loss;
}

std::optional<std::vector<std::uint8_t>> radio_crazyflie::air(std::span<const std::uint8_t> bytes) {
    const std::lock_guard lock(mutex_);
    if (lost()) {
        return std::nullopt;  // the packet never arrived
    }
    std::vector<packet> taken;
    auto ack = radio_.receive(bytes, taken);
    const double t = now_s();
    for (const auto& p : taken) {
        if (p.is_null()) {
            model_.heard(t);  // a poll: the radio answers it, and the link is alive
        } else {
            send_down(model_.handle(p, t));
        }
        // The STM32 hands the radio one packet for each it received (radiolink.c), if the radio has room.
        if (!crtp_.empty() && radio_.queue(crtp_.front())) {
            crtp_.pop_front();
        }
    }
    if (lost()) {
        return std::nullopt;  // taken, but the ack was lost: the dongle will send the packet again
    }
    return ack;
}

void radio_crazyflie::hear_broadcast(std::span<const std::uint8_t> bytes) {
    const std::lock_guard lock(mutex_);
    if (lost()) {
        return;
    }
    const double t = now_s();
    try {
        const auto p = packet::parse(bytes);
        model_.heard(t);
        ++broadcasts_;
        if (!p.is_null()) {
            // radiolink.c: a broadcast is not acked, so nothing goes down for it now; the replies wait in the queue
            send_down(model_.handle(p, t));
        }
    } catch (const crtp_error&) {
        // not a CRTP packet: dropped, as the firmware drops it
    }
}

true_state radio_crazyflie::state() const {
    const std::lock_guard lock(mutex_);
    return model_.state();
}

bool radio_crazyflie::safelink() const {
    const std::lock_guard lock(mutex_);
    return radio_.safelink();
}

void radio_crazyflie::send_down(std::vector<packet> packets) {
    for (auto& p : packets) {
        if (crtp_.size() < crtp_queue_length) {
            crtp_.push_back(std::move(p));
        } else {
            ++dropped_;  // crtpSendPacket does not block: a full queue drops the packet
        }
    }
}

std::uint64_t radio_crazyflie::dropped() const {
    const std::lock_guard lock(mutex_);
    return dropped_;
}

link_figures radio_crazyflie::figures() const {
    const std::lock_guard lock(mutex_);
    link_figures f = model_.figures();
    f.broadcasts = broadcasts_;
    return f;
}

std::uint64_t radio_crazyflie::repeats() const {
    const std::lock_guard lock(mutex_);
    return radio_.repeats();
}

void radio_crazyflie::run() {
    double next_record = 0;
    for (;;) {
        std::this_thread::sleep_for(flight_step);
        const std::lock_guard lock(mutex_);
        if (quit_) {
            break;
        }
        const double t = now_s();
        send_down(model_.advance(t));
        if (record_ && t >= next_record) {
            next_record = t + 0.05;
            record_(uri_, t, model_.state());
        }
    }
    if (record_) {  // the state it ended in
        const std::lock_guard lock(mutex_);
        record_(uri_, now_s(), model_.state());
    }
}

// ---- virtual_crazyradio -------------------------------------------------------------------------------

namespace {

/// Whether an ack with `payload` bytes arrives within the retransmit delay `ard` at `rate` (0 250K, 1 1M, 2 2M).
bool ack_heard(std::size_t payload, std::uint16_t ard, unsigned rate) {
    if (ard >= 0x80) {
        return payload <= static_cast<std::size_t>(ard - 0x80U);  // the dongle waits for this long a payload
    }
    // nRF24: the ack (preamble, 5 address bytes, 9 control bits, the payload, 2 CRC bytes) must be in before
    // the retransmit delay ends, after 130 us of turnaround; at 2M a 32-byte payload needs 500 us.
    const double bits_per_us = rate == 2 ? 2 : rate == 1 ? 1 : 0.25;
    const double ack_us = 130 + static_cast<double>((1 + 5 + 2 + payload + 2) * 8) / bits_per_us;
    return ack_us <= (ard + 1) * 250.0;
}

}  // namespace

virtual_crazyradio::virtual_crazyradio(std::vector<std::shared_ptr<radio_crazyflie>> drones, std::uint16_t firmware)
    : drones_(std::move(drones)), firmware_(firmware) {}

void virtual_crazyradio::unplug() {
    const std::lock_guard lock(mutex_);
    unplugged_ = true;
}

void virtual_crazyradio::control(std::uint8_t request, std::uint16_t value, std::span<const std::uint8_t> data) {
    const std::lock_guard lock(mutex_);
    if (unplugged_) {
        throw link_error(crazyradio_gone);
    }
    requests_.push_back(request);
    switch (request) {
        case radio_request::set_channel:
            if (value > 125) {
                throw link_error(fmt::format("Crazyradio: channel {} is beyond 125", value));
            }
            tuned_.channel = value;
            break;
        case radio_request::set_data_rate:
            if (value > 2) {
                throw link_error(fmt::format("Crazyradio: data rate {} is not 0, 1 or 2", value));
            }
            tuned_.rate = value;
            break;
        case radio_request::set_address:
            if (data.size() != tuned_.address.size()) {
                throw link_error(fmt::format("Crazyradio: an address of {} bytes, expected 5", data.size()));
            }
            std::copy(data.begin(), data.end(), tuned_.address.begin());
            break;
        case radio_request::set_arc:
            if (value > 15) {
                throw link_error(fmt::format("Crazyradio: ARC {} is beyond 15", value));
            }
            arc_ = value;
            break;
        case radio_request::set_ard:
            if (value > 0x0F && (value < 0x80 || value > 0x80 + 32)) {
                throw link_error(fmt::format("Crazyradio: ARD {:#x} is neither 0 to 0x0F nor 0x80 to 0xA0", value));
            }
            ard_ = value;
            break;
        case radio_request::set_power:
            if (value > 3) {
                throw link_error(fmt::format("Crazyradio: power {} is beyond 3 (0 dBm)", value));
            }
            break;
        case radio_request::ack_enable:
            acks_ = value != 0;
            break;
        default:
            break;  // the carrier: nothing the model needs
    }
}

std::vector<std::uint8_t> virtual_crazyradio::transfer(std::span<const std::uint8_t> bytes) {
    std::this_thread::sleep_for(transfer_time);
    std::shared_ptr<radio_crazyflie> drone;
    std::vector<std::shared_ptr<radio_crazyflie>> listeners;
    bool tuned_address_is_broadcast = false;
    unsigned arc = 0;
    bool acks = true;
    std::uint16_t ard = 0;
    unsigned rate = 0;
    {
        const std::lock_guard lock(mutex_);
        if (unplugged_) {
            throw link_error(crazyradio_gone);
        }
        arc = arc_;
        acks = acks_;
        ard = ard_;
        rate = tuned_.rate;
        tuned_address_is_broadcast = tuned_.address == broadcast_address;
        if (firmware_ >= first_crazyradio_2_firmware &&
            (tuned_.channel > max_crazyradio_2_channel || tuned_.rate == 0)) {
            return {0x00};  // a Crazyradio 2.0 sends nothing there (legacy_usb.c): never acked
        }
        for (const auto& d : drones_) {
            const auto& a = d->address();
            if (a.channel == tuned_.channel && a.rate == tuned_.rate &&
                (a.address == tuned_.address || tuned_.address == broadcast_address)) {
                drone = d;
                listeners.push_back(d);
            }
        }
    }
    if (tuned_address_is_broadcast) {
        // No Crazyflie acks the broadcast address: with acks on the dongle sends it ARC more times for nothing.
        for (unsigned copy = 0; copy <= (acks ? arc : 0U) && !bytes.empty() && bytes.size() <= 32; ++copy) {
            for (const auto& d : listeners) {
                d->hear_broadcast(bytes);
            }
        }
        return {0x00};
    }
    if (drone != nullptr && !bytes.empty() && bytes.size() <= 32) {
        for (unsigned attempt = 0; attempt <= arc; ++attempt) {  // the packet, then up to ARC retries
            auto ack = drone->air(bytes);
            if (!acks) {
                return {0x00};  // sent once, no ack awaited
            }
            if (ack && ack_heard(ack->size(), ard, rate)) {
                std::vector<std::uint8_t> reply{static_cast<std::uint8_t>(0x01U | attempt << 4U)};
                reply.insert(reply.end(), ack->begin(), ack->end());
                return reply;
            }
        }
    }
    return {0x00};  // no ack
}

std::vector<std::uint8_t> virtual_crazyradio::requests() const {
    const std::lock_guard lock(mutex_);
    return requests_;
}

}  // namespace maf::crazyflie
