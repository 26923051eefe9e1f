#pragma once
// VirtualCrazyflies: an environment that runs virtual Crazyflies for an experiment, on UDP or a virtual
// Crazyradio, and records their true states.

#include <chrono>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "crazyflie/radio.hpp"
#include "crazyflie/virtual_crazyflie.hpp"
#include "crazyflie/virtual_radio.hpp"
#include "maf/component.hpp"
#include "maf/record_file.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::crazyflie {

/// The CSV recorder of virtual Crazyflies (`time_s,uri,x,y,z,yaw,flying,locked`), written every second.
/// A write that fails ends the recording; `error` says why, for the component to stop the run.
class sim_recorder {
public:
    explicit sim_recorder(const std::filesystem::path& file);
    sim_recorder(const sim_recorder&) = delete;
    sim_recorder& operator=(const sim_recorder&) = delete;
    ~sim_recorder();
    void operator()(const std::string& uri, double t, const true_state& s);
    [[nodiscard]] std::optional<std::string> error() const;

private:
    void write();  // under mutex_
    mutable std::mutex mutex_;
    record_file out_;
    std::string rows_;
    std::optional<std::string> error_;
    std::chrono::steady_clock::time_point written_;
};

/// What a virtual Crazyflie calls to record its state, writing through `r` (shared by the drones of a run).
[[nodiscard]] virtual_crazyflie::recorder recorder_of(const std::shared_ptr<sim_recorder>& r);

/// Virtual Crazyflies on udp://127.0.0.1:port, port+1, ..., starting at `starts`, drone i with the faults
/// `per_drone[i]`, all recorded by `recorder`.
[[nodiscard]] std::vector<std::unique_ptr<virtual_crazyflie>> start_virtual_crazyflies(
    int port, const std::vector<swarm::vec2>& starts, const std::vector<faults>& per_drone, std::uint64_t seed,
    const std::shared_ptr<sim_recorder>& recorder);
/// Which drones (by index) differ from the others.
struct drone_lists {
    std::vector<std::size_t> without_deck;                    ///< no Lighthouse deck
    std::vector<std::size_t> unsettled;                       ///< an estimate that never settles
    std::vector<std::size_t> needs_arming;                    ///< a Bolt or 2.1 Brushless
    std::vector<std::pair<std::size_t, double>> low_battery;  ///< drone, from when (s)
};
/// `all` for each of `count` drones, changed for those `lists` names.
[[nodiscard]] std::vector<faults> drone_faults(const faults& all, std::size_t count, const drone_lists& lists);

/// VirtualCrazyflies (config `port` 19850, `count` 5, `initial_positions` [{x, y}], `protocol` 12 (the
/// firmware's CRTP version, 8 for firmware before 2025.02), and faults: `loss`, `latency_ms`, `without_deck`
/// [indices], `unsettled` [indices: no position fix], `needs_arming` [indices: Bolts], `drop_link` [{"drone", "at_s",
/// "for_s"}]) and `radio`: virtual Crazyflies on udp://127.0.0.1:port, port+1, ... for the run, or with `radio` (a URI
/// such as radio://0/80/2M/E7E7E7E7E7) on a virtual Crazyradio at that address and the next ones (E8, E9, ...), reached
/// through the radio link itself, or with `radios` (URIs on distinct dongles) split in equal blocks over several
/// virtual Crazyradios, of which `unplug` [{"radio", "at_s"}] unplugs some mid-run; their true states are recorded
/// in crazyflie_sim.csv, and each one's link in the air (setpoints per second and the age of the last one, log
/// packets) in crazyflie_sim_links.csv at the end. A dropped link stays dropped
/// over UDP and lasts `for_s` on the radio. They live until the environment is destroyed, after every agent's shutdown,
/// so the agents can land them.
class virtual_crazyflies final : public environment {
public:
    static constexpr double default_delay_ms = 100;
    static constexpr std::string_view links_header =
        "uri,flying_s,setpoints_per_s,setpoint_age_p50_ms,setpoint_age_p99_ms,log_packets,broadcasts";
    explicit virtual_crazyflies(component_args& args);
    virtual_crazyflies(const virtual_crazyflies&) = delete;
    virtual_crazyflies& operator=(const virtual_crazyflies&) = delete;
    /// Writes crazyflie_sim_links.csv: each drone's view of its link in the air.
    ~virtual_crazyflies() override;
    [[nodiscard]] static maf::config_keys config_keys();
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;

private:
    struct drop {
        std::size_t drone = 0;
        double at_s = 0;
        double for_s = 0;  ///< on the radio: how long (a link over UDP stays dropped)
        bool done = false;
    };
    int port_;
    std::vector<swarm::vec2> starts_;
    faults faults_;
    drone_lists lists_;
    std::vector<drop> drops_;
    struct unplug {
        std::size_t radio = 0;
        double at_s = 0;
        bool done = false;
    };
    /// Drones on each radio (the last may have fewer).
    [[nodiscard]] std::size_t per_radio(std::size_t count) const;
    std::vector<radio_address> radios_;  ///< on these radios, each from its address on; none: on UDP
    std::vector<unplug> unplugs_;
    std::vector<std::shared_ptr<virtual_crazyradio>> dongles_;
    std::shared_ptr<sim_recorder> recorder_;
    std::optional<record_file> links_;  ///< crazyflie_sim_links.csv, written when the drones are done
    std::vector<std::unique_ptr<virtual_crazyflie>> drones_;
    std::vector<std::shared_ptr<radio_crazyflie>> radio_drones_;
};

}  // namespace maf::crazyflie
