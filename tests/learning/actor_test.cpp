// TD3 and ActorController through the real maf binary: a short seeded training beats a random policy, two
// trainings give the same model, the trained actor flies a swarm within its speed, and wrong models are refused.

#include <gtest/gtest.h>

#include <cmath>
#include <tuple>

#include "learning/model.hpp"
#include "learning_support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

/// A TD3 training of a few seconds on circle_around_center; `warmup` above its steps trains nothing.
std::filesystem::path td3_training(const temp_dir& dir, const std::string& name, unsigned episodes,
                                   std::size_t warmup = 200) {
    return dir.write_json(name, {{"experiment", experiment_file("circle_around_center.json").string()},
                                 {"method", "td3"},
                                 {"seed", 3},
                                 {"episode", {{"duration", 15}, {"jitter", 0.2}}},
                                 {"td3",
                                  {{"episodes", episodes},
                                   {"warmup", warmup},
                                   {"replay", std::max<std::size_t>(warmup, 50000)},
                                   {"eval_every", 0},
                                   {"noise", {{"start", 0.5}, {"end", 0.1}, {"steps", 3000}}}}}});
}

std::filesystem::path train(const std::filesystem::path& file, const std::filesystem::path& out) {
    const auto r = run_maf({"train", file.string(), "--out", out.string()}, {}, 300s);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return out / "model.pt";
}

TEST(td3, a_seeded_training_of_seconds_beats_a_random_policy) {
    temp_dir dir;
    const auto out = dir.path() / "out";
    const auto r = run_maf({"train", td3_training(dir, "train.json", 12).string(), "--out", out.string()}, {}, 300s);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("episode 12/12"), std::string::npos) << "progress on the terminal: " << r.err;
    EXPECT_NE(r.err.find("noise"), std::string::npos) << r.err;
    const auto summary = json::parse(r.out);
    EXPECT_EQ(summary["method"], "td3");
    EXPECT_GT(summary["updates"].get<int>(), 1000);
    for (const char* f : {"model.pt", "best.pt", "train.csv", "learning_curve.png", "summary.json"}) {
        EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
    }
    EXPECT_EQ(
        csv_rows(out / "train.csv", "episode,steps,mean_reward,loss,noise,updates,updates_per_s,elapsed_s,eval_reward")
            .size(),
        12U);
    // The untrained actor (no update: the warmup is never reached), and the trained one drowned in noise.
    const auto untrained = train(td3_training(dir, "untrained.json", 1, 100000), dir.path() / "untrained");
    const auto figure = [](const json& sides) { return sides["actor"]["mean_reward_per_drone_step"].get<double>(); };
    const double trained = figure(eval_json(out / "model.pt", dir.path() / "greedy", 0));
    const double before = figure(eval_json(untrained, dir.path() / "before", 0));
    const double noisy = figure(eval_json(out / "model.pt", dir.path() / "noisy", 1));
    EXPECT_GT(trained, before + 0.1) << "trained " << trained << ", untrained " << before;
    EXPECT_GT(trained, noisy + 0.05) << "trained " << trained << ", with noise 1 " << noisy;
}

TEST(td3, two_seeded_trainings_give_identical_models) {
    temp_dir dir;
    const auto file = td3_training(dir, "train.json", 3);
    const auto a = train(file, dir.path() / "a");
    const auto b = train(file, dir.path() / "b");
    EXPECT_EQ(read_file(a), read_file(b)) << "the same bytes";
    const auto untrained = train(td3_training(dir, "untrained.json", 1, 100000), dir.path() / "untrained");
    const auto actor = [](const std::filesystem::path& f) {
        return learning::q_model::load(f, {}, learning::model_head::velocity);
    };
    std::vector<float> x(9 * 64);
    for (std::size_t i = 0; i < x.size(); ++i) {
        x[i] = static_cast<float>(std::sin(static_cast<double>(i)));
    }
    EXPECT_EQ(actor(a).q_values(x, 64), actor(b).q_values(x, 64));
    EXPECT_NE(actor(a).q_values(x, 64), actor(untrained).q_values(x, 64)) << "the training changed the actor";
}

TEST(td3, mistakes_in_its_section_are_config_errors_naming_the_key) {
    temp_dir dir;
    const json base = json::parse(read_file(td3_training(dir, "base.json", 1)));
    for (const auto& [key, value, says] :
         {std::tuple{"target_update", json(5), "unknown key \"target_update\""},  // a DQN key
          std::tuple{"tau", json(2), "td3.tau: must be in (0, 1]"},
          std::tuple{"critic_hidden", json::array({0}), "td3.critic_hidden"},
          std::tuple{"noise_clip", json(-1), "td3.noise_clip"}}) {
        json training = base;
        training["td3"][key] = value;
        const auto r = run_maf({"train", dir.write_json(std::string(key) + ".json", training).string(), "--out",
                                (dir.path() / key).string()});
        EXPECT_EQ(r.exit_code, 2) << key << ": " << r.err;
        EXPECT_NE(r.err.find(says), std::string::npos) << r.err;
    }
}

json actor_experiment(const std::filesystem::path& model, double max_speed) {
    json config = json::parse(read_file(experiment_file("circle_around_center.json")));
    for (auto& a : config["agents"]) {
        a["params"]["controller"] = {{"class_name", "ActorController"},
                                     {"params", {{"config", {{"model", model.string()}, {"max_speed", max_speed}}}}}};
    }
    config["run"]["clock"] = "virtual";
    config["run"]["duration"] = 10;
    return config;
}

TEST(actor_controller, the_shipped_actor_flies_velocities_within_the_drones_speed) {
    temp_dir dir;
    const auto model = source_dir() / "experiments" / "models" / "circle_around_center_td3.pt";
    const auto file = dir.write_json("actor.json", actor_experiment(model, 2.0));
    const auto out = dir.path() / "run";
    const auto r = run_maf({"run", file.string(), "--out", out.string()}, {}, 120s);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto rows = csv_rows(out / "velocities.csv", "time_s,agent_id,vx,vy,vz");
    ASSERT_GE(rows.size(), 5U * 90);
    double fastest = 0;
    std::set<std::string> speeds;
    for (const auto& row : rows) {
        const double speed = std::hypot(std::stod(row[2]), std::stod(row[3]));
        fastest = std::max(fastest, speed);
        speeds.insert(row[2]);
    }
    // max_speed 2 asks for more than the drones' max_vel (0.35 m/s), which clamps it.
    EXPECT_LE(fastest, 0.35 + 1e-3);
    EXPECT_GT(fastest, 0.3);
    EXPECT_GT(speeds.size(), 50U) << "the speed varies";
}

TEST(actor_controller, validate_refuses_a_q_network_and_a_model_shared_with_a_dqn_controller) {
    temp_dir dir;
    const auto q_network = source_dir() / "experiments" / "models" / "circle_around_center_dqn.pt";
    auto r = run_maf({"validate", dir.write_json("q.json", actor_experiment(q_network, 0.5)).string()});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("agents[0].params.controller.params.config.model"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("expected [2, 2]"), std::string::npos) << r.err;
    auto mixed = actor_experiment(source_dir() / "experiments" / "models" / "circle_around_center_td3.pt", 0.5);
    mixed["agents"][1]["params"]["controller"]["class_name"] = "DQNController";
    mixed["agents"][1]["params"]["controller"]["params"]["config"].erase("max_speed");
    r = run_maf({"validate", dir.write_json("mixed.json", mixed).string()});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("agents[1]"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("flown by both a DQNController and an ActorController"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace maf::test
