#pragma once
// A link to one Crazyflie, configured by its URI: `udp://HOST:PORT` (the virtual Crazyflie, simulators) or
// `radio://N/CH/RATE/ADDRESS` (a Crazyradio).

#include <chrono>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "crazyflie/crtp.hpp"

namespace maf::crazyflie {

/// A link that failed (cannot open, lost); the message names the URI and how to fix it.
class link_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class link {
public:
    link() = default;
    link(const link&) = delete;
    link& operator=(const link&) = delete;
    virtual ~link() = default;
    virtual void send(const packet& p) = 0;
    /// The next packet, or nullopt after `timeout`. Datagrams that are not CRTP packets are skipped.
    [[nodiscard]] virtual std::optional<packet> receive(std::chrono::milliseconds timeout) = 0;
    [[nodiscard]] virtual const std::string& uri() const noexcept = 0;
    /// What one broadcast of this link reaches ("radio://0/80/2M": every Crazyflie on that dongle, channel and
    /// rate); empty for a link that cannot broadcast (UDP).
    [[nodiscard]] virtual std::string broadcast_domain() const { return {}; }
    /// Sends `p` to every Crazyflie of broadcast_domain(), unacked, without safelink and repeated (radio.hpp), as
    /// soon as the link's thread can; packets already waiting on the same dongle may go before or after it.
    /// Throws link_error on a link that cannot broadcast.
    virtual void broadcast(const packet& p);
};

class radio_pool;

/// Opens the link a URI names (radio links through `radios`, which shares dongles between links); throws
/// link_error (with what to check) when it cannot.
[[nodiscard]] std::unique_ptr<link> open_link(const std::string& uri, radio_pool& radios);

}  // namespace maf::crazyflie
