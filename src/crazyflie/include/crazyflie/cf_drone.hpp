#pragma once
// CFDrone2D: a real (or virtual) Crazyflie flown by a field-modulation controller, interchangeable with
// VirtualDrone2D (VirtualCrazyflies, which flies virtual ones for an experiment: virtual_crazyflies.hpp).

#include <array>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "crazyflie/client.hpp"
#include "crazyflie/pilot.hpp"
#include "crazyflie/radio.hpp"
#include "crazyflie/virtual_crazyflie.hpp"
#include "crazyflie/virtual_radio.hpp"
#include "maf/component.hpp"
#include "maf/record_file.hpp"
#include "maf/registry.hpp"
#include "maf/swarm/controller.hpp"
#include "swarm/motion.hpp"
#include "swarm/senses.hpp"

namespace maf::crazyflie {

/// CFDrone2D (the reference's keys: `agent_id` = the drone's URI, `delay`, `default_height`, `max_vel`,
/// `log_variables`, `log_interval_ms`, `total_time`; plus `required_deck`, "deck.bcLighthouse4" or "" for
/// none, and the perception parameters of VirtualDrone2D). In init it starts a pilot thread, which connects,
/// refuses to fly without the deck, resets the Kalman estimate and waits for it to settle; the drones of a
/// process take off together by the high-level commander (fleet), then the pilot streams hover setpoints at
/// 20 Hz whatever the controller's period. The fleet lands them together at the stop; a drone lands alone, by
/// setpoints, at `total_time`, on an error, a low battery, past the geofence and when the link degrades (no
/// packet for 1 s). An emergency stop cuts every motor.
class cf_drone : public agent {
public:
    /// The CFDrone2Ds of a process (a run service). They take off together once every one is ready, and the
    /// first to shut down lands them all at once, so that none keeps flying its last command while the others
    /// land one after the other; the emergency stop (run_services::emergency) cuts every motor. Each command goes
    /// as one broadcast per radio channel (to the drones' group mask), then by unicast from each drone, which
    /// reaches a drone that missed every copy (and drones on UDP links). Each drone's link figures go to
    /// crazyflie_links.csv in the run directory, written when the fleet ends with the run.
    class fleet {
    public:
        static constexpr std::string_view links_header =
            "uri,connected_s,airborne_s,landing_s,landed_s,position_logs_per_s";
        fleet(const std::filesystem::path& run_dir, std::shared_ptr<spdlog::logger> log);
        fleet(const fleet&) = delete;
        fleet& operator=(const fleet&) = delete;
        ~fleet();
        void add(cf_drone* d);
        void remove(cf_drone* d);
        /// A drone is ready to take off: once all are, they take off together.
        void ready();
        void land_all();
        /// Every motor off at once: the localization service's emergency stop, broadcast and then by unicast.
        void emergency_stop(const std::string& why);
        /// Seconds since the fleet began (the first drone's init, about the run's start).
        [[nodiscard]] double since_start() const;
        /// One drone's line of crazyflie_links.csv.
        void report(const std::string& row);

    private:
        /// One broadcast per radio channel of `command(drone, group mask)` for `drones` (the mask: their groups
        /// when every drone of the channel has one, else all); says in the log what went where.
        void broadcast(const std::vector<cf_drone*>& drones, const char* what,
                       const std::function<packet(const cf_drone&, std::uint8_t)>& command);
        std::mutex mutex_;
        std::shared_ptr<spdlog::logger> log_;
        bool took_off_ = false;
        std::vector<cf_drone*> drones_;
        std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
        record_file links_;
        std::string rows_;
    };

    static constexpr double default_delay_ms = 100;
    static constexpr int dimensions = 2;
    explicit cf_drone(component_args& args) : cf_drone(args, swarm::planar_table) {}
    [[nodiscard]] static maf::config_keys config_keys();
    ~cf_drone() override;
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;
    void shutdown(context& ctx) override;
    [[nodiscard]] std::size_t published_bytes() const override { return senses_.published_bytes(); }
    [[nodiscard]] std::size_t memory_bytes() const override {
        return senses_.memory_bytes() + controller_->memory_bytes();
    }

protected:
    /// A drone of the family of `table`: planar_table (CFDrone2D) or spatial_table (CFDrone3D).
    cf_drone(component_args& args, const swarm::action_table& table);

private:
    /// In the pilot's thread: connect, check the deck, reset the estimate, start the logs, wait for a position.
    void prepare();
    void pilot();
    /// Lands it (by the high-level commander from `high_level_from`, when the fleet broadcast the landing then;
    /// else by setpoints) or keeps it on the ground; true when a landing began.
    bool land(std::optional<std::chrono::steady_clock::time_point> high_level_from = std::nullopt);
    /// Its high-level take-off (to default_height) or landing (to landing_height), to `mask`.
    [[nodiscard]] high_level high_level_for(std::uint8_t command, std::uint8_t mask) const;
    /// Sends its high-level take-off or landing and waits for the answer; false, and the pilot flies on by
    /// setpoints, when it does not take.
    bool command_high_level(std::uint8_t command);
    /// Under mutex_: a connect still under way fails at once (the run is ending).
    void cancel_connect();
    /// Its take-off time, the first time it is asked.
    void note_airborne();
    /// The emergency stop: no more commands, and the stop by unicast.
    void cut_motors(const std::string& why);
    /// Arms the motors, or throws when the supervisor refuses.
    void arm();
    /// The parameter `deck` (deck.bc*) is 1: the deck is attached.
    [[nodiscard]] bool deck_present(const std::string& deck);

    const swarm::action_table& table_;
    std::unique_ptr<swarm::drone_controller> controller_;
    std::string uri_;
    swarm::drone_motion motion_;
    double default_height_;
    double total_time_s_;
    std::vector<std::string> log_variables_;
    std::uint16_t log_interval_ms_;
    std::string required_deck_;
    double max_position_variance_;
    int group_ = 0;            ///< 1 to 8: the high-level commander's group (hlCommander.groupmask); 0: none
    double high_level_s_ = 0;  ///< how long its take-off and landing by the high-level commander take
    swarm::drone_senses senses_;
    std::unique_ptr<client> client_;
    std::size_t x_at_ = 0, y_at_ = 0, z_at_ = 0, yaw_at_ = 0;  // indices in log_variables_
    bool has_z_ = false, has_yaw_ = false;

    std::mutex mutex_;
    std::condition_variable changed_;
    bool estimated_ = false;
    double connected_s_ = -1;  ///< fleet::since_start when the first position came; < 0: not yet
    double airborne_s_ = -1;   ///< when it began to climb
    double landing_s_ = -1;    ///< when it began to land
    double landed_s_ = -1;     ///< when it was down, motors off
    std::uint64_t position_logs_ = 0;
    std::chrono::steady_clock::time_point first_log_{}, last_log_{};
    bool prepared_ = false;   ///< connected, logging, settling: land() no longer cancels the connect
    bool cancelled_ = false;  ///< the connect was cut short by the run's end
    bool variances_logged_ = false;
    estimate_watch estimate_{0, false};        ///< from the variance log, once it starts
    std::optional<std::uint16_t> supervisor_;  ///< supervisor.info, logged beside the variances
    std::optional<double> battery_v_;          ///< pm.vbat, likewise
    std::optional<int> power_state_;           ///< pm.state
    bool geofence_set_ = false;                ///< in the config; else the environment's space_limit
    const context* ctx_ = nullptr;             ///< from init on (it outlives the component's shutdown)
    double x_ = 0, y_ = 0, z_ = 0, yaw_deg_ = 0;
    double command_vx_ = 0, command_vy_ = 0, command_vz_ = 0;  // world frame, m/s
    pilot_machine flight_;                                     ///< under mutex_
    std::exception_ptr pilot_error_;
    std::thread pilot_;
    std::shared_ptr<spdlog::logger> log_;
    std::optional<swarm::vec3> published_at_;
    std::shared_ptr<fleet> fleet_;  // run services, from init on
    std::shared_ptr<radio_pool> radios_;
};

/// CFDrone3D: CFDrone2D in 3D (docs/perception-3d.md). The same safety envelope, take-off and landing; flying,
/// its controller chooses among 27 actions and the pilot streams velocity-world setpoints with their vz, kept in
/// `altitude_band` {min, max} (0.2 to 2 m: never below 0.2 m while flying by default). It needs firmware that
/// knows velocity-world setpoints (CRTP protocol 9, 2025.02 and later).
class cf_drone_3d final : public cf_drone {
public:
    static constexpr int dimensions = 3;
    explicit cf_drone_3d(component_args& args) : cf_drone(args, swarm::spatial_table) {}
    [[nodiscard]] static maf::config_keys config_keys();
};

/// Registers CFDrone2D, CFDrone3D and VirtualCrazyflies.
void register_classes(registry& r);

}  // namespace maf::crazyflie
