// maf train, maf eval and DQNController through the real maf binary: a short seeded training beats a random
// policy, trainings repeat, imitation agrees with the hill climber, wrong models are refused, and PyTorch
// opens what maf trains.

#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <map>

#include "learning/model.hpp"
#include "learning_support.hpp"
#include "maf/errors.hpp"
#include "record/npy.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

/// A Double DQN training of a few seconds on circle_around_center (or `experiment`).
std::filesystem::path dqn_training(const temp_dir& dir, unsigned episodes,
                                   const std::string& experiment = "circle_around_center.json") {
    return dir.write_json("train.json", {{"experiment", experiment_file(experiment).string()},
                                         {"method", "dqn"},
                                         {"input", "pooled"},
                                         {"seed", 3},
                                         {"episode", {{"duration", 15}, {"jitter", 0.2}}},
                                         {"dqn",
                                          {{"episodes", episodes},
                                           {"warmup", 200},
                                           {"eval_every", 0},
                                           {"epsilon", {{"start", 1.0}, {"end", 0.1}, {"steps", 3000}}}}}});
}

TEST(train, a_seeded_dqn_training_of_seconds_beats_a_random_policy) {
    temp_dir dir;
    const auto r = run_maf({"train", dqn_training(dir, 12).string(), "--out", (dir.path() / "out").string()}, {}, 300s);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("episode 12/12"), std::string::npos) << "progress on the terminal: " << r.err;
    const auto summary = json::parse(r.out);
    EXPECT_GT(summary["updates"].get<int>(), 1000);
    for (const char* f : {"model.pt", "best.pt", "train.csv", "learning_curve.png", "summary.json"}) {
        EXPECT_TRUE(std::filesystem::exists(dir.path() / "out" / f)) << f;
    }
    EXPECT_EQ(csv_rows(dir.path() / "out" / "train.csv",
                       "episode,steps,mean_reward,loss,epsilon,updates,updates_per_s,elapsed_s,eval_reward")
                  .size(),
              12U);
    const auto model = dir.path() / "out" / "model.pt";
    const double trained =
        eval_json(model, dir.path() / "greedy", 0)["dqn"]["mean_reward_per_drone_step"].get<double>();
    const double random = eval_json(model, dir.path() / "random", 1)["dqn"]["mean_reward_per_drone_step"].get<double>();
    EXPECT_GT(trained, random + 0.1) << "trained " << trained << ", random " << random;
}

TEST(train, a_3d_dqn_training_learns_27_actions_and_beats_a_random_policy) {
    temp_dir dir;
    const auto r = run_maf({"train", dqn_training(dir, 12, "circle_around_center_3d.json").string(), "--out",
                            (dir.path() / "out").string()},
                           {}, 300s);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(json::parse(r.out)["input"], "3D pooled") << "the drones' dimensions decide the network's";
    const auto model = dir.path() / "out" / "model.pt";
    learning::input_spec spatial;
    spatial.dimensions = 3;
    EXPECT_EQ(learning::q_model::load(model, spatial).q_values(std::vector<float>(27, 0.1F), 1).size(), 27U);
    EXPECT_THROW(static_cast<void>(learning::q_model::load(model, {})), learning::model_error)
        << "a 3D model is no 2D one";
    const auto reward = [&](const char* name, double epsilon) {
        return eval_json(model, dir.path() / name, epsilon,
                         "circle_around_center_3d.json")["dqn"]["mean_reward_per_drone_step"]
            .get<double>();
    };
    const double trained = reward("greedy", 0);
    const double random = reward("random", 1);
    EXPECT_GT(trained, random + 0.1) << "trained " << trained << ", random " << random;
}

TEST(train, imitation_of_recorded_3d_fields_trains_a_3d_convolutional_network) {
    temp_dir dir;
    json config = json::parse(read_file(experiment_file("circle_around_center_3d.json")));
    config["run"] = {{"name", "fields_3d"}, {"clock", "virtual"}, {"duration", 5}};
    config["log_handlers"] = json::array({{{"class_name", "PositionLogger"}}});
    for (auto& agent : config["agents"]) {
        auto& c = agent["params"]["config"];
        if (c["agent_id"] == "A" || c["agent_id"] == "B") {  // two drones: a cube is 2.4 MB a frame
            c["record_field"] = true;
            c["publish_field"] = true;
            config["log_handlers"].push_back(
                {{"class_name", "FieldStateLogger"}, {"params", {{"config", {{"agent_id", c["agent_id"]}}}}}});
        }
    }
    const auto recorded = dir.write_json("record.json", config);
    const double shift[][3] = {{0.2, -0.1, 0.1}, {-0.15, 0.2, -0.1}, {0.1, 0.15, 0}, {-0.2, -0.2, 0}, {0.25, 0.05, 0}};
    for (std::size_t i = 0; i < config["agents"].size(); ++i) {
        auto& p = config["agents"][i]["params"]["config"]["initial_position"];
        for (int k = 0; k < 3; ++k) {
            p[std::string(1, "xyz"[k])] = p[std::string(1, "xyz"[k])].get<double>() + shift[i][k];
        }
    }
    config["run"]["duration"] = 3;
    const auto held = dir.write_json("held.json", config);
    for (const auto& [file, out] : {std::pair{recorded, "recorded"}, std::pair{held, "held"}}) {
        const auto r = run_maf({"run", file.string(), "--out", (dir.path() / out).string()}, {}, 120s);
        ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    // What always answering the held-out run's most frequent action would agree on: the bar to clear.
    std::map<std::string, int> counts;
    int labels = 0;
    for (const char* id : {"A", "B"}) {
        const auto rows = csv_rows(dir.path() / "held" / "fields" / (std::string(id) + ".csv"), "frame,time_s,action");
        for (std::size_t k = 1; k < rows.size(); ++k) {
            ++counts[rows[k][2]];
            ++labels;
        }
    }
    int most = 0;
    for (const auto& [action, n] : counts) {
        most = std::max(most, n);
    }
    const double majority = static_cast<double>(most) / labels;
    const auto training = dir.write_json(
        "imitate.json",
        {{"method", "imitation"},
         {"input", "field"},
         {"seed", 1},
         {"imitation", {{"runs", {"recorded"}}, {"holdout_runs", {"held"}}, {"epochs", 12}, {"batch_size", 32}}}});
    const auto r =
        run_maf({"train", training.string(), "--out", (dir.path() / "out").string(), "--threads", "2"}, {}, 300s);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto summary = json::parse(r.out);
    EXPECT_EQ(summary["input"], "3D field with 1 frame");
    EXPECT_EQ(summary["held_out"].get<int>(), labels);
    EXPECT_GE(summary["best_holdout_agreement"].get<double>(), std::max(0.6, majority + 0.2))
        << "the most frequent action alone agrees on " << majority << "; " << r.err;
    learning::input_spec cube{learning::input_spec::kind::field};
    cube.dimensions = 3;
    EXPECT_NO_THROW(static_cast<void>(learning::q_model::load(dir.path() / "out" / "best.pt", cube)));
}

TEST(train, dimensions_that_are_not_the_drones_are_config_errors) {
    temp_dir dir;
    json file = json::parse(read_file(dqn_training(dir, 1, "circle_around_center_3d.json")));
    file["dimensions"] = 2;
    auto r = run_maf({"train", dir.write_json("two.json", file).string(), "--out", (dir.path() / "two").string()});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("the file says 2, and the drones of"), std::string::npos) << r.err;
    // A 2D model on 3D drones fails the run, saying what to set.
    json doc = json::parse(read_file(experiment_file("circle_around_center_3d_dqn.json")));
    for (auto& a : doc["agents"]) {
        a["params"]["controller"]["params"]["config"]["model"] =
            (source_dir() / "experiments" / "models" / "circle_around_center_dqn.pt").string();
        a["params"]["controller"]["params"]["config"].erase("dimensions");
    }
    doc["run"]["clock"] = "virtual";
    doc["run"]["duration"] = 1;
    r = run_maf({"run", dir.write_json("mixed.json", doc).string(), "--out", (dir.path() / "mixed").string()});
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.err.find("set \"dimensions\": 3"), std::string::npos) << r.err;
}

/// train.csv without its wall-clock columns.
std::vector<std::vector<std::string>> figures_of(const std::filesystem::path& csv) {
    auto rows = csv_rows(csv, "episode,steps,mean_reward,loss,epsilon,updates,updates_per_s,elapsed_s,eval_reward");
    for (auto& row : rows) {
        row.erase(row.begin() + 6, row.begin() + 8);
    }
    return rows;
}

/// Sends `sig` to a training once train.csv has two rows, and checks that it finishes the episode or epoch under
/// way and writes what it learnt, with `"finished": false`.
void expect_a_signal_keeps_the_training(child_process& p, int sig, const std::filesystem::path& out,
                                        const std::string& header, const std::string& count_key,
                                        learning::input_spec input) {
    const auto rows = [&] {
        return std::filesystem::exists(out / "train.csv") ? csv_rows(out / "train.csv", header).size() : 0;
    };
    ASSERT_TRUE(eventually([&] { return rows() >= 2; }, 300s)) << p.err();
    p.signal(sig);
    const int status = p.wait(120s);
    ASSERT_TRUE(WIFEXITED(status)) << status << p.err();
    EXPECT_EQ(WEXITSTATUS(status), 0) << p.err();
    EXPECT_NE(p.err().find("stopped by " + signal_text(sig) + " after"), std::string::npos) << p.err();
    for (const char* f : {"model.pt", "best.pt", "learning_curve.png", "summary.json"}) {
        EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
    }
    const auto summary = json::parse(read_file(out / "summary.json"));
    EXPECT_FALSE(summary["finished"].get<bool>());
    EXPECT_EQ(summary[count_key].get<std::size_t>(), rows()) << "each episode or epoch begun is finished and logged";
    EXPECT_NO_THROW(static_cast<void>(learning::q_model::load(out / "model.pt", input)));
}

TEST(train, sigint_ends_a_dqn_training_after_the_episode_with_its_models_and_summary) {
    temp_dir dir;
    const auto out = dir.path() / "out";
    child_process p({maf_binary().string(), "train", dqn_training(dir, 1000).string(), "--out", out.string()});
    expect_a_signal_keeps_the_training(
        p, SIGINT, out, "episode,steps,mean_reward,loss,epsilon,updates,updates_per_s,elapsed_s,eval_reward",
        "episodes", {});
}

TEST(train, two_seeded_trainings_give_identical_models) {
    temp_dir dir;
    const auto file = dqn_training(dir, 3);
    for (const char* out : {"a", "b"}) {
        const auto r =
            run_maf({"train", file.string(), "--out", (dir.path() / out).string(), "--threads", "2"}, {}, 300s);
        ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    EXPECT_EQ(figures_of(dir.path() / "a" / "train.csv"), figures_of(dir.path() / "b" / "train.csv"));
    const auto a = learning::q_model::load(dir.path() / "a" / "model.pt", {});
    const auto b = learning::q_model::load(dir.path() / "b" / "model.pt", {});
    std::vector<float> x(9 * 64);
    for (std::size_t i = 0; i < x.size(); ++i) {
        x[i] = static_cast<float>(std::sin(static_cast<double>(i)));
    }
    EXPECT_EQ(a.q_values(x, 64), b.q_values(x, 64));
    const auto untrained = learning::q_model::create(json::object(), {}, 3);
    EXPECT_NE(a.q_values(x, 64), untrained.q_values(x, 64)) << "the training changed the network";
}

TEST(train, a_diverging_training_stops_with_an_error_instead_of_writing_nan_weights) {
    temp_dir dir;
    json training = json::parse(read_file(dqn_training(dir, 2)));
    training["dqn"]["learning_rate"] = 1e12;
    const auto file = dir.write_json("diverge.json", training);
    const auto r =
        run_maf({"train", file.string(), "--out", (dir.path() / "out").string(), "--threads", "2"}, {}, 300s);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("the training loss is"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("try a lower learning_rate"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "out" / "model.pt")) << "no model of NaN weights";
}

TEST(train, a_model_that_does_not_fit_on_the_disk_is_an_error_and_leaves_no_torn_file) {
    temp_dir dir;
    const auto file = dqn_training(dir, 2);
    const auto out = dir.path() / "out";
    // Files of at most 8 KiB, with SIGXFSZ ignored: writes past that fail as on a full disk.
    const auto r = run_command({"bash", "-c", "trap '' XFSZ; ulimit -f 8; exec \"$0\" \"$@\"", maf_binary().string(),
                                "train", file.string(), "--out", out.string()},
                               {}, 120s);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("cannot write the model " + (out / "initial.pt").string()), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out / "initial.pt"));
    EXPECT_FALSE(std::filesystem::exists(out / "initial.pt.partial"));
}

TEST(train, imitation_of_recorded_hill_climbing_agrees_with_it_on_held_out_fields) {
    temp_dir dir;
    json config = json::parse(read_file(experiment_file("circle_around_center_fields.json")));
    config["run"]["duration"] = 40;
    const auto train_run = dir.write_json("record.json", config);
    // Held out: the same experiment from other starting points.
    const double shift[][2] = {{0.2, -0.1}, {-0.15, 0.2}, {0.1, 0.15}, {-0.2, -0.2}, {0.25, 0.05}};
    for (std::size_t i = 0; i < config["agents"].size(); ++i) {
        auto& p = config["agents"][i]["params"]["config"]["initial_position"];
        p["x"] = p["x"].get<double>() + shift[i][0];
        p["y"] = p["y"].get<double>() + shift[i][1];
    }
    const auto held_run = dir.write_json("held.json", config);
    for (const auto& [file, out] : {std::pair{train_run, "recorded"}, std::pair{held_run, "held"}}) {
        const auto r = run_maf({"run", file.string(), "--out", (dir.path() / out).string()}, {}, 120s);
        ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    const auto training = dir.write_json(
        "imitate.json", {{"method", "imitation"},
                         {"input", "field"},
                         {"seed", 1},
                         {"imitation", {{"runs", {"recorded"}}, {"holdout_runs", {"held"}}, {"epochs", 4}}}});
    const auto r =
        run_maf({"train", training.string(), "--out", (dir.path() / "out").string(), "--threads", "2"}, {}, 300s);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto summary = json::parse(r.out);
    EXPECT_GT(summary["held_out"].get<int>(), 500);
    EXPECT_GE(summary["best_holdout_agreement"].get<double>(), 0.9) << r.err;
    EXPECT_TRUE(summary["finished"].get<bool>());

    // SIGTERM ends a long imitation after the epoch under way, with its models, curve and summary.
    json longer = json::parse(read_file(training));
    longer["imitation"]["epochs"] = 10000;
    const auto out = dir.path() / "stopped";
    child_process p({maf_binary().string(), "train", dir.write_json("longer.json", longer).string(), "--out",
                     out.string(), "--threads", "2"});
    expect_a_signal_keeps_the_training(p, SIGTERM, out, "epoch,loss,train_agreement,holdout_agreement,elapsed_s",
                                       "epochs", {learning::input_spec::kind::field});
}

/// A run of one agent's recorded fields: `frames` 84 x 84 frames and an index of `actions`, one row each.
std::filesystem::path write_field_run(const std::filesystem::path& dir, std::size_t frames,
                                      const std::vector<std::string>& actions) {
    std::filesystem::create_directories(dir / "fields");
    std::ofstream(dir / "positions.csv") << "time_s,agent_id,x,y,z,action\n0.000,A,0,0,0.5,STOP\n";
    npy_writer npy(dir / "fields" / "A.npy", {84, 84});
    for (std::size_t k = 0; k < frames; ++k) {
        npy.append(std::vector<float>(84 * 84, static_cast<float>(k)));
    }
    std::ofstream index(dir / "fields" / "A.csv");
    index << "frame,time_s,action\n";
    for (std::size_t k = 0; k < actions.size(); ++k) {
        index << k << ',' << 0.1 * static_cast<double>(k) << ',' << actions[k] << '\n';
    }
    return dir;
}

TEST(train, an_out_folder_that_holds_files_is_refused_before_training) {
    temp_dir dir;
    const auto out = dir.path() / "out";
    std::filesystem::create_directories(out);
    std::ofstream(out / "notes.txt") << "mine\n";
    const auto r = run_maf({"train", dqn_training(dir, 1).string(), "--out", out.string()}, {}, 60s);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("--out: " + out.string() + " already holds files"), std::string::npos) << r.err;
    EXPECT_EQ(read_file(out / "notes.txt"), "mine\n");
    EXPECT_FALSE(std::filesystem::exists(out / "train.csv"));
}

TEST(train, a_second_eval_with_the_default_folder_keeps_the_first) {
    temp_dir dir;
    const auto model = test_data() / "models" / "pytorch_pooled.pt";
    for (int i = 0; i < 2; ++i) {
        const auto r =
            run_maf({"eval", model.string(), experiment_file("circle_around_center.json").string(), "--duration", "2"},
                    dir.path(), 120s);
        ASSERT_EQ(r.exit_code, 0) << "eval " << i + 1 << ": " << r.err;
    }
    std::size_t runs = 0;
    for (const auto& entry :
         std::filesystem::directory_iterator(dir.path() / "runs" / "eval" / "circle_around_center")) {
        EXPECT_TRUE(std::filesystem::exists(entry.path() / "dqn" / "positions.csv")) << entry.path();
        ++runs;
    }
    EXPECT_EQ(runs, 2U);
}

TEST(train, mistakes_in_what_training_reads_are_config_errors_naming_the_file) {
    temp_dir dir;
    const auto imitate = [&](const std::filesystem::path& run) {
        return run_maf({"train",
                        dir.write_json("imitate.json", {{"method", "imitation"},
                                                        {"input", "field"},
                                                        {"imitation", {{"runs", {run.string()}}, {"epochs", 1}}}})
                            .string(),
                        "--out", (dir.path() / "out" / run.filename()).string()});
    };
    // An action that is no action was taken as no label; fields past the index were dropped without a word.
    auto r = imitate(write_field_run(dir.path() / "label", 3, {"STOP", "SIDEWAYS", "FRONT"}));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("A.csv line 3: unknown action \"SIDEWAYS\""), std::string::npos) << r.err;
    r = imitate(write_field_run(dir.path() / "short", 4, {"STOP", "FRONT"}));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("A.npy holds 4 fields and its index"), std::string::npos) << r.err;
    // A missing or unusable model to start from was exit 1, where a DQNController's is a config error.
    json dqn = json::parse(read_file(source_dir() / "experiments" / "training" / "circle_around_center_dqn.json"));
    dqn["experiment"] = experiment_file("circle_around_center.json").string();
    for (const auto& init : {dir.path() / "nowhere.pt", test_data() / "models" / "wrong_output.pt"}) {
        dqn["dqn"]["init"] = init.string();
        r = run_maf({"train", dir.write_json("dqn.json", dqn).string(), "--out",
                     (dir.path() / "dqn" / init.filename()).string()});
        EXPECT_EQ(r.exit_code, 2) << r.err;
        EXPECT_NE(r.err.find("dqn.init"), std::string::npos) << r.err;
    }
}

json dqn_experiment(const std::filesystem::path& model, const std::string& input) {
    json config = json::parse(read_file(experiment_file("circle_around_center.json")));
    for (auto& a : config["agents"]) {
        a["params"]["controller"] = {{"class_name", "DQNController"},
                                     {"params", {{"config", {{"model", model.string()}, {"input", input}}}}}};
    }
    config["run"]["clock"] = "virtual";
    config["run"]["duration"] = 5;
    return config;
}

TEST(dqn_controller, validate_refuses_a_model_of_the_wrong_shape_and_names_a_missing_file) {
    temp_dir dir;
    const auto wrong =
        dir.write_json("wrong.json", dqn_experiment(test_data() / "models" / "wrong_output.pt", "pooled"));
    auto r = run_maf({"validate", wrong.string()});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("agents[0].params.controller.params.config.model"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("[2, 9]"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("[2, 4]"), std::string::npos) << r.err;
    const auto as_field =
        dir.write_json("as_field.json", dqn_experiment(test_data() / "models" / "pytorch_pooled.pt", "field"));
    r = run_maf({"validate", as_field.string()});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("[2, 1, 84, 84]"), std::string::npos) << r.err;
    const auto missing = dir.write_json("missing.json", dqn_experiment(dir.path() / "nowhere.pt", "pooled"));
    r = run_maf({"validate", missing.string()});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find((dir.path() / "nowhere.pt").string() + " does not exist"), std::string::npos) << r.err;
}

TEST(dqn_controller, a_model_whose_output_depends_on_the_batch_fails_the_run_with_a_message) {
    temp_dir dir;
    // Right for the load check's batch of two; circle_around_center's five drones make a batch of five.
    const auto file =
        dir.write_json("batch.json", dqn_experiment(test_data() / "models" / "batch_of_two.pt", "pooled"));
    const auto r = run_maf({"run", file.string(), "--out", (dir.path() / "run").string()});
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("the model's forward"), std::string::npos) << r.err;  // fails, or maps to [2, 9]
}

TEST(dqn_controller, flies_a_model_made_in_pytorch) {
    temp_dir dir;
    for (const auto& [model, input] :
         {std::pair{"pytorch_pooled.pt", "pooled"}, std::pair{"pytorch_field.pt", "field"}}) {
        const auto file =
            dir.write_json(std::string(input) + ".json", dqn_experiment(test_data() / "models" / model, input));
        const auto out = dir.path() / input;
        const auto r = run_maf({"run", file.string(), "--out", out.string()}, {}, 120s);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto rows = csv_rows(out / "positions.csv", "time_s,agent_id,x,y,z,action");
        EXPECT_GE(rows.size(), 5U * 45);
        std::set<std::string> actions;
        for (const auto& row : rows) {
            actions.insert(row[5]);
        }
        EXPECT_GE(actions.size(), 1U);
    }
}

bool python_has_torch() {
    return std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;
}

TEST(dqn_controller, pytorch_loads_a_maf_trained_model_and_computes_the_same_q_values) {
    if (!python_has_torch()) {
        GTEST_SKIP() << "Debian's python3-torch is not installed (optional)";
    }
    temp_dir dir;
    const auto model = learning::q_model::create(json::object(), {}, 11);
    model.save(dir.path() / "maf.pt");
    std::vector<float> x(9 * 4);
    for (std::size_t i = 0; i < x.size(); ++i) {
        x[i] = static_cast<float>(std::cos(static_cast<double>(i)));
    }
    std::ofstream(dir.path() / "check.py")
        << "import json, sys, torch\n"
           "m = torch.jit.load(sys.argv[1])\n"
           "x = torch.tensor(json.loads(sys.argv[2]), dtype=torch.float32).reshape(4, 9)\n"
           "print(json.dumps(m(x).flatten().tolist()))\n";
    const std::string cmd = "/usr/bin/python3 " + (dir.path() / "check.py").string() + " " +
                            (dir.path() / "maf.pt").string() + " '" + json(x).dump() + "' > " +
                            (dir.path() / "q.json").string();
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    const auto from_pytorch = json::parse(read_file(dir.path() / "q.json")).get<std::vector<float>>();
    const auto from_maf = model.q_values(x, 4);
    ASSERT_EQ(from_pytorch.size(), from_maf.size());
    for (std::size_t i = 0; i < from_maf.size(); ++i) {
        EXPECT_NEAR(from_pytorch[i], from_maf[i], 1e-5);
    }
}

}  // namespace
}  // namespace maf::test
