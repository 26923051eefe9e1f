#pragma once
// The C++ side of maf.ParallelEnv: an experiment stepped in lock step whose drones take their actions from
// the caller, one tick per step, with observations, rewards and terminations as arrays.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maf/registry.hpp"
#include "maf/swarm/controller.hpp"
#include "runtime/lockstep.hpp"
#include "swarm/session.hpp"

namespace maf::python {

enum class observation_kind {
    pooled,  ///< the field's block means, one per action (9 in 2D, 27 in 3D; float32): what the drones decide on
    field,   ///< the 84x84 (or 84^3) field, float32
};

/// The run service through which the drones of an environment take the caller's actions and hand back
/// what they observe: one slot per drone, in the order the drones start (the experiment's order). Every drone
/// of an environment moves in the same dimensions, and so has the same table of actions.
class action_board {
public:
    static constexpr int field_side = 84;
    action_board(observation_kind kind, const swarm::action_table& table);

    [[nodiscard]] std::size_t join(const std::string& id);
    [[nodiscard]] std::size_t observation_size() const noexcept { return size_; }
    /// Called by drone `slot` after it moved (from any thread; slots are the drones' own).
    void observe(std::size_t slot, const swarm::drone_observation& o);
    [[nodiscard]] swarm::action_id action(std::size_t slot) const noexcept { return actions_[slot]; }

    [[nodiscard]] const std::vector<std::string>& ids() const noexcept { return ids_; }
    /// Where each drone was when it last observed.
    [[nodiscard]] const std::vector<swarm::vec3>& positions() const noexcept { return positions_; }
    /// The actions of the next tick, one per slot: actions of the table, or velocities.
    void set_actions(std::span<const swarm::action_id> actions);
    /// The observations of the last tick (slots x observation_size), handed over; the board goes on in a
    /// copy, so that a drone that does not observe again keeps its last observation.
    [[nodiscard]] std::unique_ptr<std::vector<float>> observations();

private:
    observation_kind kind_;
    const swarm::action_table& table_;
    std::size_t size_;
    std::vector<std::string> ids_;
    std::vector<swarm::action_id> actions_;
    std::vector<swarm::vec3> positions_;
    std::unique_ptr<std::vector<float>> buffer_ = std::make_unique<std::vector<float>>();
};

/// The controller a ParallelEnv gives every drone: config `observation` ("pooled" or "field").
class env_controller final : public swarm::drone_controller, public swarm::pooling_controller {
public:
    static constexpr const char* class_name = "ParallelEnvController";
    static constexpr const char* board_key = "maf.python.action_board";
    explicit env_controller(config_reader& config);
    void init(context& ctx) override;
    void observe(const swarm::drone_observation& o) override { board_->observe(slot_, o); }
    [[nodiscard]] swarm::action_id predict(const swarm::drone_observation& o) override;
    [[nodiscard]] swarm::reward pooling() const noexcept override { return swarm::reward::sum; }

private:
    observation_kind kind_;
    std::shared_ptr<action_board> board_;
    std::size_t slot_ = 0;
};

[[nodiscard]] observation_kind parse_observation(const std::string& name, const std::string& path);

struct env_options {
    observation_kind observation = observation_kind::pooled;
    double duration_s = 30;  ///< an episode's length in simulated seconds (then every agent is truncated)
    std::uint64_t seed = 0;  ///< the first episode's; each reset without a seed takes the next
    unsigned threads = 0;    ///< 0: one per core
    bool paced = false;      ///< real time: each step waits for its period (real drones)
    std::optional<std::filesystem::path> out;  ///< keep the log handlers, episode k recording in out/episode-k
    swarm::reward_weights reward;
    double jitter_m = 0;
};

/// What one step returns, in the order of `agents()`.
struct step_result {
    std::unique_ptr<std::vector<float>> observations;
    std::vector<double> rewards;
    std::vector<std::uint8_t> outside;  ///< left the arena in this step
    bool truncated = false;             ///< the episode's time is up (or a component stopped the run)
};

/// The experiment `doc` stepped by its caller. `reg` must know ParallelEnvController.
class env_core {
public:
    /// Checks the experiment (config_error) and learns its agents; the first episode starts at `reset`.
    env_core(const nlohmann::json& doc, std::filesystem::path source, const env_options& options, registry& reg);
    env_core(const env_core&) = delete;
    env_core& operator=(const env_core&) = delete;
    ~env_core();

    /// A new episode (the last one is shut down), after two ticks in which every drone holds: the first
    /// observations.
    [[nodiscard]] std::unique_ptr<std::vector<float>> reset(std::optional<std::uint64_t> seed);
    /// One step of every drone, each with its action: one of `actions()`, or a velocity (continuous actions).
    [[nodiscard]] step_result step(std::span<const swarm::action_id> actions);
    /// Ends the episode (records flushed; real drones land). Throws if a component's shutdown failed.
    void close();

    [[nodiscard]] const std::vector<std::string>& agents() const noexcept { return agents_; }
    [[nodiscard]] std::size_t observation_size() const noexcept { return observation_size_; }
    /// The drones' table of actions: 9 in 2D, 27 in 3D.
    [[nodiscard]] const swarm::action_table& actions() const noexcept { return *table_; }
    /// Each agent's top speed (its `max_vel`, m/s), the bound of its continuous actions; 0 for a drone class
    /// that has none.
    [[nodiscard]] const std::vector<double>& max_speeds() const noexcept { return max_speeds_; }
    [[nodiscard]] const std::vector<swarm::vec3>& positions() const noexcept { return rewards_.positions(); }
    [[nodiscard]] const swarm::reward_world& world() const noexcept { return rewards_.world(); }
    [[nodiscard]] double period_s() const noexcept { return std::chrono::duration<double>(period_).count(); }
    [[nodiscard]] double now_s() const;
    [[nodiscard]] std::size_t late_ticks() const noexcept { return run_ ? run_->late_ticks() : 0; }
    [[nodiscard]] std::uint64_t episode_seed() const noexcept { return seed_; }

private:
    /// Ticks until the drones have stepped once; false once the run is over.
    [[nodiscard]] bool advance();
    /// The experiment ready for an episode with `seed`.
    [[nodiscard]] nlohmann::json prepare(std::uint64_t seed) const;

    nlohmann::json doc_;
    std::filesystem::path source_;
    env_options options_;
    registry& reg_;
    std::filesystem::path scratch_;  // run directory when nothing is recorded
    shared_values shared_;
    std::vector<std::string> agents_;
    std::vector<double> max_speeds_;
    const swarm::action_table* table_ = &swarm::planar_table;
    std::size_t observation_size_ = 0;
    std::chrono::nanoseconds period_{};
    std::uint64_t seed_ = 0;
    unsigned episodes_ = 0;
    std::shared_ptr<action_board> board_;
    std::unique_ptr<lockstep_run> run_;
    swarm::reward_tracker rewards_;
};

}  // namespace maf::python
