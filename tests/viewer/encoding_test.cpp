#include <gtest/gtest.h>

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

}  // namespace
}  // namespace maf::viewer
