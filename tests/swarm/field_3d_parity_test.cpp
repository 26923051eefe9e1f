// The 3D fast paths against the dense reference on 1,000 random scenes (the full field) and against the full
// path on 100,000 (the decision), as docs/perception-3d.md promises. A program of its own: it runs in the
// optimised build (about 12 s), where the unit tests of field_3d_test.cpp run the same code under the sanitizers.

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "random_scenes_3d.hpp"

namespace maf::field {
namespace {

using test3d::random_scenes_3d;

double worst_difference(std::span<const float> a, std::span<const double> b) {
    double worst = 0;
    for (std::size_t k = 0; k < a.size(); ++k) {
        worst = std::max(worst, std::abs(a[k] - b[k]));
    }
    return worst;
}

TEST(fast_paths_3d, full_field_matches_the_reference_path_on_1000_random_scenes_3d) {
    random_scenes_3d scenes(1);
    std::vector<float> f;
    for (int i = 0; i < 1000; ++i) {
        params_3d p;
        const scene_3d s = scenes.next(p);
        perception_3d fast(p);
        const auto expected = reference_field_3d(s, p);
        f.resize(expected.size());
        const auto pooled = fast.field(s, f);
        ASSERT_LE(worst_difference(f, expected), 1e-5) << "scene " << i;
        ASSERT_EQ(decide_index(pool_3d<float>(f, p.size, reward::sum)),
                  decide_index(pool_3d<double>(expected, p.size, reward::sum)))
            << "scene " << i;
        ASSERT_EQ(decide_index(pooled), decide_index(pool_3d<double>(expected, p.size, reward::sum))) << "scene " << i;
    }
}

TEST(fast_paths_3d, decision_only_path_decides_as_the_full_path_on_100000_random_scenes_3d) {
    random_scenes_3d scenes(2);
    std::vector<float> f;
    std::array<int, 27> seen{};
    std::map<int, std::shared_ptr<const perception_tables>> tables;  // by size
    for (int i = 0; i < 100000; ++i) {
        params_3d p;
        const scene_3d s = scenes.next(p);
        auto& shared = tables[p.size];
        if (!shared) {
            shared = perception_3d::tables_for(p);
        }
        perception_3d fast(p, shared);
        f.resize(static_cast<std::size_t>(p.size) * p.size * p.size);
        static_cast<void>(fast.field(s, f));
        const auto dense = pool_3d<float>(f, p.size, reward::sum);
        const auto only = fast.pool_only(s);
        ASSERT_EQ(decide_index(only), decide_index(dense))
            << "scene " << i << ": " << testing::PrintToString(only) << " vs " << testing::PrintToString(dense);
        ++seen[decide_index(dense)];
    }
    for (std::size_t k = 0; k < seen.size(); ++k) {
        EXPECT_GT(seen[k], 0) << "the scenes never led to action " << k;
    }
}

}  // namespace
}  // namespace maf::field
