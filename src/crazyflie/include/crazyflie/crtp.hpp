#pragma once
// CRTP, the Crazyflie's packet protocol (docs/crazyflie-protocol.md, sections 1 and 5 to 8): packets and the messages
// that CFDrone2D and the virtual Crazyflie exchange, encoded and decoded with strict length checks.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace maf::crazyflie {

/// A packet or message that cannot be decoded: the message says what was expected and what was found.
class crtp_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

namespace ports {
inline constexpr std::uint8_t console = 0;
inline constexpr std::uint8_t param = 2;
inline constexpr std::uint8_t commander = 3;
inline constexpr std::uint8_t memory = 4;
inline constexpr std::uint8_t log = 5;
inline constexpr std::uint8_t localization = 6;
inline constexpr std::uint8_t setpoint = 7;
inline constexpr std::uint8_t high_level = 8;
inline constexpr std::uint8_t supervisor = 9;
inline constexpr std::uint8_t platform = 13;
inline constexpr std::uint8_t link = 15;
}  // namespace ports

inline constexpr std::size_t max_payload = 30;

/// One CRTP packet: port, channel and up to 30 payload bytes.
struct packet {
    std::uint8_t port = 0;
    std::uint8_t channel = 0;
    std::vector<std::uint8_t> payload;

    /// The header byte then the payload; the link bits are set as cflib sets them.
    [[nodiscard]] std::vector<std::uint8_t> bytes() const;
    /// Throws crtp_error on an empty datagram or one over 31 bytes. The null packet decodes as port 15
    /// channel 3.
    [[nodiscard]] static packet parse(std::span<const std::uint8_t> bytes);
    [[nodiscard]] bool is(std::uint8_t p, std::uint8_t c) const noexcept { return port == p && channel == c; }
    [[nodiscard]] bool is_null() const noexcept { return port == ports::link && channel == 3; }
};

/// Reads little-endian fields out of a payload, never past its end.
class reader {
public:
    reader(std::span<const std::uint8_t> bytes, const char* what) : bytes_(bytes), what_(what) {}
    [[nodiscard]] std::uint8_t u8();
    [[nodiscard]] std::uint16_t u16();
    [[nodiscard]] std::uint32_t u24();
    [[nodiscard]] std::uint32_t u32();
    [[nodiscard]] float f32();
    [[nodiscard]] std::string cstring();
    [[nodiscard]] std::span<const std::uint8_t> rest();
    [[nodiscard]] std::size_t left() const noexcept { return bytes_.size() - at_; }
    /// Throws unless every byte was read.
    void finish() const;

private:
    void need(std::size_t n) const;
    std::span<const std::uint8_t> bytes_;
    const char* what_;
    std::size_t at_ = 0;
};

/// Builds a payload.
class writer {
public:
    writer& u8(std::uint8_t v);
    writer& u16(std::uint16_t v);
    writer& u24(std::uint32_t v);
    writer& u32(std::uint32_t v);
    writer& f32(float v);
    writer& cstring(const std::string& s);
    writer& raw(std::span<const std::uint8_t> b);
    /// The packet; throws crtp_error when the payload is over 30 bytes.
    [[nodiscard]] packet to(std::uint8_t port, std::uint8_t channel) const;

private:
    std::vector<std::uint8_t> bytes_;
};

// ---- Table of contents (log: port 5, param: port 2; channel 0) --------------------------------------
inline constexpr std::uint8_t toc_item_v2 = 0x02;
inline constexpr std::uint8_t toc_info_v2 = 0x03;

struct toc_info {
    std::uint16_t count = 0;
    std::uint32_t crc = 0;
    std::uint8_t max_blocks = 16;  ///< log only
    std::uint8_t max_ops = 128;    ///< log only
};
struct toc_item {
    std::uint16_t id = 0;
    std::uint8_t type = 0;
    std::string group;
    std::string name;
    [[nodiscard]] std::string full_name() const { return group + "." + name; }
};
[[nodiscard]] packet toc_info_request(std::uint8_t port);
[[nodiscard]] packet toc_item_request(std::uint8_t port, std::uint16_t id);
/// Log replies carry max_blocks and max_ops; param replies end after the CRC.
[[nodiscard]] packet encode(std::uint8_t port, const toc_info& info);
[[nodiscard]] toc_info decode_toc_info(const packet& p);
[[nodiscard]] packet encode(std::uint8_t port, const toc_item& item);
/// nullopt for the reply to an id out of range (the lone command byte).
[[nodiscard]] std::optional<toc_item> decode_toc_item(const packet& p);

// ---- Log settings (port 5 channel 1) and data (channel 2) -----------------------------------------
namespace log_command {
inline constexpr std::uint8_t remove = 0x02;
inline constexpr std::uint8_t start = 0x03;  ///< period in 10 ms units, one byte: what cflib sends
inline constexpr std::uint8_t stop = 0x04;
inline constexpr std::uint8_t reset = 0x05;
inline constexpr std::uint8_t create_v2 = 0x06;
inline constexpr std::uint8_t append_v2 = 0x07;  ///< more entries for a block create_v2 made
inline constexpr std::uint8_t start_v2 = 0x08;
}  // namespace log_command

// ---- Values of log and parameter variables ------------------------------------------------------------
/// How the value of a log or parameter variable is laid out (little-endian), as the firmware's type codes say.
enum class value_kind : std::uint8_t { none, u8, u16, u32, u64, i8, i16, i32, i64, f16, f32, f64 };
/// The kind of a log type: 1..8 are uint8, uint16, uint32, int8, int16, int32, float, FP16 (log.h); none else.
[[nodiscard]] value_kind log_value_kind(std::uint8_t type) noexcept;
/// The kind of a parameter's TOC type byte, by its low nibble (param.h: 0x08 uint8 ... 0x06 float, 0x07 double).
[[nodiscard]] value_kind param_value_kind(std::uint8_t type) noexcept;
/// Bytes of a value of `kind`; 0 for none.
[[nodiscard]] std::size_t value_size(value_kind kind) noexcept;
/// Whether maf reads and writes values of `kind` (all but none and the 64-bit ones).
[[nodiscard]] bool value_supported(value_kind kind) noexcept;
/// The value of `kind` at `r`. Throws crtp_error for a kind that is not supported, or too few bytes.
[[nodiscard]] double read_value(reader& r, value_kind kind);
/// `v` as a value of `kind`: an integer kind takes `v` toward zero (clamped to the 32-bit range, then its low
/// bytes, as a cast does), FP16 flushes what is too small to zero and what is too large to infinity. Throws
/// crtp_error for a kind that is not supported.
void write_value(writer& w, value_kind kind, double v);

/// Sizes of the log types 1..8 (uint8 ... FP16); 0 for an unknown type.
[[nodiscard]] inline std::size_t log_type_size(std::uint8_t type) noexcept {
    return value_size(log_value_kind(type));
}

struct log_entry {
    std::uint8_t type;  ///< 1..8
    std::uint16_t id;
};
/// A log settings request: create_v2 and append_v2 (block and entries), start_v2 and start (block and
/// period_ms, a multiple of 10 ms up to 2550 for start), stop, remove, reset (no block).
struct log_request {
    std::uint8_t command = 0;
    std::uint8_t block = 0;
    std::vector<log_entry> entries;
    std::uint16_t period_ms = 0;
};
[[nodiscard]] packet encode(const log_request& r);
[[nodiscard]] log_request decode_log_request(const packet& p);

struct log_reply {
    std::uint8_t command = 0;
    std::uint8_t block = 0;
    std::uint8_t error = 0;  ///< 0, or an errno (EEXIST 17 on create counts as success)
};
[[nodiscard]] packet encode(const log_reply& r);
[[nodiscard]] log_reply decode_log_reply(const packet& p);

struct log_data {
    std::uint8_t block = 0;
    std::uint32_t timestamp_ms = 0;  ///< 24 bits
    std::vector<std::uint8_t> values;
};
[[nodiscard]] packet encode(const log_data& d);
[[nodiscard]] log_data decode_log_data(const packet& p);

// ---- Parameters (port 2: channel 1 read, channel 2 write) ------------------------------------------
/// Size of a parameter type (the low bits of the TOC type byte); 0 for an unknown type.
[[nodiscard]] inline std::size_t param_type_size(std::uint8_t type) noexcept {
    return value_size(param_value_kind(type));
}
inline constexpr std::uint8_t param_read_only = 0x40;

[[nodiscard]] packet param_read_request(std::uint16_t id);
[[nodiscard]] std::uint16_t decode_param_read_request(const packet& p);
struct param_value {
    std::uint16_t id = 0;
    std::uint8_t status = 0;  ///< read replies: 0 or ENOENT
    std::vector<std::uint8_t> value;
};
[[nodiscard]] packet encode_param_read_reply(const param_value& v);
[[nodiscard]] param_value decode_param_read_reply(const packet& p);
[[nodiscard]] packet param_write_request(std::uint16_t id, std::span<const std::uint8_t> value);
[[nodiscard]] param_value decode_param_write(const packet& p);

// ---- Commander (port 7 generic setpoints, port 8 high-level) ---------------------------------------
namespace setpoint_type {
inline constexpr std::uint8_t stop = 0;
inline constexpr std::uint8_t hover_legacy = 5;  ///< hover for protocol <= 8, its yaw rate negated
inline constexpr std::uint8_t velocity_world = 8;
inline constexpr std::uint8_t hover = 10;  ///< protocol >= 9 (firmware 2025.02 and later)
}  // namespace setpoint_type
/// The first protocol version with setpoint types 8 and 10.
inline constexpr std::uint8_t first_protocol_with_hover = 9;

struct setpoint {
    std::uint8_t type = setpoint_type::stop;
    float a = 0, b = 0, c = 0, d = 0;  ///< hover: vx, vy, yaw_rate, z; velocity_world: vx, vy, vz, yaw_rate
};
[[nodiscard]] packet encode(const setpoint& s);
[[nodiscard]] setpoint decode_setpoint(const packet& p);
/// A hover setpoint (body-frame vx, vy in m/s, yaw rate in deg/s counter-clockwise, absolute z) as the
/// firmware of `protocol` reads it: type 10, or for protocol 8 and older type 5 with the yaw rate negated,
/// as cflib sends it. That firmware reads type 10 as a zero setpoint: motors off.
[[nodiscard]] setpoint hover_setpoint(std::uint8_t protocol, float vx, float vy, float yaw_rate, float z);
[[nodiscard]] packet notify_setpoint_stop(std::uint32_t remain_valid_ms);

namespace high_level_command {
inline constexpr std::uint8_t stop = 3;
inline constexpr std::uint8_t takeoff_2 = 7;
inline constexpr std::uint8_t land_2 = 8;
}  // namespace high_level_command
struct high_level {
    std::uint8_t command = 0;
    std::uint8_t group_mask = 0;
    float height = 0;
    float yaw = 0;
    bool use_current_yaw = false;
    float duration_s = 0;
};
[[nodiscard]] packet encode(const high_level& h);
[[nodiscard]] high_level decode_high_level(const packet& p);
/// The group mask of a command for every drone, whatever its groups.
inline constexpr std::uint8_t all_groups = 0;
/// Whether a drone whose parameter hlCommander.groupmask is `drone_mask` follows a command sent to `command_mask`
/// (crtp_commander_high_level.c isInGroup): every drone follows all_groups, else those sharing a bit.
[[nodiscard]] constexpr bool in_group(std::uint8_t command_mask, std::uint8_t drone_mask) noexcept {
    return command_mask == all_groups || (command_mask & drone_mask) != 0;
}
/// How far along a take-off or landing of the high-level commander is at `tau`, the fraction of its duration gone
/// (clamped to 0..1): the planner's 7th-order polynomial with no velocity, acceleration or jerk at either end
/// (planner.c, piecewise_plan_7th_order_no_jerk): 0.5 at half time, about 0.29 at 0.4.
[[nodiscard]] double planner_progress(double tau) noexcept;
/// The localization service's emergency stop (port 6 channel 1, `03`; crtp_localization_service.c): the supervisor
/// cuts the motors and locks the drone until it is rebooted. Unanswered.
[[nodiscard]] packet emergency_stop_request();

// ---- Connecting (link, platform, memory) -----------------------------------------------------------
[[nodiscard]] packet name_request();                       ///< port 15 channel 1 `00`
[[nodiscard]] packet name_reply(const std::string& name);  ///< zero-padded to 30 bytes
[[nodiscard]] packet protocol_version_request();           ///< port 13 channel 1 `00`
/// The Kalman filter's position variances (log kalman.varPX/Y/Z, m^2) never exceed this: without measurements
/// they sit flat at it (MAX_COVARIANCE, clamped every step in the firmware's kalman_core.c).
inline constexpr double kalman_variance_ceiling = 100;
/// lighthouse.status (log, uint8) once the base stations' sweeps reach the estimator; 0: no base station
/// received, 1: received but their geometry or calibration missing (lighthouse_core.c).
inline constexpr std::uint8_t lighthouse_to_estimator = 2;
/// The bits of the log variable supervisor.info (uint16, firmware 2023.06 and later; supervisor.c).
namespace supervisor_info {
inline constexpr std::uint16_t can_arm = 0x0001;
inline constexpr std::uint16_t is_armed = 0x0002;
inline constexpr std::uint16_t auto_arm = 0x0004;  ///< a brushed Crazyflie, armed by itself
inline constexpr std::uint16_t can_fly = 0x0008;   ///< armed and spun up: ready to fly (or flying)
inline constexpr std::uint16_t is_flying = 0x0010;
inline constexpr std::uint16_t is_tumbled = 0x0020;
inline constexpr std::uint16_t is_locked = 0x0040;
}  // namespace supervisor_info
/// The first protocol version with the supervisor port.
inline constexpr std::uint8_t first_protocol_with_supervisor = 12;
/// The first protocol version that arms (firmware 2023.06): through the platform port until the supervisor port.
inline constexpr std::uint8_t first_protocol_with_arming = 6;
/// The arming request for firmware of `protocol`: the supervisor's (port 9 channel 1 `01, arm`) from protocol 12,
/// before it the platform command (port 13 channel 0 `01, arm`; platformservice.c `armSystem`), as cflib falls
/// back. The Bolt and the 2.1 Brushless spin their motors only once armed; a brushed Crazyflie says yes.
[[nodiscard]] packet arming_request(bool arm, std::uint8_t protocol = first_protocol_with_supervisor);
struct arming_reply {
    bool success = false;
    bool armed = false;
};
/// The supervisor's `0x81, success, is_armed` or the platform port's `01, success, is_armed`; nullopt for
/// another packet (firmware before protocol 6 echoes the platform command unchanged, two bytes).
[[nodiscard]] std::optional<arming_reply> decode_arming_reply(const packet& p);

/// As the firmware answers: `00`, then the version as a 4-byte little-endian int.
[[nodiscard]] packet protocol_version_reply(std::uint8_t version);
/// Takes 2 to 5 bytes (`00` and the version in the next byte, as cflib reads it).
[[nodiscard]] std::uint8_t decode_protocol_version(const packet& p);
[[nodiscard]] packet memory_count_request();  ///< port 4 channel 0 `01`

}  // namespace maf::crazyflie
