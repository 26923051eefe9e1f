#pragma once
// Random 3D perception scenes for the tests of swarm/field_3d.hpp.

#include <array>
#include <random>
#include <vector>

#include "swarm/field_3d.hpp"

namespace maf::field::test3d {

/// Random scenes in and around the paper's arena with a floor at 0 and a ceiling at 2 m: agents near walls,
/// crowded and empty views, cubes and boxes of view. One scene in ten has the paper's 84^3 field; the others
/// a smaller one (21 to 42 cells a side, a tenth of the cost or less), which the algorithm treats alike.
class random_scenes_3d {
public:
    explicit random_scenes_3d(std::uint64_t seed) : rng_(seed) {}
    scene_3d next(params_3d& p) {
        std::uniform_real_distribution<double> x(-2.7, 1.7);
        std::uniform_real_distribution<double> y(-1.2, 2.2);
        std::uniform_real_distribution<double> z(-0.2, 2.2);
        std::uniform_real_distribution<double> offset(-0.7, 0.7);
        std::uniform_int_distribution<int> count(0, 7);
        std::uniform_real_distribution<double> vicinity(0.3, 1.2);
        const vec3 c{x(rng_), y(rng_), z(rng_)};
        neighbours_.clear();
        points_.clear();
        for (int i = count(rng_); i > 0; --i) {
            neighbours_.push_back({c.x + offset(rng_), c.y + offset(rng_), c.z + offset(rng_)});
        }
        for (int i = count(rng_); i > 0; --i) {
            points_.push_back({c.x + offset(rng_), c.y + offset(rng_), c.z + offset(rng_)});
        }
        constexpr std::array<int, 5> smaller{21, 24, 27, 33, 42};
        p.size = ++drawn_ % 10 == 1 ? 84 : smaller[rng_() % smaller.size()];
        if (rng_() % 2 == 0) {
            p.vicinity = {0.5, 0.5, 0.5};
        } else {
            p.vicinity = {vicinity(rng_), vicinity(rng_), vicinity(rng_)};
        }
        return {c, neighbours_, points_, box{}};
    }

private:
    std::mt19937_64 rng_;
    int drawn_ = 0;
    std::vector<vec3> neighbours_;
    std::vector<vec3> points_;
};

}  // namespace maf::field::test3d
