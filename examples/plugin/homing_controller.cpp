// A drone controller written against the public swarm SDK only (maf/swarm/controller.hpp): it flies the
// drone home. VirtualDrone2D and CFDrone2D take it like any built-in controller:
//   "controller": {"class_name": "HomingController", "params": {"config": {"home": {"x": 0, "y": 0}}}}

#include <cmath>
#include <limits>

#include <maf/swarm/controller.hpp>

#include "example_plugin.hpp"

namespace {

/// Of the nine actions, the one whose direction ends nearest `home` after one step of `step_m` metres
/// (config `home` {x, y}, `step_m` 0.035: max_vel 0.35 m/s for 100 ms); STOP within `tolerance` (0.05 m).
class homing_controller final : public maf::swarm::drone_controller {
public:
    explicit homing_controller(maf::config_reader& config)
        : step_m_(config.positive("step_m", 0.035)), tolerance_(config.positive("tolerance", 0.05)) {
        maf::config_reader home = config.object("home");
        home_ = {home.required<double>("x"), home.required<double>("y")};
    }

    [[nodiscard]] static maf::config_keys config_keys() {
        return {maf::key_of<double>("step_m", 0.035, "how far the drone moves in a step (m): max_vel times delay"),
                maf::key_of<double>("tolerance", 0.05, "STOP nearer home than this (m)"),
                maf::described_key("home", "{x, y}", "required", "where to fly"),
                maf::required_key<double>("home.x", "home's x (m)"),
                maf::required_key<double>("home.y", "home's y (m)")};
    }

    [[nodiscard]] maf::swarm::action_id predict(const maf::swarm::drone_observation& o) override {
        if (std::hypot(home_.x - o.position.x, home_.y - o.position.y) < tolerance_) {
            return maf::swarm::action::stop;
        }
        // The move of the drone's table (9 in 2D, 27 in 3D) that lands nearest home, at the drone's height.
        std::size_t best = o.actions->stop();
        double nearest = std::numeric_limits<double>::infinity();
        for (std::size_t k = 0; k < o.actions->size(); ++k) {
            const maf::swarm::vec3 v = o.actions->velocity(k, step_m_);
            const double distance = std::hypot(home_.x - (o.position.x + v.x), home_.y - (o.position.y + v.y), v.z);
            if (distance < nearest) {
                nearest = distance;
                best = k;
            }
        }
        return maf::swarm::action_id::at(best);
    }

private:
    maf::swarm::vec2 home_;
    double step_m_;
    double tolerance_;
};

}  // namespace

void register_homing_controller(maf::registry& registry) {
    registry.add<homing_controller>("HomingController", "example plugin drone controller: flies the drone home");
}
