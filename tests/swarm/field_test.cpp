// Perception parity: the reference path against the golden cases of the reference implementation,
// and the fast paths against the reference path.

#include "swarm/field.hpp"

#include <gtest/gtest.h>

#include <random>

#include "support.hpp"

namespace maf::field {
namespace {

using test::json;

struct golden_case {
    std::vector<vec2> neighbours;
    std::vector<vec2> points;
    scene s;
    params p;
    json expected;
};

std::vector<vec2> points_of(const json& list) {
    std::vector<vec2> out;
    for (const auto& v : list) {
        out.push_back({v[0].get<double>(), v[1].get<double>()});
    }
    return out;
}

std::vector<golden_case> load_golden() {
    const auto doc = json::parse(test::read_file(test::test_data() / "golden" / "fields.json"));
    std::vector<golden_case> cases;
    cases.reserve(doc["cases"].size());
    for (const auto& c : doc["cases"]) {
        golden_case g;
        g.neighbours = points_of(c["neighbours"]);
        g.points = points_of(c["points_of_interest"]);
        const auto& sl = c["space_limit"];
        g.s = {{c["center"][0].get<double>(), c["center"][1].get<double>()},
               {},
               {},
               {sl["x_min"].get<double>(), sl["x_max"].get<double>(), sl["y_min"].get<double>(),
                sl["y_max"].get<double>()}};
        g.p.vicinity = {c["vicinity_limit"][0].get<double>(), c["vicinity_limit"][1].get<double>()};
        g.p.size = c["field_size"][0].get<int>();
        g.p.clip_size_factor = c["clip_size_factor"].get<double>();
        g.expected = c;
        cases.push_back(std::move(g));
    }
    for (auto& g : cases) {
        g.s.neighbours = g.neighbours;
        g.s.points_of_interest = g.points;
    }
    return cases;
}

template <class T>
double max_abs_diff(const std::vector<T>& field, const json& rows, int n) {
    double worst = 0;
    for (int r = 0; r < n; ++r) {
        for (int q = 0; q < n; ++q) {
            worst = std::max(worst, std::abs(static_cast<double>(field[static_cast<std::size_t>(r) * n + q]) -
                                             rows[r][q].get<double>()));
        }
    }
    return worst;
}

double max_pool_diff(const pooled& g, const json& expected) {
    double worst = 0;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            worst = std::max(worst, std::abs(g[static_cast<std::size_t>(3 * i + j)] - expected[i][j].get<double>()));
        }
    }
    return worst;
}

TEST(golden, there_are_cases_of_every_kind) {
    const auto cases = load_golden();
    ASSERT_GE(cases.size(), 20U);
    int stops = 0;
    for (const auto& c : cases) {
        stops += c.expected["action"] == "STOP" ? 1 : 0;
    }
    EXPECT_GT(stops, 0);
    EXPECT_LT(stops, static_cast<int>(cases.size()));
}

TEST(golden, reference_path_matches_the_reference_implementation) {
    for (const auto& c : load_golden()) {
        const auto f = reference_field(c.s, c.p);
        EXPECT_LE(max_abs_diff(f, c.expected["field"], c.p.size), 1e-5);
        const auto g = pool<double>(f, c.p.size, reward::sum);
        EXPECT_LE(max_pool_diff(g, c.expected["pooled_sum"]), 1e-4);
        EXPECT_EQ(to_string(decide(g)), c.expected["action"].get<std::string>());
    }
}

TEST(golden, fast_paths_match_the_reference_implementation) {
    for (const auto& c : load_golden()) {
        perception fast(c.p);
        std::vector<float> f(static_cast<std::size_t>(c.p.size) * c.p.size);
        const auto from_terms = fast.field(c.s, f);
        EXPECT_LE(max_abs_diff(f, c.expected["field"], c.p.size), 1e-5);
        EXPECT_LE(max_pool_diff(from_terms, c.expected["pooled_sum"]), 1e-4);
        const auto g = pool<float>(f, c.p.size, reward::sum);
        EXPECT_LE(max_pool_diff(g, c.expected["pooled_sum"]), 1e-4);
        EXPECT_EQ(to_string(decide(g)), c.expected["action"].get<std::string>());
        const auto only = fast.pool_only(c.s);
        EXPECT_LE(max_pool_diff(only, c.expected["pooled_sum"]), 1e-4);
        EXPECT_EQ(to_string(decide(only)), c.expected["action"].get<std::string>());
    }
}

/// Random scenes around the paper's arena: agents near walls, crowded and empty views.
class random_scenes {
public:
    explicit random_scenes(std::uint64_t seed) : rng_(seed) {}
    scene next(params& p) {
        std::uniform_real_distribution<double> x(-2.7, 1.7);
        std::uniform_real_distribution<double> y(-1.2, 2.2);
        std::uniform_real_distribution<double> offset(-0.7, 0.7);
        std::uniform_int_distribution<int> count(0, 7);
        std::uniform_real_distribution<double> vicinity(0.3, 1.2);
        const vec2 c{x(rng_), y(rng_)};
        neighbours_.clear();
        points_.clear();
        for (int i = count(rng_); i > 0; --i) {
            neighbours_.push_back({c.x + offset(rng_), c.y + offset(rng_)});
        }
        for (int i = count(rng_); i > 0; --i) {
            points_.push_back({c.x + offset(rng_), c.y + offset(rng_)});
        }
        const double v = (rng_() % 2 == 0) ? 0.5 : vicinity(rng_);
        p.vicinity = {v, v};
        return {c, neighbours_, points_, limits{}};
    }

private:
    std::mt19937_64 rng_;
    std::vector<vec2> neighbours_;
    std::vector<vec2> points_;
};

TEST(fast_paths, full_field_matches_the_reference_path_on_random_scenes) {
    random_scenes scenes(1);
    for (int i = 0; i < 1000; ++i) {
        params p;
        const scene s = scenes.next(p);
        perception fast(p);
        const auto expected = reference_field(s, p);
        std::vector<float> f(expected.size());
        static_cast<void>(fast.field(s, f));
        double worst = 0;
        for (std::size_t k = 0; k < f.size(); ++k) {
            worst = std::max(worst, std::abs(f[k] - expected[k]));
        }
        ASSERT_LE(worst, 1e-5) << "scene " << i;
        ASSERT_EQ(decide(pool<float>(f, p.size, reward::sum)), decide(pool<double>(expected, p.size, reward::sum)))
            << "scene " << i;
    }
}

TEST(fast_paths, decision_only_path_decides_as_the_full_path_on_30000_random_scenes) {
    random_scenes scenes(2);
    std::vector<float> f(84 * 84);
    std::array<int, 9> seen{};
    for (int i = 0; i < 30000; ++i) {  // 100,000 took 50 s of CI's sanitizer build, and found nothing more
        params p;
        const scene s = scenes.next(p);
        perception fast(p);
        static_cast<void>(fast.field(s, f));
        const action full = decide(pool<float>(f, p.size, reward::sum));
        const auto only = fast.pool_only(s);
        const auto dense = pool<float>(f, p.size, reward::sum);
        ASSERT_EQ(decide(only), full) << "scene " << i << ": " << testing::PrintToString(only) << " vs "
                                      << testing::PrintToString(dense);
        ++seen[static_cast<std::size_t>(full)];
    }
    for (std::size_t k = 0; k < seen.size(); ++k) {
        EXPECT_GT(seen[k], 0) << "the scenes never led to " << to_string(static_cast<action>(k));
    }
}

TEST(fast_paths, every_reward_function_pools_as_the_reference) {
    random_scenes scenes(3);
    for (const reward r : {reward::sum, reward::avg, reward::min, reward::max}) {
        for (int i = 0; i < 50; ++i) {
            params p;
            p.pooling = r;
            const scene s = scenes.next(p);
            const auto expected = pool<double>(reference_field(s, p), p.size, r);
            perception fast(p);
            const auto got = fast.pool_only(s);
            for (std::size_t k = 0; k < 9; ++k) {
                EXPECT_NEAR(got[k], expected[k], 1e-4 * std::max(1.0, std::abs(expected[k])));
            }
        }
    }
}

TEST(decide, stops_on_a_flat_field_and_takes_the_first_maximum) {
    EXPECT_EQ(decide({}), action::stop);
    EXPECT_EQ(decide({1, 1, 1, 1, 1, 1, 1, 1, 1.0005}), action::stop);  // within the tolerance
    EXPECT_EQ(decide({0, 2, 0, 0, 0, 0, 0, 2, 0}), action::right);
    EXPECT_EQ(decide({0, 0, 0, 0, 0, 0, 0, 0, 1}), action::front_left);
    EXPECT_EQ(decide({-1.2838700001, 0, -5, 0, -9, -9, -9, -9, -1.28387}), action::right);
    EXPECT_EQ(decide({-1.2838700001, -9, -5, -9, -9, -9, -9, -9, -1.28387}), action::back_right)
        << "a difference of rounding size is a tie: the first wins";
}

TEST(actions, names_and_directions_follow_the_paper) {
    EXPECT_EQ(to_string(action::front), "FRONT");
    EXPECT_EQ(swarm::parse_action("BACK_LEFT"), action::back_left);
    EXPECT_FALSE(swarm::parse_action("UP").has_value());
    EXPECT_EQ(direction(action::front).x, 1);
    EXPECT_EQ(direction(action::left).y, 1);
    EXPECT_EQ(direction(action::right).y, -1);
    EXPECT_EQ(direction(action::front_left).x, 1);
    EXPECT_EQ(direction(action::front_left).y, 1);
    EXPECT_NEAR(direction(action::back_right, true).x, -1 / std::sqrt(2.0), 1e-12);
    EXPECT_EQ(direction(action::stop).x, 0);
}

TEST(action_tables, the_27_are_named_z_then_x_then_y_and_their_level_is_the_2d_table) {
    ASSERT_EQ(swarm::spatial_table.size(), 27U);
    ASSERT_EQ(swarm::planar_table.size(), 9U);
    EXPECT_EQ(swarm::spatial_table.stop(), 13U);
    EXPECT_EQ(swarm::spatial_table[13].name, "STOP");
    const std::array<const char*, 3> z{"DOWN", "", "UP"};
    for (std::size_t k = 0; k < 27; ++k) {
        const auto& a = swarm::spatial_table[k];
        const int j = static_cast<int>(k % 3);
        const int i = static_cast<int>(k / 3 % 3);
        const int l = static_cast<int>(k / 9);
        EXPECT_EQ(a.direction, (std::array<int, 3>{j - 1, i - 1, l - 1})) << a.name;
        const std::string_view planar = swarm::planar_table[3 * i + j].name;
        std::string expected = z[l];
        if (planar != "STOP") {
            expected += expected.empty() ? std::string(planar) : "_" + std::string(planar);
        } else if (expected.empty()) {
            expected = "STOP";
        }
        EXPECT_EQ(a.name, expected);
        EXPECT_EQ(swarm::spatial_table.find(a.name), k);
    }
    for (std::size_t k = 0; k < 9; ++k) {
        const auto a = static_cast<action>(k);
        EXPECT_EQ(swarm::spatial_table[swarm::action_id(a).in(swarm::spatial_table)].name, to_string(a))
            << "a 2D action flies a 3D drone level";
        EXPECT_EQ(swarm::action_id(a).in(swarm::planar_table), k);
    }
    EXPECT_EQ(swarm::action_id::at(20).in(swarm::spatial_table), 20U);
}

TEST(action_tables, velocities_are_the_paper_s_unless_normalised) {
    const auto up_front_left = *swarm::spatial_table.find("UP_FRONT_LEFT");
    const auto v = swarm::spatial_table.velocity(up_front_left, 0.35);
    EXPECT_EQ(v.x, 0.35);
    EXPECT_EQ(v.z, 0.35);
    const auto n = swarm::spatial_table.velocity(up_front_left, 0.35, true);
    EXPECT_NEAR(std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z), 0.35, 1e-15);
    const auto d = swarm::planar_table.velocity(index_of(action::back_right), 1.0, true);
    EXPECT_EQ(d.x, -1 / std::sqrt(2.0));
    EXPECT_EQ(d.z, 0.0);
}

TEST(clip, generalises_to_any_factor) {
    EXPECT_EQ(clip_of(84, 2).size, 42);
    EXPECT_EQ(clip_of(84, 2).start, 21);
    EXPECT_EQ(clip_of(84, 1).size, 84);
    EXPECT_EQ(clip_of(84, 1).start, 0);
    EXPECT_EQ(clip_of(84, 2.5).size, 33);
    EXPECT_THROW(static_cast<void>(clip_of(84, 0.5)), std::invalid_argument);
}

}  // namespace
}  // namespace maf::field
