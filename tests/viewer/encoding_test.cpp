#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <random>
#include <set>

#include "swarm/field.hpp"
#include "viewer/encoding.hpp"

namespace maf::viewer {
namespace {

std::vector<unsigned char> unbase64(const std::string& text) {
    const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::vector<unsigned char> out;
    std::uint32_t bits = 0;
    int count = 0;
    for (const char c : text) {
        if (c == '=') {
            break;
        }
        bits = (bits << 6U) | static_cast<std::uint32_t>(alphabet.find(c));
        count += 6;
        if (count >= 8) {
            count -= 8;
            out.push_back(static_cast<unsigned char>((bits >> static_cast<unsigned>(count)) & 0xFFU));
        }
    }
    return out;
}

TEST(viewer_encoding, positions_in_millimetres_and_actions_as_digits) {
    const std::vector<swarm::vec2> points{{1.2344, -0.5}, {0.0006, 2}};
    EXPECT_EQ(millimetres(points), json({1234, -500, 1, 2000}));
    // A plugin may publish anything: std::lround of 1e311 mm is undefined (LONG_MIN here)
    const std::vector<swarm::vec2> wild{{1e308, -1e308}, {std::nan(""), 0}};
    EXPECT_EQ(millimetres(wild), json({1'000'000'000'000'000, -1'000'000'000'000'000, 0, 0}));
    EXPECT_EQ(action_digit("STOP"), '4');
    EXPECT_EQ(action_digit("FRONT_LEFT"), '8');
    EXPECT_EQ(action_digit("nonsense"), '4');
    EXPECT_EQ(action_names()[5], "FRONT");
}

TEST(viewer_encoding, the_3d_actions_follow_the_2d_ones_and_every_name_has_its_own_character) {
    const auto names = action_names();
    ASSERT_EQ(names.size(), 27U);
    for (std::size_t k = 0; k < 9; ++k) {
        EXPECT_EQ(names[k], swarm::planar_table[k].name) << "the 2D digits are as they were";
    }
    EXPECT_EQ(names[9], "DOWN_BACK_RIGHT");
    EXPECT_EQ(names[26], "UP_FRONT_LEFT");
    std::set<char> seen;
    for (const auto& a : swarm::spatial_table.actions()) {
        const char c = action_digit(a.name);
        EXPECT_EQ(names[static_cast<std::size_t>(c - '0')], a.name);
        seen.insert(c);
    }
    EXPECT_EQ(seen.size(), 27U);
    EXPECT_EQ(action_digit("UP"), static_cast<char>('0' + 9 + 13));  // the 14th of the 18 3D-only names
}

TEST(viewer_encoding, a_field_frame_decodes_to_the_field) {
    constexpr int n = 84;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> value(-1, 5);
    std::vector<float> f(n * n);
    for (auto& v : f) {
        v = value(rng);
    }
    const json frame = json::parse(field_frame("A", 1.5, f, n, "LEFT"));
    EXPECT_EQ(frame["agent"], "A");
    EXPECT_EQ(frame["action"], "LEFT");
    const auto bytes = unbase64(frame["data"]);
    ASSERT_EQ(bytes.size(), f.size());
    const float min = frame["min"];
    const float max = frame["max"];
    for (std::size_t i = 0; i < f.size(); ++i) {
        ASSERT_NEAR(min + bytes[i] * (max - min) / 255, f[i], (max - min) / 255) << i;
    }
    const auto pooled = field::pool<float>(f, n, swarm::reward::sum);
    for (std::size_t k = 0; k < 9; ++k) {
        EXPECT_NEAR(frame["pooled"][k].get<double>(), pooled[k], 1e-6);
    }
}

TEST(viewer_encoding, a_3d_field_frame_holds_the_three_central_slices_of_the_cube_and_27_pooled_sums) {
    constexpr int n = 12;
    std::mt19937 rng(4);
    std::uniform_real_distribution<float> value(-1, 5);
    std::vector<float> cube(n * n * n);
    for (auto& v : cube) {
        v = value(rng);
    }
    const auto at = [&](int s, int r, int q) { return cube[(static_cast<std::size_t>(s) * n + r) * n + q]; };
    const json frame = json::parse(field_frame_3d("A", 2.0, cube, n, "UP_LEFT"));
    EXPECT_EQ(frame["dimensions"], 3);
    EXPECT_EQ(frame["action"], "UP_LEFT");
    const float min = frame["min"];
    const float max = frame["max"];
    EXPECT_EQ(min, *std::min_element(cube.begin(), cube.end())) << "scaled over the whole cube";
    EXPECT_EQ(max, *std::max_element(cube.begin(), cube.end()));
    const int mid = n / 2;
    const std::map<std::string, std::function<float(int, int)>> slices{
        {"xy", [&](int a, int b) { return at(mid, a, b); }},
        {"xz", [&](int a, int b) { return at(a, mid, b); }},
        {"yz", [&](int a, int b) { return at(a, b, mid); }}};
    for (const auto& [name, expected] : slices) {
        const auto bytes = unbase64(frame["slices"][name]);
        ASSERT_EQ(bytes.size(), static_cast<std::size_t>(n * n)) << name;
        for (int a = 0; a < n; ++a) {
            for (int b = 0; b < n; ++b) {
                ASSERT_NEAR(min + bytes[static_cast<std::size_t>(a * n + b)] * (max - min) / 255, expected(a, b),
                            (max - min) / 255)
                    << name << " " << a << " " << b;
            }
        }
    }
    ASSERT_EQ(frame["pooled"].size(), 27U);
    const int block = n / 3;
    for (int l = 0; l < 3; ++l) {
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                double sum = 0;
                for (int s = l * block; s < (l + 1) * block; ++s) {
                    for (int r = i * block; r < (i + 1) * block; ++r) {
                        for (int q = j * block; q < (j + 1) * block; ++q) {
                            sum += at(s, r, q);
                        }
                    }
                }
                EXPECT_NEAR(frame["pooled"][9 * l + 3 * i + j].get<double>(), sum, 1e-3) << l << i << j;
            }
        }
    }
}

TEST(viewer_encoding, heights_and_a_boxs_limits_in_millimetres_and_metres) {
    const std::vector<double> z{0.5, -0.0004, std::nan("")};
    EXPECT_EQ(millimetres(std::span<const double>(z)), json::parse("[500, 0, 0]"));
    const json l = limits_json(swarm::box{-1, 1, -2, 2, 0.1, 1.9});
    EXPECT_EQ(l["z_min"], 0.1);
    EXPECT_EQ(l["z_max"], 1.9);
    EXPECT_EQ(l["y_min"], -2);
    EXPECT_FALSE(limits_json(swarm::limits{}).contains("z_min")) << "a 2D world's limits stay as they were";
}

}  // namespace
}  // namespace maf::viewer
