#pragma once
// The pilot of a CFDrone2D as a state machine, without threads or sockets: from what the drone reports at each
// tick of 50 ms, what to send it (settle on the ground, arm, take off, fly the controller's command, notice radio
// gaps, land, cut the motors). CFDrone2D's pilot thread feeds it and sends what it says.

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <spdlog/common.h>

#include "crazyflie/crtp.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::crazyflie {

/// `ready`: on the ground, armed if need be, waiting for the fleet's take-off (pilot_settings::take_off_together).
enum class flight_phase { grounded, arming, ready, taking_off, flying, landing, landed };

/// The estimate has settled when, over the last `variance_samples` samples of kalman.varPX/Y/Z taken every
/// `variance_period_ms` (as cflib's reset_estimator does), each moved less than `settled_spread`, each is at most
/// the drone's `max_position_variance`, and, with a Lighthouse deck, lighthouse.status says the base stations'
/// sweeps reach the estimator. Without measurements the filter holds its variances flat at its ceiling
/// (kalman_variance_ceiling), which the spread alone takes for settled.
inline constexpr std::uint16_t variance_period_ms = 500;
inline constexpr std::size_t variance_samples = 10;
inline constexpr double settled_spread = 0.001;

/// Whether a drone's position estimate can be flown on, from the samples its variance log delivers.
class estimate_watch {
public:
    /// `max_variance`: the largest variance (m^2) taken for a fix; `lighthouse`: a Lighthouse deck is present,
    /// and its status is logged beside the variances.
    estimate_watch(double max_variance, bool lighthouse) : max_variance_(max_variance), lighthouse_(lighthouse) {}
    /// One sample: the three variances and, with a Lighthouse deck, lighthouse.status.
    void add(const std::array<double, 3>& variances, std::uint8_t lighthouse_status = lighthouse_to_estimator);
    /// Empty once the estimate has settled; otherwise what is not yet right, for the log.
    [[nodiscard]] std::string problem() const;

private:
    struct sample {
        std::array<double, 3> variances;
        std::uint8_t lighthouse_status;
    };
    double max_variance_;
    bool lighthouse_;
    std::deque<sample> samples_;  ///< the last variance_samples, newest last
};

/// How a CFDrone2D flies (its config).
struct pilot_settings {
    std::string uri;  ///< for messages
    double default_height = 0.55;
    double kalman_settle_s = 0;      ///< at least this long on the ground before taking off
    double estimate_timeout_s = 10;  ///< an estimate not settled by then: no take-off, an error
    std::optional<swarm::vec2> initial_position;
    double start_tolerance_m = 0.5;           ///< how far from `initial_position` the drone may estimate it is
    bool arm = false;                         ///< arm just before take-off (firmware from 2023.06, protocol 6)
    double takeoff_battery_v = 3.7;           ///< no take-off below this pm.vbat (V)
    std::optional<swarm::limits> geofence{};  ///< the arena: a drone whose estimate leaves it lands
    double geofence_margin_m = 0.3;           ///< by more than this
    /// Once ready, wait for take_off(): the fleet takes its drones off together, by the high-level commander.
    /// Otherwise climb at once, by setpoints.
    bool take_off_together = false;
    /// A 3D drone's heights {min, max} (CFDrone3D): flying, it is commanded by velocity-world setpoints with the
    /// controller's vz, slowed to stay in the band; an estimate above max by more than geofence_margin_m lands it.
    std::optional<std::pair<double, double>> altitude_band{};
};

/// Take-offs and landings by the high-level commander take this long (s): the height at 0.5 m/s on average (as
/// cflib's and Crazyswarm's examples), at least 1 s.
[[nodiscard]] double high_level_duration_s(const pilot_settings& s) noexcept;
/// The height a landing by the high-level commander ends at (m): then the planner goes idle, the motors off.
inline constexpr double landing_height = 0.05;

/// pm.state (the firmware's power state, pm.h) when the battery is low: the drone must land.
inline constexpr int power_low = 3;

/// After an arming request the motors spin up (ARMING_SPINUP_TIMEOUT_MS, 2 s, in the firmware): the pilot waits
/// this long for supervisor.info to say the drone can fly. It arms only once the estimate has settled, as the
/// firmware disarms a drone that has not flown 30 s after arming (PREFLIGHT_TIMEOUT_MS, from 2025.02).
inline constexpr double spin_up_timeout_s = 3;

/// What the drone reported by a tick.
struct telemetry {
    double x = 0;
    double y = 0;
    double z = 0;
    double yaw_deg = 0;
    std::chrono::steady_clock::time_point last_heard;  ///< its last packet
    std::string estimate_problem;                      ///< estimate_watch::problem(): empty once settled
    std::optional<std::uint16_t> supervisor;           ///< supervisor.info, where the drone logs it
    std::optional<double> battery_v;                   ///< pm.vbat, where the drone logs it
    std::optional<int> power_state;                    ///< pm.state
    double command_vx = 0;                             ///< the controller's velocity, world frame (m/s)
    double command_vy = 0;
    double command_vz = 0;  ///< a 3D drone's
};

/// What to send at a tick.
struct pilot_order {
    enum class kind {
        nothing,     ///< waiting on the ground
        arm,         ///< send the arming request (and wait for its answer), then keep ticking
        ready,       ///< ready to take off: give the high-level commander the priority, tell the fleet
        take_off,    ///< send the high-level take-off (the fleet broadcast it too), then nothing while it climbs
        land,        ///< send the high-level landing; once it answers, hand_over, else high_level_refused()
        hand_over,   ///< give the high-level commander the priority (notify_setpoint_stop), resent while it lands
        hover,       ///< a hover setpoint of the fields below
        velocity,    ///< a velocity-world setpoint (a 3D drone flying): world-frame vx, vy, vz and the yaw rate
        motors_off,  ///< the stop setpoint, until the drone reports it is down
        landed,      ///< down: disarm, and the pilot is done
        never_flew,  ///< asked to land before it took off: the pilot is done
    };
    kind what = kind::nothing;
    float vx = 0;  ///< body frame, m/s (velocity: world frame)
    float vy = 0;
    float vz = 0;                                                          ///< velocity: world frame, m/s
    float yaw_rate = 0;                                                    ///< deg/s
    float z = 0;                                                           ///< m
    std::vector<std::pair<spdlog::level::level_enum, std::string>> notes;  ///< for the drone's log
    std::vector<std::string> safety;  ///< what it did for safety, and why: for the log and the run's summary
};

/// The flight of one drone, tick by tick (`period` apart). Not thread-safe: its owner locks.
class pilot_machine {
public:
    static constexpr std::chrono::milliseconds period{50};  // 20 Hz: the firmware wants >= 10 Hz

    explicit pilot_machine(pilot_settings settings) : s_(std::move(settings)) {}

    /// The drone must start within `start_tolerance_m` of `start`.
    void expect_at(swarm::vec2 start) { s_.initial_position = start; }
    /// Whether the drone is armed before it takes off (pilot_settings::arm), once its firmware is known.
    void arm_before_take_off(bool arm) { s_.arm = arm; }
    /// The settings, to change before the flight starts (or the geofence while it flies, under the owner's lock).
    [[nodiscard]] pilot_settings& settings() noexcept { return s_; }
    /// The pilot starts at `now`; without variances to judge the estimate by, it waits at least 2 s.
    void start(std::chrono::steady_clock::time_point now, bool variances_logged);
    /// The order for the tick at `now`. Throws std::runtime_error, saying why, when the drone must not take off
    /// (its estimate did not settle in time, it is too far from its initial position, its battery is too low, or
    /// it cannot fly once armed). In the air it lands, saying why in `safety`, on a low battery (pm.state) or
    /// when its estimate leaves the geofence by more than the margin.
    [[nodiscard]] pilot_order tick(std::chrono::steady_clock::time_point now, const telemetry& t);
    /// Takes a `ready` drone off by the high-level commander, from `now` (the fleet broadcast the take-off);
    /// false in another phase.
    bool take_off(std::chrono::steady_clock::time_point now);
    /// Lands a drone in the air, or keeps one on the ground from taking off; true when a landing began. By the
    /// high-level commander from `high_level_from` (the fleet broadcast the landing then), else by setpoints.
    bool land(std::optional<std::chrono::steady_clock::time_point> high_level_from = std::nullopt);
    /// The drone did not take the high-level take-off or landing (no answer, or blocked): setpoints fly it on
    /// from where it is.
    void high_level_refused() noexcept { high_level_until_.reset(); }
    /// No longer flown (after an error): the firmware's watchdog levels it out and stops it.
    void abandon() noexcept { phase_ = flight_phase::landed; }
    [[nodiscard]] flight_phase phase() const noexcept { return phase_; }

private:
    /// Ready to take off: waits for the fleet's take-off (`ready`), or climbs at once (false).
    [[nodiscard]] bool become_ready() {
        phase_ = s_.take_off_together ? flight_phase::ready : flight_phase::taking_off;
        return s_.take_off_together;
    }
    /// A landing of its own (a low battery, the geofence, a degraded link): by setpoints.
    void land_by_setpoints();
    /// In the air: lands by setpoints, saying why in `out.safety`, on a low battery, past the geofence or above
    /// the altitude band.
    void land_if_unsafe(const telemetry& t, pilot_order& out);
    /// While the high-level commander takes off or lands the drone: true when `out` is this tick's order; false once
    /// its time is over and setpoints fly on (flying, or from where it is when it did not follow).
    bool high_level_order(std::chrono::steady_clock::time_point now, const telemetry& t, pilot_order& out);

    pilot_settings s_;
    flight_phase phase_ = flight_phase::grounded;
    bool stay_down_ = false;
    double z_target_ = 0;
    std::chrono::steady_clock::time_point take_off_at_{};
    std::chrono::steady_clock::time_point give_up_at_{};
    std::chrono::steady_clock::time_point spun_up_by_{};
    std::optional<std::chrono::steady_clock::time_point> landed_at_;
    bool variances_logged_ = true;
    bool in_gap_ = false;  ///< a silence the log mentioned, since the last packet before it
    /// While the high-level commander climbs or descends: until when, and whether its command is still to send.
    std::optional<std::chrono::steady_clock::time_point> high_level_until_;
    bool high_level_to_send_ = false;
    std::chrono::steady_clock::time_point gap_from_{};
};

}  // namespace maf::crazyflie
