// The 3D perception (docs/perception-3d.md): the reward functions of the fast paths against the dense
// reference, the reference against the 2D field where the two must agree, walls and decisions. The parity on
// thousands of scenes is in field_3d_parity_test.cpp (optimised builds: it takes seconds there).

#include "swarm/field_3d.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "random_scenes_3d.hpp"

namespace maf::field {
namespace {

using test3d::random_scenes_3d;

TEST(fast_paths_3d, every_reward_function_pools_as_the_reference) {
    random_scenes_3d scenes(3);
    for (const reward r : {reward::sum, reward::avg, reward::min, reward::max}) {
        for (int i = 0; i < 10; ++i) {
            params_3d p;
            p.pooling = r;
            const scene_3d s = scenes.next(p);
            const auto expected = pool_3d<double>(reference_field_3d(s, p), p.size, r);
            perception_3d fast(p);
            const auto got = fast.pool_only(s);
            for (std::size_t k = 0; k < got.size(); ++k) {
                EXPECT_NEAR(got[k], expected[k], 1e-4 * std::max(1.0, std::abs(expected[k])));
            }
        }
    }
}

/// The resized gaussian along one axis at output `o` for a point in cell `centre`, by the steps of
/// docs/perception.md (clip, then linear interpolation with aligned corners).
double resized_profile(int o, int centre, const params_3d& p) {
    const auto [c, start] = clip_of(p.size, p.clip_size_factor);
    const double position = static_cast<double>(o) * (c - 1) / (p.size - 1);
    const int lower = static_cast<int>(std::floor(position));
    const double w = position - lower;
    auto g = [&](int cell) {
        return std::exp(-static_cast<double>((cell - centre) * (cell - centre)) / (2 * p.sigma * p.sigma));
    };
    return (1 - w) * g(start + lower) + w * g(start + std::min(lower + 1, c - 1));
}

TEST(reference_3d, a_flat_scene_at_the_drones_height_is_the_2d_field_in_every_plane) {
    // Floor and ceiling far out of view, every point at the drone's height (its voxel plane: 41.5 rounds to
    // 42). Every plane of the 3D field is then the 2D field whose gaussians are scaled by the z profile at
    // that plane; no plane reads the point's own cell exactly (o * 41 / 83 is never 21), so none is 1.
    const std::vector<vec3> neighbours{{-2.45, 0.9, 5}, {-2.15, 1.2, 5}, {-2.6, 0.6, 5}};
    const std::vector<vec3> points{{-2.35, 1.0, 5}, {-2.05, 0.7, 5}, {-2.5, 0.95, 5}};
    const scene_3d s3{{-2.35, 0.9, 5}, neighbours, points, box{-2.5, 1.5, -1.0, 2.0, 0.0, 10.0}};
    params_3d p3;
    const auto f3 = reference_field_3d(s3, p3);
    std::vector<float> fast(f3.size());
    perception_3d(p3).field(s3, fast);

    std::vector<vec2> n2;
    std::vector<vec2> pts2;
    for (const auto& v : neighbours) {
        n2.push_back({v.x, v.y});
    }
    for (const auto& v : points) {
        pts2.push_back({v.x, v.y});
    }
    const int n = p3.size;
    const auto plane = static_cast<std::size_t>(n) * n;
    for (const int o : {n / 2 - 1, n / 2, 0, n - 1}) {
        const double kappa = resized_profile(o, 42, p3);
        params p2;
        p2.neighbour_amplitude = p3.neighbour_amplitude * kappa;
        p2.poi_amplitude = p3.poi_amplitude * kappa;
        const auto f2 = reference_field({{-2.35, 0.9}, n2, pts2, limits{}}, p2);
        double worst = 0;
        double worst_fast = 0;
        for (std::size_t k = 0; k < plane; ++k) {
            worst = std::max(worst, std::abs(f3[o * plane + k] - f2[k]));
            worst_fast = std::max(worst_fast, std::abs(static_cast<double>(fast[o * plane + k]) - f2[k]));
        }
        EXPECT_LE(worst, 1e-12) << "plane " << o << " (z profile " << kappa << ")";
        EXPECT_LE(worst_fast, 1e-5) << "plane " << o;
    }
    // The wall at x = -2.5 is in view, as in 2D: its cells are exact in every plane.
    EXPECT_EQ(f3[(n / 2) * plane], p3.wall_value);
    EXPECT_EQ(f3[(n - 1) * plane + plane - n], p3.wall_value);
}

TEST(reference_3d, floor_and_ceiling_are_walls) {
    const scene_3d near_floor{{0, 0, 0.1}, {}, {}, box{}};
    const params_3d p;
    const auto f = reference_field_3d(near_floor, p);
    const int n = p.size;
    const auto plane = static_cast<std::size_t>(n) * n;
    EXPECT_EQ(f[0], p.wall_value) << "the lowest plane is below the floor";
    EXPECT_EQ(f[(n - 1) * plane + plane / 2], 0.0) << "the highest plane is free air";
    const auto g = pool_3d<double>(f, n, reward::sum);
    EXPECT_LT(g[pooled_index_3d(0, 1, 1)], 0) << "the floor repels";
    EXPECT_EQ(g[pooled_index_3d(2, 1, 1)], 0);
    EXPECT_EQ(decide_index(g), pooled_index_3d(1, 0, 0)) << "the first of the maxima, above the floor's blocks";
    const scene_3d near_ceiling{{0, 0, 1.9}, {}, {}, box{}};
    const auto h = pool_3d<double>(reference_field_3d(near_ceiling, p), n, reward::sum);
    EXPECT_LT(h[pooled_index_3d(2, 1, 1)], h[pooled_index_3d(0, 1, 1)]) << "the ceiling repels";
}

TEST(decide_3d, stops_on_a_flat_field_and_takes_the_first_maximum) {
    pooled_3d g{};
    EXPECT_EQ(decide_index(g), 13U) << "STOP is the centre of the cube";
    g[26] = 1;
    EXPECT_EQ(decide_index(g), 26U);
    g[5] = 1;
    EXPECT_EQ(decide_index(g), 5U) << "the first maximum";
}

}  // namespace
}  // namespace maf::field
