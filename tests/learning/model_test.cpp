// Q-networks as TorchScript files: round trips, models made by PyTorch, shape and file errors, inputs,
// and the batch that evaluates a process's drones together.

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <random>

#include "learning/model.hpp"
#include "q_batch.hpp"
#include "support.hpp"

namespace maf::test {
namespace {

using learning::input_spec;
using learning::q_model;

input_spec field_input(int frames = 1) {
    input_spec s;
    s.what = input_spec::kind::field;
    s.frames = frames;
    return s;
}

std::vector<float> random_inputs(std::size_t n, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> d(0, 1);
    std::vector<float> v(n);
    for (auto& x : v) {
        x = d(rng);
    }
    return v;
}

TEST(q_model, a_saved_and_loaded_network_gives_the_same_q_values) {
    temp_dir dir;
    for (const auto& input : {input_spec{}, field_input(3)}) {
        const auto model = q_model::create(json::object(), input, 5);
        model.save(dir.path() / "m.pt");
        const auto loaded = q_model::load(dir.path() / "m.pt", input);
        const auto x = random_inputs(4 * input.values(), 1);
        EXPECT_EQ(model.q_values(x, 4), loaded.q_values(x, 4)) << input.describe();
        EXPECT_EQ(model.q_values(x, 4).size(), 4 * 9U);
    }
}

TEST(q_model, a_seed_makes_the_same_network_and_another_seed_another) {
    const auto x = random_inputs(2 * 9, 2);
    const auto a = q_model::create(json::object(), {}, 1).q_values(x, 2);
    EXPECT_EQ(a, q_model::create(json::object(), {}, 1).q_values(x, 2));
    EXPECT_NE(a, q_model::create(json::object(), {}, 2).q_values(x, 2));
}

TEST(q_model, a_model_made_by_pytorch_gives_pytorchs_q_values) {
    const auto expected = json::parse(read_file(test_data() / "models" / "pytorch_pooled.json"));
    const auto model = q_model::load(test_data() / "models" / "pytorch_pooled.pt", {});
    std::vector<float> x;
    for (const auto& row : expected["inputs"]) {
        for (const auto& v : row) {
            x.push_back(v.get<float>());
        }
    }
    const auto q = model.q_values(x, 3);
    std::size_t k = 0;
    for (const auto& row : expected["q_values"]) {
        for (const auto& v : row) {
            EXPECT_NEAR(q[k++], v.get<double>(), 1e-5);
        }
    }
    EXPECT_NO_THROW(static_cast<void>(q_model::load(test_data() / "models" / "pytorch_field.pt", field_input())));
}

std::string load_error(const std::filesystem::path& file, const input_spec& input) {
    try {
        static_cast<void>(q_model::load(file, input));
    } catch (const learning::model_error& e) {
        return e.what();
    }
    return "no error";
}

TEST(q_model, wrong_shapes_are_refused_with_the_expected_and_the_found_shape) {
    const auto four = load_error(test_data() / "models" / "wrong_output.pt", {});
    EXPECT_NE(four.find("[2, 9]"), std::string::npos) << four;
    EXPECT_NE(four.find("[2, 4]"), std::string::npos) << four;
    EXPECT_NE(four.find("wrong_output.pt"), std::string::npos) << four;
    // A pooled network given fields.
    const auto pooled_as_field = load_error(test_data() / "models" / "pytorch_pooled.pt", field_input());
    EXPECT_NE(pooled_as_field.find("[2, 1, 84, 84]"), std::string::npos) << pooled_as_field;
}

TEST(q_model, an_output_whose_shape_depends_on_the_batch_is_refused_on_every_pass) {
    const auto model = q_model::load(test_data() / "models" / "batch_of_two.pt", {});  // right for a batch of 2
    EXPECT_EQ(model.q_values(std::vector<float>(18, 1.0F), 2).size(), 18U);
    for (const std::size_t batch : {5, 1000}) {
        const std::size_t pass = std::min(batch, q_model::max_pass_inputs);
        try {
            static_cast<void>(model.q_values(std::vector<float>(9 * batch, 1.0F), batch));
            FAIL() << "no error at a batch of " << batch;
        } catch (const learning::model_error& e) {
            EXPECT_NE(
                std::string(e.what()).find(fmt::format("a batch of {} inputs to [2, 9], expected [{}, 9]", pass, pass)),
                std::string::npos)
                << e.what();
        }
    }
    EXPECT_THROW(static_cast<void>(model.q_values(std::vector<float>(9, 1.0F), 1)), learning::model_error);
}

TEST(q_model, a_swarm_is_evaluated_in_passes_that_give_what_one_input_at_a_time_gives) {
    const auto model = q_model::create(json::object(), field_input(), 3);
    const std::size_t batch = 2 * q_model::max_pass_inputs + 5;  // two whole passes and a part
    const auto x = random_inputs(batch * model.input().values(), 4);
    const auto q = model.q_values(x, batch);
    ASSERT_EQ(q.size(), batch * 9);
    for (const std::size_t k : {std::size_t{0}, q_model::max_pass_inputs, batch - 1}) {
        const auto one =
            model.q_values(std::span<const float>(x).subspan(k * model.input().values(), model.input().values()), 1);
        for (std::size_t a = 0; a < 9; ++a) {
            EXPECT_NEAR(q[k * 9 + a], one[a], 1e-5) << "input " << k;
        }
    }
}

/// The memory `maf validate` says a run needs, in MiB.
double validated_mib(const std::filesystem::path& experiment) {
    const auto r = run_maf({"validate", experiment.string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto at = r.out.find("needs about ");
    const auto mib = r.out.find(" MiB", at);
    EXPECT_TRUE(at != std::string::npos && mib != std::string::npos) << r.out;
    return at == std::string::npos ? 0 : std::stod(r.out.substr(at + 12, mib - at - 12));
}

TEST(q_model, the_memory_a_run_needs_counts_a_field_model_once_and_each_drones_input) {
    const temp_dir dir;
    q_model::create(json::parse(R"({"type": "nature"})"), field_input(), 1).save(dir.path() / "nature.pt");
    const auto swarm = [&](const json& controller) {
        return dir.write_json("swarm.json",
                              {{"run", {{"name", "swarm"}}},
                               {"agents", json::array({{{"class_name", "VirtualDrone2D"},
                                                        {"count", 100},
                                                        {"params",
                                                         {{"config", {{"agent_id", "d{i}"}, {"publish_field", false}}},
                                                          {"controller", controller}}}}})}});
    };
    const double hill = validated_mib(swarm({{"class_name", "HillClimbingController"}}));
    const double dqn = validated_mib(
        swarm({{"class_name", "DQNController"},
               {"params", {{"config", {{"model", (dir.path() / "nature.pt").string()}, {"input", "field"}}}}}}));
    // Each drone's input and its encoder's frame (2 x 84 x 84 floats, 5.4 MiB in all) and the model's 1.7 M
    // parameters (6.4 MiB), before the pass that the load measures; less 1 MiB for the rounding of the two
    // figures. The estimate counted nothing of it, and 1,000 drones of a 1.7 MB model took 2.9 GB.
    EXPECT_GE(dqn - hill, 10.8) << "a swarm of hill climbers needs " << hill << " MiB, of DQN drones " << dqn;
}

TEST(q_model, missing_and_corrupt_files_are_named) {
    temp_dir dir;
    const auto missing = load_error(dir.path() / "none.pt", {});
    EXPECT_NE(missing.find("none.pt does not exist"), std::string::npos) << missing;
    std::ofstream(dir.path() / "bad.pt") << "not a zip archive";
    const auto corrupt = load_error(dir.path() / "bad.pt", {});
    EXPECT_NE(corrupt.find("bad.pt is not a TorchScript model"), std::string::npos) << corrupt;
}

TEST(input_encoder, pooled_input_is_the_block_means_and_field_frames_are_oldest_first) {
    std::array<double, 9> pooled{};
    for (std::size_t k = 0; k < 9; ++k) {
        pooled[k] = 784.0 * static_cast<double>(k);  // a block of 28 x 28 cells, each worth k
    }
    swarm::drone_observation o;
    o.pooled = pooled;
    std::vector<float> out(9);
    learning::input_encoder(input_spec{}).encode(o, out);
    for (std::size_t k = 0; k < 9; ++k) {
        EXPECT_FLOAT_EQ(out[k], static_cast<float>(k));
    }
    learning::input_encoder frames(field_input(3));
    const std::size_t n = 84 * 84;
    std::vector<float> stacked(3 * n);
    std::vector<float> f(n, 1.0F);
    o.field = f;
    frames.encode(o, stacked);  // the first field fills every frame
    EXPECT_EQ(stacked[0], 1.0F);
    EXPECT_EQ(stacked[2 * n], 1.0F);
    std::vector<float> g(n, 2.0F);
    o.field = g;
    frames.encode(o, stacked);
    EXPECT_EQ(stacked[0], 1.0F);
    EXPECT_EQ(stacked[n], 1.0F);
    EXPECT_EQ(stacked[2 * n], 2.0F) << "the newest field is the last frame";
    o.field = {};
    EXPECT_THROW(frames.encode(o, stacked), std::runtime_error) << "a decision-only drone has no field";
}

TEST(input_encoder, encode_pooled_of_a_field_is_the_block_means) {
    std::vector<float> field(84 * 84);
    for (int r = 0; r < 84; ++r) {
        for (int q = 0; q < 84; ++q) {
            field[static_cast<std::size_t>(r) * 84 + q] = static_cast<float>(3 * (r / 28) + q / 28);
        }
    }
    std::vector<float> out(9);
    learning::encode_pooled(field, {}, out);
    for (std::size_t k = 0; k < 9; ++k) {
        EXPECT_FLOAT_EQ(out[k], static_cast<float>(k));
    }
}

TEST(q_batch, drones_observed_in_one_tick_are_evaluated_in_one_forward_pass) {
    auto model = std::make_shared<const q_model>(q_model::create(json::object(), {}, 3));
    learning::q_batch batch(model);
    std::vector<std::size_t> slots;
    for (int i = 0; i < 50; ++i) {
        slots.push_back(batch.join("d" + std::to_string(i), static_cast<std::uint64_t>(i), 0.0));
    }
    const auto x = random_inputs(50 * 9, 4);
    for (int tick = 0; tick < 3; ++tick) {
        for (std::size_t i = 0; i < slots.size(); ++i) {
            std::array<double, 9> pooled{};
            for (std::size_t k = 0; k < 9; ++k) {
                pooled[k] = 784.0 * x[i * 9 + k] * (tick + 1);
            }
            swarm::drone_observation o;
            o.pooled = pooled;
            batch.observe(slots[i], o);
        }
        std::vector<float> inputs(x.size());
        for (std::size_t i = 0; i < inputs.size(); ++i) {
            inputs[i] = x[i] * static_cast<float>(tick + 1);
        }
        const auto expected = model->greedy(inputs, slots.size());
        for (std::size_t i = 0; i < slots.size(); ++i) {
            EXPECT_EQ(batch.act(slots[i]).in(swarm::planar_table), expected[i]) << "drone " << i << ", tick " << tick;
        }
        EXPECT_EQ(batch.forward_passes(), static_cast<std::uint64_t>(tick + 1));
    }
}

TEST(q_batch, epsilon_one_explores_every_action_from_the_drones_seed) {
    auto model = std::make_shared<const q_model>(q_model::create(json::object(), {}, 3));
    const auto actions = [&](std::uint64_t seed) {
        learning::q_batch batch(model);
        const auto slot = batch.join("a", seed, 1.0);
        std::vector<std::size_t> out;
        for (int i = 0; i < 200; ++i) {
            const std::array<double, 9> flat{};
            batch.observe(slot, {{}, {}, flat});
            out.push_back(batch.act(slot).in(swarm::planar_table));
        }
        return out;
    };
    const auto a = actions(1);
    EXPECT_EQ(a, actions(1));
    EXPECT_NE(a, actions(2));
    std::set<std::size_t> seen(a.begin(), a.end());
    EXPECT_EQ(seen.size(), 9U);
}

TEST(input_encoder, encode_pooled_of_a_cube_is_its_27_block_means_in_table_order) {
    learning::input_spec spatial;
    spatial.dimensions = 3;
    std::vector<float> cube(84 * 84 * 84);
    for (int s = 0; s < 84; ++s) {
        for (int r = 0; r < 84; ++r) {
            for (int q = 0; q < 84; ++q) {
                cube[(static_cast<std::size_t>(s) * 84 + r) * 84 + q] =
                    static_cast<float>(9 * (s / 28) + 3 * (r / 28) + q / 28);
            }
        }
    }
    std::vector<float> out(27);
    learning::encode_pooled(cube, spatial, out);
    for (std::size_t k = 0; k < 27; ++k) {
        EXPECT_FLOAT_EQ(out[k], static_cast<float>(k)) << swarm::spatial_table[k].name;
    }
}

TEST(q_model, a_3d_network_gives_27_q_values_and_refuses_a_2d_drone) {
    learning::input_spec spatial;
    spatial.dimensions = 3;
    EXPECT_EQ(spatial.values(), 27U);
    EXPECT_EQ(spatial.describe(), "3D pooled");
    const auto mlp = q_model::create(json::object(), spatial, 5);
    const auto x = random_inputs(4 * 27, 6);
    EXPECT_EQ(mlp.q_values(x, 4).size(), 4U * 27);
    for (const auto a : mlp.greedy(x, 4)) {
        EXPECT_LT(a, 27U);
    }
    learning::input_encoder encoder(spatial);
    std::vector<float> in(27);
    const std::array<double, 9> planar{};
    swarm::drone_observation o;
    o.pooled = planar;
    try {
        encoder.encode(o, in);
        ADD_FAILURE() << "a 2D drone fed a 3D network";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("flies 3D drones (27 actions"), std::string::npos) << e.what();
    }
    std::array<double, 27> pooled{};
    pooled[22] = 1;  // UP
    o.pooled = pooled;
    o.actions = &swarm::spatial_table;
    encoder.encode(o, in);
    EXPECT_FLOAT_EQ(in[22], static_cast<float>(1 / (28.0 * 28.0 * 28.0)));
}

TEST(q_model, a_3d_field_network_convolves_the_cube_and_nature_stays_2d) {
    learning::input_spec cube;
    cube.what = learning::input_spec::kind::field;
    cube.dimensions = 3;
    cube.size = 24;  // a small cube: the same layers as 84^3 (kernel = stride = size / 12, then 4)
    EXPECT_EQ(cube.shape(5), (std::vector<std::int64_t>{5, 1, 24, 24, 24}));
    const auto conv = q_model::create(json::object(), cube, 7);
    const auto x = random_inputs(3 * cube.values(), 8);
    EXPECT_EQ(conv.q_values(x, 3).size(), 3U * 27);
    EXPECT_THROW(static_cast<void>(q_model::create({{"type", "nature"}}, cube, 7)), config_error);
}

TEST(q_batch, a_3d_swarm_explores_all_27_actions) {
    learning::input_spec spatial;
    spatial.dimensions = 3;
    auto model = std::make_shared<const q_model>(q_model::create(json::object(), spatial, 3));
    learning::q_batch batch(model);
    const auto slot = batch.join("a", 1, 1.0);
    std::set<std::size_t> seen;
    for (int i = 0; i < 1000; ++i) {
        const std::array<double, 27> flat{};
        batch.observe(slot, {{}, {}, flat, &swarm::spatial_table});
        seen.insert(batch.act(slot).in(swarm::spatial_table));
    }
    EXPECT_EQ(seen.size(), 27U);
    EXPECT_EQ(*seen.rbegin(), 26U);
}

TEST(q_model, an_actor_saved_and_loaded_gives_the_same_velocities_in_minus_one_to_one) {
    temp_dir dir;
    for (const int dims : {2, 3}) {
        input_spec input;
        input.dimensions = dims;
        const auto actor = q_model::create(json::object(), input, 5, learning::model_head::velocity);
        EXPECT_EQ(actor.outputs(), static_cast<std::size_t>(dims));
        const auto file = dir.path() / fmt::format("actor{}.pt", dims);
        actor.save(file);
        EXPECT_EQ(learning::read_head(file, input), learning::model_head::velocity);
        const auto loaded = q_model::load(file, input, learning::model_head::velocity);
        auto x = random_inputs(100 * input.values(), 6);
        for (auto& v : x) {  // large inputs saturate the tanh
            v *= 50;
        }
        const auto out = actor.q_values(x, 100);
        EXPECT_EQ(out, loaded.q_values(x, 100)) << "a round trip gives identical actions";
        ASSERT_EQ(out.size(), 100U * dims);
        EXPECT_TRUE(std::all_of(out.begin(), out.end(), [](float v) { return v >= -1 && v <= 1; }));
        EXPECT_GT(*std::max_element(out.begin(), out.end()), 0.9F) << "the tanh spans its range";
        // A Q-network's file is told apart by its outputs, and refused where an actor is expected.
        q_model::create(json::object(), input, 5).save(dir.path() / "q.pt");
        EXPECT_EQ(learning::read_head(dir.path() / "q.pt", input), learning::model_head::q_values);
        try {
            static_cast<void>(q_model::load(dir.path() / "q.pt", input, learning::model_head::velocity));
            ADD_FAILURE() << "a Q-network loaded as an actor";
        } catch (const learning::model_error& e) {
            EXPECT_NE(std::string(e.what()).find(fmt::format("expected [2, {}]", dims)), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("velocity"), std::string::npos) << e.what();
        }
    }
}

TEST(q_batch, an_actor_flies_its_outputs_times_the_speed_and_explores_with_clamped_noise) {
    auto model =
        std::make_shared<const q_model>(q_model::create(json::object(), {}, 3, learning::model_head::velocity));
    const auto x = random_inputs(9, 8);
    std::array<double, 9> pooled{};
    for (std::size_t k = 0; k < 9; ++k) {
        pooled[k] = 784.0 * x[k];
    }
    const auto expected = model->q_values(x, 1);
    const auto fly = [&](std::uint64_t seed, double noise) {
        learning::q_batch batch(model);
        const auto slot = batch.join("a", seed, noise, 0.4);
        std::vector<swarm::vec3> out;
        for (int i = 0; i < 100; ++i) {
            swarm::drone_observation o;
            o.pooled = pooled;
            batch.observe(slot, o);
            const auto a = batch.act(slot);
            EXPECT_TRUE(a.continuous());
            const auto last = batch.last_action(slot);
            EXPECT_EQ(last.size(), 2U);
            EXPECT_NEAR(a.commanded().x, last[0] * 0.4, 1e-6) << "the replay keeps what the drone was told";
            EXPECT_NEAR(a.commanded().y, last[1] * 0.4, 1e-6);
            EXPECT_EQ(a.commanded().z, 0);
            out.push_back(a.commanded());
        }
        return out;
    };
    const auto greedy = fly(1, 0);
    for (const auto& v : greedy) {
        EXPECT_NEAR(v.x, expected[0] * 0.4, 1e-6);
        EXPECT_NEAR(v.y, expected[1] * 0.4, 1e-6);
    }
    const auto noisy = fly(1, 1.5);
    const auto again = fly(1, 1.5);
    const auto other = fly(2, 1.5);
    bool repeats = true;
    bool differs = false;
    bool clamped = false;
    for (std::size_t i = 0; i < noisy.size(); ++i) {
        repeats = repeats && noisy[i].x == again[i].x && noisy[i].y == again[i].y;
        differs = differs || noisy[i].x != other[i].x;
        EXPECT_LE(std::abs(noisy[i].x), 0.4 + 1e-9);
        EXPECT_LE(std::abs(noisy[i].y), 0.4 + 1e-9);
        clamped = clamped || std::abs(noisy[i].x) > 0.4 - 1e-9;
    }
    EXPECT_TRUE(repeats) << "the drone's seed decides its noise";
    EXPECT_TRUE(differs);
    EXPECT_TRUE(clamped) << "noise of 1.5 reaches the bounds, which hold";
}

}  // namespace
}  // namespace maf::test
