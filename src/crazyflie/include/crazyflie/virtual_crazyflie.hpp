#pragma once
// The virtual Crazyflie: the firmware's side of CRTP (spec section 8) and a simple flight model, over UDP,
// so that CFDrone2D (or any client that follows the protocol) can be flown and tested on any machine.

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "crazyflie/crtp.hpp"

namespace maf::crazyflie {

/// The true state of a simulated drone.
struct true_state {
    double x = 0, y = 0, z = 0;
    double yaw_deg = 0;
    bool flying = false;
    bool locked = false;  ///< the setpoint watchdog cut the motors until reboot
};

/// The CRTP protocol version of today's firmware (2025.02 and later); 8 and older differ (spec section 8).
inline constexpr std::uint8_t current_protocol = 12;

/// A virtual drone's view of its link while it flew.
struct link_figures {
    double flying_s = 0;             ///< time in the air
    std::uint64_t setpoints = 0;     ///< low-level setpoints received in the air
    double setpoint_age_p50_ms = 0;  ///< the age of its last low-level setpoint, sampled every step flown on them
    double setpoint_age_p99_ms = 0;
    std::uint64_t log_packets = 0;  ///< log data packets it sent
    /// Time in the air flown by low-level setpoints: not by the high-level commander, nor with a landing planned that
    /// waits for the priority.
    double streamed_s = 0;
    std::uint64_t broadcasts = 0;  ///< packets it took from the broadcast address (radio drones)
};

/// What the firmware does with packets, without the network: replies to requests, follows setpoints
/// with a first-order response, levels out after 500 ms without a setpoint and locks after 2 s, deletes every
/// log block when one is due 1 s after the last packet received (log.c, radiolink.c). The high-level commander
/// takes off and lands (to its group mask, hlCommander.groupmask) where no low-level setpoint outranks it, and
/// the localization service's emergency stop locks the drone. A Bolt (`needs_arming`) is
/// armed only on the ground and unlocked, spins up for 0.5 s, and from protocol 9 disarms after 30 s unflown.
/// `protocol` is the firmware's version: before 9 there are no types 8 and 10, and a setpoint of a type the firmware
/// lacks is a zero setpoint (motors off), as in the firmware; hover comes as type 5 with the yaw rate negated.
class crazyflie_model {
public:
    /// `settles`: the position variances (log kalman.varPX/Y/Z) settle after a Kalman reset; false for a drone
    /// without a position fix, whose variances keep changing.
    /// `needs_arming`: a Bolt or 2.1 Brushless, whose motors spin only once armed: through the supervisor port
    /// from protocol 12, the platform port from 6 (firmware 2023.06); firmware before that has no arming.
    explicit crazyflie_model(true_state start, bool lighthouse_deck = true, std::uint8_t protocol = current_protocol,
                             bool settles = true, bool needs_arming = false);
    /// The replies to one packet received at `now_s` (seconds since boot); malformed packets are ignored.
    [[nodiscard]] std::vector<packet> handle(const packet& p, double now_s);
    /// From `at_s` on its battery is low: pm.vbat 3.2 V and pm.state 3 (low power); 4.1 V and 0 before.
    void low_battery_from(double at_s) noexcept;
    /// A packet arrived at `now_s` that needs no answer from the model (a radio's poll): the link is alive.
    void heard(double now_s) noexcept { heard_s_ = now_s; }
    /// Advances the flight model to `now_s` and returns the log packets due by then.
    [[nodiscard]] std::vector<packet> advance(double now_s);
    [[nodiscard]] const true_state& state() const noexcept { return state_; }
    [[nodiscard]] int kalman_resets() const noexcept { return kalman_resets_; }
    /// What the drone saw of its link in the air (crazyflie_sim_links.csv, `maf bench crazyflies`).
    [[nodiscard]] link_figures figures() const;

private:
    struct block {
        std::vector<log_entry> entries;
        double period_s = 0;  ///< 0: not started
        double next_s = 0;
    };
    [[nodiscard]] std::vector<packet> handle_log_settings(const packet& p);
    [[nodiscard]] std::vector<packet> handle_param(const packet& p);
    [[nodiscard]] double log_value(std::uint16_t id) const;
    /// The supervisor's answer to an arming request at `now_s` (success): taken only on the ground, unlocked.
    bool request_arming(bool arm, double now_s);
    /// Whether setpoints spin the motors: armed (a Bolt) and spun up, or armed by itself, and not locked.
    [[nodiscard]] bool can_fly() const;
    /// The high-level commander's planner (planner.c): idle, when it asks for the motors off, or flying a take-off
    /// or landing from `from_z` to `to_z` over `duration_s` from `start_s`; a landing that ends goes idle.
    struct plan {
        enum class phase { idle, flying, landing } what = phase::idle;
        double from_z = 0;
        double to_z = 0;
        double start_s = 0;
        double duration_s = 0;
    };
    /// A take-off, landing or stop at `now_s`; returns what the firmware answers: 0, 1 (refused by the planner),
    /// or EBUSY (the supervisor blocks it).
    [[nodiscard]] std::uint8_t command_high_level(const high_level& h, double now_s);

    true_state state_;
    bool deck_;
    std::uint8_t protocol_;
    bool settles_;
    bool needs_arming_;
    bool armed_ = false;
    double armed_s_ = 0;              ///< when it was last armed or disarmed
    bool flown_since_armed_ = false;  ///< the pre-flight timeout disarms only a drone that has not flown
    double now_s_ = 0;
    double reset_s_ = 0;  ///< the last Kalman reset
    double heard_s_ = 0;  ///< the last packet received: 1 s after it the firmware deletes every log block
    double low_battery_at_s_ = INFINITY;
    std::map<std::uint8_t, block> blocks_;
    setpoint setpoint_{};
    double setpoint_s_ = -1;  ///< when the last low-level setpoint arrived; < 0: none yet
    double vx_ = 0, vy_ = 0;
    double target_z_ = 0;
    std::uint8_t kalman_reset_param_ = 0;
    std::uint8_t group_mask_ = 0;  ///< hlCommander.groupmask
    plan plan_;
    /// commander.c's priority: a low-level setpoint takes it from the high-level commander until
    /// notify_setpoint_stop gives it back.
    bool low_level_ = false;
    int kalman_resets_ = 0;
    double flying_s_ = 0;
    double streamed_s_ = 0;
    std::uint64_t setpoints_flying_ = 0;
    std::uint64_t log_packets_ = 0;
    std::vector<std::uint64_t> setpoint_ages_ms_;  ///< a histogram of 1 ms bins, in the air
};

/// Faults a test can inject.
struct faults {
    double loss = 0;        ///< probability that a datagram (either way) is lost
    double latency_ms = 0;  ///< delay of every reply and log packet
    bool lighthouse_deck = true;
    std::uint8_t protocol = current_protocol;  ///< the firmware's protocol version, to rehearse older firmware
    bool estimate_settles = true;              ///< false: no position fix, the estimate never settles
    bool needs_arming = false;                 ///< a Bolt or 2.1 Brushless: the motors wait to be armed
    double low_battery_at_s = INFINITY;        ///< its battery is low from then on (0: from the start)
};

/// One virtual Crazyflie serving `udp://127.0.0.1:PORT` from a thread of its own until destroyed. The first
/// sender is its peer until quiet for 2 s; datagrams from others meanwhile are refused and counted.
class virtual_crazyflie {
public:
    using recorder = std::function<void(const std::string& uri, double t, const true_state&)>;
    /// Binds the port (throws std::runtime_error when it is taken); `record` is called 20 times a second.
    virtual_crazyflie(int port, true_state start, faults f, std::uint64_t seed, recorder record = {});
    virtual_crazyflie(const virtual_crazyflie&) = delete;
    virtual_crazyflie& operator=(const virtual_crazyflie&) = delete;
    ~virtual_crazyflie();

    [[nodiscard]] std::string uri() const;
    [[nodiscard]] true_state state() const;
    /// From now on nothing goes in or out, as when a radio link drops.
    void drop_link();
    [[nodiscard]] int kalman_resets_for_test() const;
    /// Datagrams refused because they came from another sender than the peer, which keeps the link until it
    /// has been quiet for 2 s.
    [[nodiscard]] std::uint64_t refused() const noexcept { return refused_; }
    [[nodiscard]] link_figures figures() const;

private:
    void run();
    int port_;
    int fd_ = -1;
    faults faults_;
    recorder record_;
    std::mt19937_64 rng_;
    mutable std::mutex mutex_;
    crazyflie_model model_;
    std::atomic<bool> dropped_{false};
    std::atomic<std::uint64_t> refused_{0};
    std::atomic<bool> quit_{false};
    std::thread thread_;
};

}  // namespace maf::crazyflie
