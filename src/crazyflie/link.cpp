#include "crazyflie/link.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <regex>

#include <fmt/format.h>

#include "crazyflie/radio.hpp"
#include "maf/errors.hpp"

namespace maf::crazyflie {

void link::broadcast(const packet& /*p*/) {
    throw link_error(fmt::format("{}: this link cannot broadcast", uri()));
}

namespace {

/// One CRTP packet per datagram, on a connected socket (replies from elsewhere are dropped by the kernel).
class udp_link final : public link {
public:
    udp_link(std::string uri, const std::string& host, const std::string& port) : uri_(std::move(uri)) {
        addrinfo hints{};
        hints.ai_family = AF_INET;
        hints.ai_socktype = SOCK_DGRAM;
        addrinfo* found = nullptr;
        if (getaddrinfo(host.c_str(), port.c_str(), &hints, &found) != 0 || found == nullptr) {
            throw link_error(fmt::format("{}: cannot resolve host \"{}\"", uri_, host));
        }
        fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        const int connected = fd_ < 0 ? -1 : ::connect(fd_, found->ai_addr, found->ai_addrlen);
        freeaddrinfo(found);
        if (connected != 0) {
            const std::string why = errno_text(errno);
            if (fd_ >= 0) {
                ::close(fd_);
            }
            throw link_error(fmt::format("{}: cannot open a UDP socket: {}", uri_, why));
        }
    }
    ~udp_link() override { ::close(fd_); }

    void send(const packet& p) override {
        const auto bytes = p.bytes();
        // A refused datagram (nothing listens yet) is a lost packet: the client's timeouts handle it.
        static_cast<void>(::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL));
        sent_at_ = std::chrono::steady_clock::now().time_since_epoch().count();
    }

    std::optional<packet> receive(std::chrono::milliseconds timeout) override {
        const auto now = std::chrono::steady_clock::now();
        if (now - std::chrono::steady_clock::time_point(std::chrono::steady_clock::duration(sent_at_)) >
            keepalive_after) {
            // A Crazyradio polls a drone it has nothing for; this link does the same with the null packet, or the
            // firmware, silent for 1 s, deletes every log block (log.c).
            send(packet{ports::link, 3, {}});
        }
        const auto end = now + timeout;
        for (;;) {
            const auto left =
                std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
            pollfd pfd{fd_, POLLIN, 0};
            if (::poll(&pfd, 1, static_cast<int>(std::max<std::int64_t>(0, left.count()))) <= 0) {
                return std::nullopt;
            }
            std::uint8_t buffer[64];
            const auto n = ::recv(fd_, buffer, sizeof buffer, 0);
            if (n > 0) {
                try {
                    return packet::parse({buffer, static_cast<std::size_t>(n)});
                } catch (const crtp_error&) {
                    // not a CRTP packet: skipped, as a radio drops a garbled frame
                }
            }
            if (std::chrono::steady_clock::now() >= end) {
                return std::nullopt;
            }
        }
    }

    const std::string& uri() const noexcept override { return uri_; }

private:
    static constexpr std::chrono::milliseconds keepalive_after{100};
    std::string uri_;
    int fd_ = -1;
    std::atomic<std::chrono::steady_clock::rep> sent_at_{0};  ///< when the last datagram went (send and receive)
};

}  // namespace

std::unique_ptr<link> open_link(const std::string& uri, radio_pool& radios) {
    static const std::regex udp(R"(udp://([^:/]+):(\d{1,5}))");
    std::smatch m;
    if (std::regex_match(uri, m, udp)) {
        return std::make_unique<udp_link>(uri, m[1], m[2]);
    }
    if (uri.starts_with("radio://")) {
        return radios.open(uri);
    }
    throw link_error(
        fmt::format("\"{}\" is not a Crazyflie URI: expected udp://HOST:PORT or radio://N/CHANNEL/RATE/ADDRESS (e.g. "
                    "radio://0/80/2M/E7E7E7E7E7, rates 250K, 1M, 2M)",
                    uri));
}

}  // namespace maf::crazyflie
