#pragma once
// The drones of one process that a network flies (DQNController, ActorController), evaluated together: a run
// service shared by their controllers.

#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <span>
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

    /// A new slot for drone `id`, exploring from its own generator `seed`: with probability `exploration` a
    /// random action (Q-values), or by gaussian noise of that deviation on each component (an actor, whose
    /// outputs are fractions of `speed`, m/s).
    [[nodiscard]] std::size_t join(std::string id, std::uint64_t seed, double exploration, double speed = 0);
    void observe(std::size_t slot, const swarm::drone_observation& o);
    /// The slot's action, from the network's outputs for its latest input: greedy on Q-values (an action of
    /// the table), or the actor's velocity times the slot's speed (a continuous action); explored as join says.
    [[nodiscard]] swarm::action_id act(std::size_t slot);

    // What a training loop reads between ticks (no step runs then).
    [[nodiscard]] std::size_t size() const;
    [[nodiscard]] const std::string& id(std::size_t slot) const { return slots_[slot].id; }
    [[nodiscard]] std::span<const float> input(std::size_t slot) const;
    /// The slot's last action as the network's outputs see it: the index in the model's action table (one
    /// value), or the actor's output after exploration, each component in [-1, 1].
    [[nodiscard]] std::span<const float> last_action(std::size_t slot) const { return slots_[slot].last; }
    /// Sets every slot's exploration (a training schedule).
    void set_exploration(double exploration);
    /// Forward passes so far (batched: about one per tick under the virtual clock).
    [[nodiscard]] std::uint64_t forward_passes() const;

private:
    struct slot_state {
        std::string id;
        input_encoder encoder;
        std::mt19937_64 rng;
        double exploration = 0;
        double speed = 0;
        bool dirty = false;
        std::vector<float> greedy;  // the network's choice: an index into the action table, or the actor's output
        std::vector<float> last;    // what the drone was told, as greedy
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
