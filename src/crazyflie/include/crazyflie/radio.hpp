#pragma once
// The Crazyradio (PA and 2.0) side of `radio://` links (spec sections 2 and 3): the dongle's USB
// configuration, the polling loop, safelink, acks and retries, and link-loss detection. One radio thread
// serves every Crazyflie on the dongle, switching address (and channel, rate) per packet.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "crazyflie/link.hpp"

namespace maf::crazyflie {

/// The address every Crazyflie's radio listens on beside its own (esb.c, local address 1): what a dongle sends
/// there reaches every Crazyflie on its channel and rate, which takes it without acking it or checking safelink.
inline constexpr std::array<std::uint8_t, 5> broadcast_address{0xFF, 0xE7, 0xE7, 0xE7, 0xE7};
/// How many times a broadcast goes out: unacked, each copy may be lost, and a Crazyflie takes every copy it hears,
/// so broadcasts carry commands that a repeat leaves unchanged (a landing under way is not planned again).
inline constexpr int broadcast_repeats = 5;

/// What a `radio://N/CH/RATE/ADDRESS` URI says.
struct radio_address {
    unsigned dongle = 0;
    unsigned channel = 2;                                               ///< 0..125
    unsigned rate = 2;                                                  ///< 0 = 250K, 1 = 1M, 2 = 2M
    std::array<std::uint8_t, 5> address{0xE7, 0xE7, 0xE7, 0xE7, 0xE7};  ///< most significant byte first
};
/// Throws link_error with the expected form when `uri` is not a radio URI.
[[nodiscard]] radio_address parse_radio_uri(const std::string& uri);

/// The reply the dongle gives to one exchange: ack status and the Crazyflie's payload.
struct radio_ack {
    bool ack = false;
    unsigned retransmissions = 0;
    std::vector<std::uint8_t> payload;  ///< a CRTP packet from the Crazyflie, maybe empty
};
/// Reads the dongle's reply (status byte, then the ack payload; a lone 0x00 on the 2.0 is no ack).
[[nodiscard]] radio_ack parse_radio_ack(std::span<const std::uint8_t> reply);

/// Safelink's up and down bits (bits 3 and 2 of the header) for one Crazyflie.
class safelink {
public:
    /// The bytes to send for `p`, stamped with the up bit and the down bit expected next.
    [[nodiscard]] std::vector<std::uint8_t> stamp(const packet& p) const;
    /// After an acked uplink: flip the up bit.
    void acked() noexcept { up_ = !up_; }
    /// A downlink payload: true (and the down bit flips) when it is the one expected; false for a repeat.
    [[nodiscard]] bool accept(std::span<const std::uint8_t> payload) noexcept;

private:
    bool up_ = false;
    bool down_ = false;
};

/// The Crazyradio's vendor requests (docs/crazyflie-protocol.md, section 3).
namespace radio_request {
inline constexpr std::uint8_t set_channel = 0x01;
inline constexpr std::uint8_t set_address = 0x02;
inline constexpr std::uint8_t set_data_rate = 0x03;
inline constexpr std::uint8_t set_power = 0x04;
inline constexpr std::uint8_t set_ard = 0x05;
inline constexpr std::uint8_t set_arc = 0x06;
inline constexpr std::uint8_t ack_enable = 0x10;
inline constexpr std::uint8_t set_cont_carrier = 0x20;
}  // namespace radio_request

/// A Crazyradio 2.0 reports a bcdDevice of 0x0300 or more (the PA's firmware is 0.x); it transmits only on
/// channels up to 100 and not at 250K (crazyradio2-firmware legacy_usb.c), which the radio link refuses.
inline constexpr std::uint16_t first_crazyradio_2_firmware = 0x0300;
inline constexpr unsigned max_crazyradio_2_channel = 100;

/// What a transfer to a dongle that was pulled out says (libusb's LIBUSB_ERROR_NO_DEVICE).
inline constexpr const char* crazyradio_gone = "the Crazyradio is gone (LIBUSB_ERROR_NO_DEVICE): was it unplugged?";

/// The USB side of a Crazyradio, all the radio link needs of it (spec section 3): the real dongle through
/// libusb, or a model of one for tests (crazyflie/virtual_radio.hpp).
class crazyradio_usb {
public:
    crazyradio_usb() = default;
    crazyradio_usb(const crazyradio_usb&) = delete;
    crazyradio_usb& operator=(const crazyradio_usb&) = delete;
    virtual ~crazyradio_usb() = default;
    /// The dongle's firmware version (bcdDevice, 0x0003 for 0.3).
    [[nodiscard]] virtual std::uint16_t firmware() const = 0;
    /// A vendor request to the device (bmRequestType 0x40); throws link_error when it fails.
    virtual void control(std::uint8_t request, std::uint16_t value, std::span<const std::uint8_t> data) = 0;
    /// `bytes` to bulk OUT 0x01, then the reply from bulk IN 0x81 (status byte, ack payload); empty when a
    /// transfer fails or times out.
    [[nodiscard]] virtual std::vector<std::uint8_t> transfer(std::span<const std::uint8_t> bytes) = 0;
};

/// Opens Crazyradio number `index` through libusb (configured, interface claimed); throws link_error with
/// the USB permissions to check when none answers.
[[nodiscard]] std::unique_ptr<crazyradio_usb> open_crazyradio(unsigned index);

/// The Crazyradios of a run: links to Crazyflies on one dongle share it and its thread. Owned by the run
/// (a run service, context::services), not by the process.
class radio_pool {
public:
    radio_pool();
    ~radio_pool();
    /// A link to the Crazyflie at `uri` through its dongle, opened on first use; throws link_error (with the
    /// USB permissions to check) when no Crazyradio answers.
    [[nodiscard]] std::unique_ptr<link> open(const std::string& uri);
    /// From now on dongle `index` is `usb` (a virtual Crazyradio), not a device found by libusb.
    void provide(unsigned index, std::shared_ptr<crazyradio_usb> usb);

private:
    struct impl;
    std::unique_ptr<impl> impl_;
};

}  // namespace maf::crazyflie
