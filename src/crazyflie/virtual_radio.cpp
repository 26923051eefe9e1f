#include "crazyflie/virtual_radio.hpp"
#include "maf/timing.hpp"

#include <algorithm>
#include <array>

#include <fmt/format.h>

namespace maf::crazyflie {

namespace {

using namespace std::chrono_literals;

constexpr auto transfer_time = 1ms;  // a bulk OUT and IN of the dongle over USB full speed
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
            continue;  // a poll: the radio answers it, the STM32 never sees it
        }
        for (const auto& reply : model_.handle(p, t)) {
            dropped_ += radio_.queue(reply) ? 0 : 1;
        }
    }
    if (lost()) {
        return std::nullopt;  // taken, but the ack was lost: the dongle will send the packet again
    }
    return ack;
}

true_state radio_crazyflie::state() const {
    const std::lock_guard lock(mutex_);
    return model_.state();
}

bool radio_crazyflie::safelink() const {
    const std::lock_guard lock(mutex_);
    return radio_.safelink();
}

std::uint64_t radio_crazyflie::dropped() const {
    const std::lock_guard lock(mutex_);
    return dropped_;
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
        for (const auto& p : model_.advance(t)) {
            dropped_ += radio_.queue(p) ? 0 : 1;
        }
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

virtual_crazyradio::virtual_crazyradio(std::vector<std::shared_ptr<radio_crazyflie>> drones, std::uint16_t firmware)
    : drones_(std::move(drones)), firmware_(firmware) {}

void virtual_crazyradio::control(std::uint8_t request, std::uint16_t value, std::span<const std::uint8_t> data) {
    const std::lock_guard lock(mutex_);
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
            arc_ = value & 0x0FU;
            break;
        default:
            break;  // power, ARD, acks, carrier: nothing the model needs
    }
}

std::vector<std::uint8_t> virtual_crazyradio::transfer(std::span<const std::uint8_t> bytes) {
    std::this_thread::sleep_for(transfer_time);
    std::shared_ptr<radio_crazyflie> drone;
    unsigned arc = 0;
    {
        const std::lock_guard lock(mutex_);
        arc = arc_;
        for (const auto& d : drones_) {
            const auto& a = d->address();
            if (a.channel == tuned_.channel && a.rate == tuned_.rate && a.address == tuned_.address) {
                drone = d;
            }
        }
    }
    if (drone != nullptr && !bytes.empty() && bytes.size() <= 32) {
        for (unsigned attempt = 0; attempt <= arc; ++attempt) {  // the packet, then up to ARC retries
            if (auto ack = drone->air(bytes)) {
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
