#include "maf/swarm/spatial_grid.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>

namespace maf::swarm {
namespace {

TEST(spatial_grid, finds_every_point_in_a_rectangle_as_brute_force_does) {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> coordinate(-20, 20);
    std::vector<swarm::vec2> points(5000);
    for (auto& p : points) {
        p = {coordinate(rng), coordinate(rng)};
    }
    const spatial_grid grid(points, 0.5);
    std::uniform_real_distribution<double> half(0.1, 1.5);
    for (int q = 0; q < 500; ++q) {
        const swarm::vec2 c{coordinate(rng), coordinate(rng)};
        const double h = half(rng);
        std::set<std::size_t> found;
        grid.query({c.x - h, c.y - h}, {c.x + h, c.y + h}, [&](std::size_t i, const swarm::vec2& p) {
            EXPECT_TRUE(found.insert(i).second);
            EXPECT_EQ(p.x, points[i].x);
            EXPECT_EQ(p.y, points[i].y);
        });
        for (std::size_t i = 0; i < points.size(); ++i) {
            const bool inside = std::abs(points[i].x - c.x) <= h && std::abs(points[i].y - c.y) <= h;
            if (inside) {
                EXPECT_TRUE(found.contains(i)) << "query " << q << " missed point " << i;
            }
        }
        EXPECT_LE(found.size(), 4 * (2 * h + 1) * (2 * h + 1) * 5000 / 1600 + 20) << "not a local search";
    }
}

TEST(spatial_grid, handles_negative_and_empty) {
    const spatial_grid empty({}, 1.0);
    int calls = 0;
    empty.query({-1, -1}, {1, 1}, [&](std::size_t, const swarm::vec2&) { ++calls; });
    EXPECT_EQ(calls, 0);
    const spatial_grid one({{-0.01, -0.01}}, 1.0);
    one.query({-0.5, -0.5}, {0.5, 0.5}, [&](std::size_t i, const swarm::vec2&) { calls += static_cast<int>(i) + 1; });
    EXPECT_EQ(calls, 1);
}

}  // namespace
}  // namespace maf::swarm
