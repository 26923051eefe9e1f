#include "crazyflie/radio.hpp"

#include <libusb-1.0/libusb.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <regex>
#include <thread>

#include <fmt/format.h>

namespace maf::crazyflie {

namespace {

using namespace std::chrono_literals;

constexpr std::uint16_t vendor_id = 0x1915;
constexpr std::uint16_t product_id = 0x7777;
// No ack for this long and the link is lost. A brief dropout must not end it: 100 exchanges without an ack
// (0.3 s) did, and the pilot stopped without landing. By 5 s the firmware has cut the motors (at 2 s).
constexpr auto lost_after = 5s;
constexpr std::array<std::string_view, 3> rate_names{"250K", "1M", "2M"};  // radio_address::rate
constexpr std::string_view permissions_hint =
    "check that lsusb lists 1915:7777 (a Crazyradio PA or 2.0) and that you may use it: a udev rule such as "
    "SUBSYSTEM==\"usb\", ATTRS{idVendor}==\"1915\", ATTRS{idProduct}==\"7777\", MODE=\"0664\", GROUP=\"plugdev\" "
    "in /etc/udev/rules.d/99-crazyradio.rules, your user in plugdev, and the dongle plugged in again";

}  // namespace

radio_address parse_radio_uri(const std::string& uri) {
    // As cflib reads them: the channel, rate and address may be left out (2, 2M, E7E7E7E7E7).
    static const std::regex form(R"(radio://(\d{1,3})(?:/(\d{1,3})(?:/(250K|1M|2M))?(?:/([0-9A-Fa-f]{1,10}))?)?)");
    std::smatch m;
    if (!std::regex_match(uri, m, form)) {
        throw link_error(
            fmt::format("\"{}\" is not a radio URI: expected radio://N[/CHANNEL[/RATE][/ADDRESS]], e.g. "
                        "radio://0/80/2M/E7E7E7E7E7 (rates 250K, 1M, 2M; defaults 2, 2M, E7E7E7E7E7)",
                        uri));
    }
    radio_address a;
    a.dongle = static_cast<unsigned>(std::stoul(m[1]));
    if (!m[2].matched) {
        return a;
    }
    a.channel = static_cast<unsigned>(std::stoul(m[2]));
    if (a.channel > 125) {
        throw link_error(fmt::format("{}: channel {} is beyond 125", uri, a.channel));
    }
    a.rate = m[3].str() == rate_names[0] ? 0 : m[3].str() == rate_names[1] ? 1 : 2;
    if (!m[4].matched) {
        return a;
    }
    const std::string hex = std::string(10 - m[4].length(), '0') + m[4].str();  // left-padded to 10 digits
    for (std::size_t i = 0; i < 5; ++i) {
        a.address[i] = static_cast<std::uint8_t>(std::stoul(hex.substr(2 * i, 2), nullptr, 16));
    }
    return a;
}

radio_ack parse_radio_ack(std::span<const std::uint8_t> reply) {
    radio_ack out;
    if (reply.empty()) {
        return out;
    }
    out.ack = (reply[0] & 0x01U) != 0;
    out.retransmissions = reply[0] >> 4U;  // bits 7-4 (the spec; not crazyflie-link-cpp's 2-5)
    if (out.ack) {
        out.payload.assign(reply.begin() + 1, reply.end());
    }
    return out;
}

std::vector<std::uint8_t> safelink::stamp(const packet& p) const {
    auto bytes = p.bytes();
    bytes[0] = static_cast<std::uint8_t>((bytes[0] & 0xF3U) | (up_ ? 0x08U : 0U) | (down_ ? 0x04U : 0U));
    return bytes;
}

bool safelink::accept(std::span<const std::uint8_t> payload) noexcept {
    if (payload.empty() || (((payload[0] & 0x04U) != 0) != down_)) {
        return false;  // a repeat of what was already taken
    }
    down_ = !down_;
    return true;
}

namespace {

/// A Crazyradio found by libusb.
class libusb_crazyradio final : public crazyradio_usb {
public:
    explicit libusb_crazyradio(unsigned index) {
        if (const int r = libusb_init(&usb_); r != 0) {
            throw link_error(fmt::format("cannot start libusb ({}); {}", libusb_error_name(r), permissions_hint));
        }
        libusb_device** list = nullptr;
        const auto count = libusb_get_device_list(usb_, &list);
        unsigned seen = 0;
        int opened = LIBUSB_ERROR_NO_DEVICE;
        for (ssize_t i = 0; i < count && handle_ == nullptr; ++i) {
            libusb_device_descriptor d{};
            if (libusb_get_device_descriptor(list[i], &d) == 0 && d.idVendor == vendor_id &&
                d.idProduct == product_id && seen++ == index) {
                opened = libusb_open(list[i], &handle_);
                firmware_ = d.bcdDevice;
            }
        }
        libusb_free_device_list(list, 1);
        if (handle_ == nullptr) {
            libusb_exit(usb_);
            throw link_error(fmt::format("no Crazyradio number {} ({}); {}", index,
                                         opened == LIBUSB_ERROR_NO_DEVICE ? "none found" : libusb_error_name(opened),
                                         permissions_hint));
        }
        if (libusb_set_configuration(handle_, 1) != 0 || libusb_claim_interface(handle_, 0) != 0) {
            libusb_close(handle_);
            libusb_exit(usb_);
            throw link_error(
                fmt::format("Crazyradio number {} is busy (another program holds it?); {}", index, permissions_hint));
        }
        // cflib resets the dongle on Linux before use: a radio left mid-transfer by a killed program answers
        // nothing otherwise. libusb keeps the configuration and the claim across the reset.
        if (const int r = libusb_reset_device(handle_); r != 0) {
            libusb_close(handle_);
            libusb_exit(usb_);
            throw link_error(fmt::format("Crazyradio number {} did not come back from a reset ({}); plug it in again",
                                         index, libusb_error_name(r)));
        }
    }
    ~libusb_crazyradio() override {
        libusb_release_interface(handle_, 0);
        libusb_close(handle_);
        libusb_exit(usb_);
    }
    libusb_crazyradio(const libusb_crazyradio&) = delete;
    libusb_crazyradio& operator=(const libusb_crazyradio&) = delete;

    [[nodiscard]] std::uint16_t firmware() const override { return firmware_; }

    void control(std::uint8_t r, std::uint16_t value, std::span<const std::uint8_t> data) override {
        const int done = libusb_control_transfer(handle_, 0x40, r, value, 0, const_cast<std::uint8_t*>(data.data()),
                                                 static_cast<std::uint16_t>(data.size()), 1000);
        if (done < 0) {
            throw link_error(
                fmt::format("Crazyradio: configuration request {:#04x} failed ({})", r, libusb_error_name(done)));
        }
    }

    [[nodiscard]] std::vector<std::uint8_t> transfer(std::span<const std::uint8_t> bytes) override {
        int moved = 0;
        // A dongle pulled out fails every transfer with NO_DEVICE: its drones are lost at once, not 5 s later.
        const auto failed = [](int r) {
            if (r == LIBUSB_ERROR_NO_DEVICE) {
                throw link_error(crazyradio_gone);
            }
            return r != 0;
        };
        if (failed(libusb_bulk_transfer(handle_, 0x01, const_cast<std::uint8_t*>(bytes.data()),
                                        static_cast<int>(bytes.size()), &moved, 100))) {
            return {};
        }
        std::vector<std::uint8_t> reply(64);
        if (failed(libusb_bulk_transfer(handle_, 0x81, reply.data(), static_cast<int>(reply.size()), &moved, 100))) {
            return {};
        }
        reply.resize(static_cast<std::size_t>(moved));
        return reply;
    }

private:
    libusb_context* usb_ = nullptr;
    libusb_device_handle* handle_ = nullptr;
    std::uint16_t firmware_ = 0;
};

}  // namespace

std::unique_ptr<crazyradio_usb> open_crazyradio(unsigned index) {
    return std::make_unique<libusb_crazyradio>(index);
}

// Named, not anonymous: radio_pool::impl (a member of an exported class) holds its dongles.
namespace dongles {

/// One Crazyradio dongle and its thread; every radio link on it is a `peer`.
class dongle {
public:
    struct peer {
        radio_address address;
        std::mutex mutex;
        std::condition_variable arrived;
        std::deque<packet> inbox;
        std::deque<packet> outbox;
        std::string error;  ///< set once the link is lost
        safelink bits;
        bool safe = false;
        std::chrono::steady_clock::time_point acked = std::chrono::steady_clock::now();  // the last ack
        std::optional<std::vector<std::uint8_t>> in_flight;                              // resent until acked
        bool in_flight_stamped = false;  // made under safelink: its ack flips the up bit, a raw packet's does not
    };

    dongle(unsigned index, std::shared_ptr<crazyradio_usb> usb) : usb_(std::move(usb)) {
        if (usb_->firmware() < 0x0003) {
            throw link_error(fmt::format("Crazyradio number {} has firmware {:#06x}; 0.3 or later is needed", index,
                                         usb_->firmware()));
        }
        // The init order of docs/crazyflie-protocol.md (section 3): 2M, channel 2, then from firmware 0.4 on carrier
        // off, default address, 0 dBm, ARC 3, ARD, acks on. Firmware 0.3 knows the first two only (cflib's init).
        control(radio_request::set_data_rate, 2);
        control(radio_request::set_channel, 2);
        if (usb_->firmware() >= 0x0004) {
            control(radio_request::set_cont_carrier, 0);
            configure_address({0xE7, 0xE7, 0xE7, 0xE7, 0xE7});
            control(radio_request::set_power, 3);
            control(radio_request::set_arc, 3);
            control(radio_request::set_ard, 0xA0);
            control(radio_request::ack_enable, 1);
        }
        thread_ = std::thread([this] { run(); });
    }
    ~dongle() {
        quit_ = true;
        thread_.join();
    }
    dongle(const dongle&) = delete;
    dongle& operator=(const dongle&) = delete;

    std::shared_ptr<peer> attach(const radio_address& a) {
        if (const auto version = usb_->firmware(); version >= first_crazyradio_2_firmware) {
            // Its firmware transmits nothing on channels above 100 or at 250K (legacy_usb.c): no packet would
            // ever be acked, and the drone would look off or out of range.
            const auto name = fmt::format("a Crazyradio 2.0 (firmware {:x}.{:x})", version >> 8U, version & 0xFFU);
            if (a.channel > max_crazyradio_2_channel) {
                throw link_error(
                    fmt::format("{} transmits only on channels 0 to {}, not {}: give the drone a "
                                "channel of at most {} (cfclient, Connect > Configure 2.x) and its URI too",
                                name, max_crazyradio_2_channel, a.channel, max_crazyradio_2_channel));
            }
            if (a.rate == 0) {
                throw link_error(
                    fmt::format("{} does not transmit at 250K: give the drone and its URI 1M or 2M", name));
            }
        }
        auto p = std::make_shared<peer>();
        p->address = a;
        const std::lock_guard lock(mutex_);
        peers_.push_back(p);
        return p;
    }
    void detach(const std::shared_ptr<peer>& p) {
        const std::lock_guard lock(mutex_);
        std::erase(peers_, p);
    }
    /// Queues `p` for every Crazyflie on `a`'s channel and rate; the thread sends it before it next serves a peer.
    void broadcast(const radio_address& a, const packet& p) {
        const std::lock_guard lock(mutex_);
        broadcasts_.push_back({{a.dongle, a.channel, a.rate, broadcast_address}, p.bytes()});
    }

private:
    void control(std::uint8_t r, std::uint16_t value, std::span<const std::uint8_t> data = {}) {
        usb_->control(r, value, data);
    }
    void configure_address(const std::array<std::uint8_t, 5>& a) {
        control(radio_request::set_address, 0, a);
        address_ = a;
    }
    void tune(const radio_address& a) {
        if (a.channel != channel_) {
            control(radio_request::set_channel, static_cast<std::uint16_t>(a.channel));
            channel_ = a.channel;
        }
        if (a.rate != rate_) {
            control(radio_request::set_data_rate, static_cast<std::uint16_t>(a.rate));
            rate_ = a.rate;
        }
        if (a.address != address_) {
            configure_address(a.address);
        }
    }
    /// One exchange: the bytes out, the dongle's reply back.
    radio_ack exchange(std::span<const std::uint8_t> bytes) { return parse_radio_ack(usb_->transfer(bytes)); }
    void serve(peer& p) {
        std::unique_lock lock(p.mutex);
        if (!p.error.empty()) {
            return;
        }
        if (!p.in_flight) {
            // With nothing to send, a poll (the null packet): the Crazyflie answers in its ack. Under safelink
            // every packet is stamped, polls too: the Crazyflie's radio advances its bits per packet, and with
            // fixed bits it resends its last ack payload (esb.c).
            const packet next = p.outbox.empty() ? packet{ports::link, 3, {}} : std::move(p.outbox.front());
            if (!p.outbox.empty()) {
                p.outbox.pop_front();
            }
            p.in_flight = p.safe ? p.bits.stamp(next) : next.bytes();
            p.in_flight_stamped = p.safe;
        }
        const auto bytes = *p.in_flight;
        lock.unlock();
        const radio_ack a = exchange(bytes);
        lock.lock();
        if (!a.ack) {
            if (std::chrono::steady_clock::now() - p.acked >= lost_after) {
                p.error = fmt::format("the Crazyflie stopped answering (no ack for {} s): the link is lost",
                                      std::chrono::duration<double>(lost_after).count());
                p.arrived.notify_all();
            }
            return;  // the same bytes go again next time
        }
        p.acked = std::chrono::steady_clock::now();
        // Only a stamped packet counts: a raw poll made before safelink turned on carries both bits set (cflib's
        // header), which the Crazyflie, its counters just reset to 1, takes as a repeat. Flipping for it made the
        // next stamped packet (the protocol-version request) a repeat too: dropped, and resent 250 ms later.
        if (p.in_flight_stamped) {
            p.bits.acked();
        }
        p.in_flight.reset();
        if (!a.payload.empty() && (!p.safe || p.bits.accept(a.payload))) {
            try {
                auto in = packet::parse(a.payload);
                if (!in.is_null() || !in.payload.empty()) {  // empty null packets are the Crazyflie's idle acks
                    p.inbox.push_back(std::move(in));
                    p.arrived.notify_all();
                }
            } catch (const crtp_error&) {
                // a garbled ack payload: dropped
            }
        }
    }
    /// Sends the broadcasts waiting: to the broadcast address, acks off (no Crazyflie acks it, and the dongle would
    /// only retry), broadcast_repeats times each.
    void send_broadcasts(const std::deque<std::pair<radio_address, std::vector<std::uint8_t>>>& waiting) {
        for (const auto& [to, bytes] : waiting) {
            tune(to);
            control(radio_request::ack_enable, 0);
            for (int copy = 0; copy < broadcast_repeats; ++copy) {
                static_cast<void>(usb_->transfer(bytes));  // its reply says nothing: no ack comes
            }
            control(radio_request::ack_enable, 1);
        }
    }
    void run() {
        while (!quit_) {
            std::vector<std::shared_ptr<peer>> peers;
            std::deque<std::pair<radio_address, std::vector<std::uint8_t>>> waiting;
            {
                const std::lock_guard lock(mutex_);
                peers = peers_;
                waiting.swap(broadcasts_);
            }
            try {
                send_broadcasts(waiting);
            } catch (const link_error&) {
                // Best effort by nature; a dongle that fails here fails the next exchange too, which says so to
                // every link on it.
            }
            if (peers.empty()) {
                std::this_thread::sleep_for(10ms);
                continue;
            }
            for (const auto& p : peers) {
                try {
                    tune(p->address);
                    serve(*p);
                } catch (const std::exception& e) {
                    const std::lock_guard lock(p->mutex);
                    p->error = e.what();  // reaches the agent through receive(), never vanishes
                    p->arrived.notify_all();
                }
            }
        }
    }

    std::shared_ptr<crazyradio_usb> usb_;
    unsigned channel_ = 2;
    unsigned rate_ = 2;
    std::array<std::uint8_t, 5> address_{};
    std::mutex mutex_;
    std::vector<std::shared_ptr<peer>> peers_;
    std::deque<std::pair<radio_address, std::vector<std::uint8_t>>> broadcasts_;
    std::atomic<bool> quit_{false};
    std::thread thread_;
};

class radio_link final : public link {
public:
    radio_link(std::string uri, std::shared_ptr<dongle> d, const radio_address& a)
        : uri_(std::move(uri)), dongle_(std::move(d)), peer_(dongle_->attach(a)) {
        enable_safelink();
    }
    ~radio_link() override { dongle_->detach(peer_); }

    void send(const packet& p) override {
        const std::lock_guard lock(peer_->mutex);
        check();
        if (p.is(ports::setpoint, 0)) {
            // A setpoint replaces those still waiting (a dropout queues them): the drone gets the latest
            // command when the link returns, never a backlog of stale ones.
            std::erase_if(peer_->outbox, [](const packet& q) { return q.is(ports::setpoint, 0); });
        }
        peer_->outbox.push_back(p);
    }
    std::optional<packet> receive(std::chrono::milliseconds timeout) override {
        std::unique_lock lock(peer_->mutex);
        peer_->arrived.wait_for(lock, timeout, [&] { return !peer_->inbox.empty() || !peer_->error.empty(); });
        check();
        if (peer_->inbox.empty()) {
            return std::nullopt;
        }
        packet p = std::move(peer_->inbox.front());
        peer_->inbox.pop_front();
        return p;
    }
    const std::string& uri() const noexcept override { return uri_; }
    std::string broadcast_domain() const override {
        const auto& a = peer_->address;
        return fmt::format("radio://{}/{}/{}", a.dongle, a.channel, rate_names[a.rate]);
    }
    void broadcast(const packet& p) override {
        {
            const std::lock_guard lock(peer_->mutex);
            check();
        }
        dongle_->broadcast(peer_->address, p);
    }

private:
    void check() const {
        if (!peer_->error.empty()) {
            throw link_error(fmt::format("{}: {}", uri_, peer_->error));
        }
    }
    /// `FF 05 01`, up to 10 times; the Crazyflie echoes it when it speaks safelink.
    void enable_safelink() {
        for (int attempt = 0; attempt < 10; ++attempt) {
            {
                const std::lock_guard lock(peer_->mutex);
                peer_->outbox.push_back(packet{ports::link, 3, {0x05, 0x01}});
            }
            const auto end = std::chrono::steady_clock::now() + 100ms;
            while (std::chrono::steady_clock::now() < end) {
                const auto p = receive(10ms);
                if (p && p->port == ports::link && p->payload == std::vector<std::uint8_t>{0x05, 0x01}) {
                    const std::lock_guard lock(peer_->mutex);
                    peer_->safe = true;
                    return;
                }
            }
        }  // no echo: without safelink; the client's timeouts resend what expects an answer
    }

    std::string uri_;
    std::shared_ptr<dongle> dongle_;
    std::shared_ptr<dongle::peer> peer_;
};

}  // namespace dongles

struct radio_pool::impl {
    std::mutex mutex;
    std::map<unsigned, std::weak_ptr<dongles::dongle>> open;
    std::map<unsigned, std::shared_ptr<crazyradio_usb>> provided;
};

radio_pool::radio_pool() : impl_(std::make_unique<impl>()) {}
radio_pool::~radio_pool() = default;

void radio_pool::provide(unsigned index, std::shared_ptr<crazyradio_usb> usb) {
    const std::lock_guard lock(impl_->mutex);
    impl_->provided[index] = std::move(usb);
    impl_->open.erase(index);
}

std::unique_ptr<link> radio_pool::open(const std::string& uri) {
    const radio_address a = parse_radio_uri(uri);
    std::shared_ptr<dongles::dongle> d;
    try {
        const std::lock_guard lock(impl_->mutex);
        d = impl_->open[a.dongle].lock();
        if (!d) {
            const auto provided = impl_->provided.find(a.dongle);
            d = std::make_shared<dongles::dongle>(
                a.dongle, provided != impl_->provided.end() ? provided->second : open_crazyradio(a.dongle));
            impl_->open[a.dongle] = d;
        }
    } catch (const link_error& e) {
        throw link_error(fmt::format("{}: {}", uri, e.what()));
    }
    return std::make_unique<dongles::radio_link>(uri, std::move(d), a);
}

}  // namespace maf::crazyflie
