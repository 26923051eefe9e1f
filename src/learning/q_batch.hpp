#pragma once
// The DQN-driven drones of one process, evaluated together: a run service shared by their controllers.

#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "learning/model.hpp"

namespace maf::learning {

/// Each drone has a slot holding its latest input. `act` evaluates, in one forward pass, every slot
/// observed since the last evaluation: under the virtual clock VirtualDrone2D observes at the end of its
/// step, so the first drone to act in a tick evaluates the whole swarm and the others read their row.
/// Thread-safe; actions depend only on the slot's input and its own random generator, so runs repeat.
class q_batch {
public:
    explicit q_batch(std::shared_ptr<const q_model> model);

    /// A new slot for drone `id`, exploring with probability `epsilon` from its own generator `seed`.
    [[nodiscard]] std::size_t join(std::string id, std::uint64_t seed, double epsilon);
    void observe(std::size_t slot, const swarm::drone_observation& o);
    /// The slot's action: greedy on the Q-values of its latest input, random with probability epsilon.
    [[nodiscard]] swarm::action_id act(std::size_t slot);

    // What a training loop reads between ticks (no step runs then).
    [[nodiscard]] std::size_t size() const;
    [[nodiscard]] const std::string& id(std::size_t slot) const { return slots_[slot].id; }
    [[nodiscard]] std::span<const float> input(std::size_t slot) const;
    /// The index, in the model's action table, of the slot's last action.
    [[nodiscard]] std::size_t last_action(std::size_t slot) const { return slots_[slot].last; }
    /// Sets every slot's exploration rate (a training schedule).
    void set_epsilon(double epsilon);
    /// Forward passes so far (batched: about one per tick under the virtual clock).
    [[nodiscard]] std::uint64_t forward_passes() const;

private:
    struct slot_state {
        std::string id;
        input_encoder encoder;
        std::mt19937_64 rng;
        double epsilon = 0;
        bool dirty = false;
        std::size_t greedy = 0;  // indices into the model's action table
        std::size_t last = 0;
    };
    void evaluate();
    std::shared_ptr<const q_model> model_;
    std::size_t values_;
    mutable std::mutex mutex_;
    std::vector<slot_state> slots_;
    std::vector<float> inputs_;  // slot-major, values_ each
    std::vector<float> scratch_;
    std::vector<std::size_t> pending_;
    std::uint64_t passes_ = 0;
};

}  // namespace maf::learning
