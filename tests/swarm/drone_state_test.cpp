// The fast path of DroneState's codec (drone_state::reader) against its reference, from_json.

#include <gtest/gtest.h>

#include <random>

#include "maf/swarm/drone.hpp"

namespace maf::swarm {
namespace {

std::string envelope_bytes(const json& envelope, bool packed) {
    if (!packed) {
        return envelope.dump();
    }
    std::string out;
    json::to_msgpack(envelope, nlohmann::detail::output_adapter<char>(out));
    return out;
}

/// The state as the reference path reads it: a json value, then from_json.
drone_state reference(const std::string& bytes, bool packed) {
    const json e = packed ? json::from_msgpack(bytes) : json::parse(bytes);
    return e.at("state").get<drone_state>();
}

TEST(drone_state_reader, reads_what_from_json_reads_in_both_encodings) {
    const auto& c = codec_of<drone_state>();
    ASSERT_NE(c.decode_envelope, nullptr);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-3, 3);
    const char* actions[] = {"STOP", "FORWARD", "LEFT", "an action with spaces and \"quotes\""};
    for (int i = 0; i < 400; ++i) {
        drone_state s{u(rng), u(rng), i % 3 == 0 ? 1.0 : u(rng), actions[i % 4], {}};
        for (int k = 0; k < (i % 5 == 0 ? 7056 : i % 4); ++k) {
            s.field.push_back(k % 7 == 0 ? static_cast<float>(k) : static_cast<float>(u(rng)));
        }
        if (i % 7 == 3) {  // a drone that steered: its velocity
            s.velocity = vec3{u(rng), u(rng), u(rng)};
        }
        json envelope{{"type", "DroneState"}, {"state", s}};
        if (i % 6 == 1) {
            envelope["state"]["x"] = i;  // an integer, as another writer might send it
        }
        for (const bool packed : {false, true}) {
            const std::string bytes = envelope_bytes(envelope, packed);
            const auto fast = c.decode_envelope(bytes);
            ASSERT_NE(fast, nullptr) << i << " packed " << packed << ": " << envelope.dump().substr(0, 200);
            const auto& got = *static_cast<const drone_state*>(fast.get());
            const drone_state want = reference(bytes, packed);
            EXPECT_EQ(got.x, want.x) << i;
            EXPECT_EQ(got.y, want.y) << i;
            EXPECT_EQ(got.z, want.z) << i;
            EXPECT_EQ(got.action, want.action) << i;
            EXPECT_EQ(got.field, want.field) << i;
            ASSERT_EQ(got.velocity.has_value(), want.velocity.has_value()) << i;
            ASSERT_EQ(want.velocity.has_value(), s.velocity.has_value()) << i;
            if (want.velocity) {
                EXPECT_EQ(got.velocity->x, want.velocity->x) << i;
                EXPECT_EQ(got.velocity->y, want.velocity->y) << i;
                EXPECT_EQ(got.velocity->z, want.velocity->z) << i;
            }
        }
    }
}

TEST(drone_state_reader, leaves_to_from_json_whatever_it_does_not_read) {
    const auto& c = codec_of<drone_state>();
    const json good{{"type", "DroneState"}, {"state", drone_state{1, 2, 3, "STOP", {0.5F}}}};
    std::vector<json> others;
    others.push_back(good);
    others.back()["type"] = "FieldModulationState";  // the wrong type: from_json's caller names it
    others.push_back(good);
    others.back()["state"].erase("z");  // a missing field: from_json says which
    others.push_back(good);
    others.back()["state"]["extra"] = json{{"nested", 1}};  // from_json ignores it; the reader leaves it
    others.push_back(good);
    others.back()["state"]["x"] = "1";  // a string for a number
    others.push_back(good);
    others.back()["state"]["field"] = json::array({1, json::array({2})});
    others.push_back(good);
    others.back().erase("type");
    others.push_back(json{{"type", "DroneState"}, {"state", 1}});
    for (const auto& e : others) {
        for (const bool packed : {false, true}) {
            EXPECT_EQ(c.decode_envelope(envelope_bytes(e, packed)), nullptr) << e.dump() << " packed " << packed;
        }
    }
    const std::string bytes = good.dump();
    for (const std::string& bad :
         {bytes.substr(0, bytes.size() - 1), bytes + "x", std::string("\x82\xa4type"), std::string()}) {
        EXPECT_EQ(c.decode_envelope(bad), nullptr) << bad;
    }
    EXPECT_NE(c.decode_envelope(bytes), nullptr);
}

TEST(world_state, a_2d_world_encodes_as_before_and_a_3d_one_adds_heights) {
    world_state flat{limits{}, {{1, 2}}, std::nullopt};
    const json j = flat;
    EXPECT_EQ(
        j.dump(),
        R"({"points_of_interest":[{"x":1.0,"y":2.0}],"space_limit":{"x_max":1.5,"x_min":-2.5,"y_max":2.0,"y_min":-1.0}})");
    EXPECT_FALSE(j.get<world_state>().heights.has_value());
    world_state spatial{limits{}, {{1, 2}, {3, 4}}, world_heights{0.1, 1.9, {0.5, 0.7}}};
    const auto back = json(spatial).get<world_state>();
    ASSERT_TRUE(back.heights.has_value());
    EXPECT_EQ(back.heights->z_min, 0.1);
    EXPECT_EQ(back.heights->z_max, 1.9);
    EXPECT_EQ(back.heights->points_z, (std::vector<double>{0.5, 0.7}));
    EXPECT_EQ(back.points_of_interest[1].x, 3);
}

}  // namespace
}  // namespace maf::swarm
