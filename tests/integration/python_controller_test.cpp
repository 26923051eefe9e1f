// PythonController in the maf command: the embedded interpreter, modules beside the experiment, and the
// errors a user sees (the Python package's own tests are in tests/python).

#include <gtest/gtest.h>

#include <fstream>

#include "support.hpp"

namespace maf::test {
namespace {

constexpr const char* policies = R"py(import numpy as np

class Square:
    def __init__(self, side=5):
        self.order, self.k, self.side, self.steps = ["FRONT", "LEFT", "BACK", "RIGHT"], 0, side, 0
    def predict(self, observation):
        if self.steps and self.steps % self.side == 0:
            self.k = (self.k + 1) % 4
        self.steps += 1
        return self.order[self.k]

class Greedy:
    def predict(self, observation):
        return np.argmax(observation.pooled)

class Failing:
    def predict(self, observation):
        raise ValueError("this policy cannot decide")

class ReturnsArray:
    def predict(self, observation):
        return np.array([1, 2])

class BadIndex:
    def __index__(self):
        raise RuntimeError("no index here")
    def __repr__(self):
        return "BadIndex()"

class ReturnsBadIndex:
    def predict(self, observation):
        return BadIndex()

class ReturnsHuge:
    def predict(self, observation):
        return 2**100

class Sleeps:
    def __init__(self):
        self.steps = 0
    def predict(self, observation):
        import time
        self.steps += 1
        if self.steps > 20:
            time.sleep(100000)
        return "STOP"
)py";

/// circle_around_center with drone A flown by policies.`cls` (config `extra`), in `dir` beside policies.py.
std::filesystem::path experiment(const temp_dir& dir, const std::string& cls, json extra = json::object()) {
    std::ofstream(dir.path() / "policies.py") << policies;
    json doc = json::parse(read_file(source_dir() / "experiments" / "circle_around_center.json"));
    extra["module"] = "policies";
    extra["class"] = cls;
    doc["agents"][0]["params"]["controller"] = {{"class_name", "PythonController"}, {"params", {{"config", extra}}}};
    return dir.write_json(cls + ".json", doc);
}

std::vector<std::string> actions_of(const std::filesystem::path& run, const std::string& agent) {
    std::vector<std::string> out;
    for (const auto& row : csv_rows(run / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        if (row[1] == agent) {
            out.push_back(row[5]);
        }
    }
    return out;
}

TEST(python_controller, flies_a_drone_from_a_module_beside_the_experiment) {
    const temp_dir dir;
    const auto file = experiment(dir, "Square", {{"side", 3}});
    // from another folder: the module is found beside the experiment, not in the working directory
    const auto r = run_maf({"run", file.string(), "--clock", "virtual", "--duration", "2", "--out",
                            (dir.path() / "run").string(), "--threads", "2"},
                           "/");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto a = actions_of(dir.path() / "run", "A");
    ASSERT_GE(a.size(), 7U);
    EXPECT_EQ(std::vector<std::string>(a.begin(), a.begin() + 7),
              (std::vector<std::string>{"FRONT", "FRONT", "FRONT", "LEFT", "LEFT", "LEFT", "BACK"}));
    EXPECT_GT(actions_of(dir.path() / "run", "B").size(), 10U) << "the C++ drones fly beside it";
}

TEST(python_controller, numpy_indices_are_actions) {
    const temp_dir dir;
    const auto r = run_maf({"run", experiment(dir, "Greedy").string(), "--clock", "virtual", "--duration", "1", "--out",
                            (dir.path() / "run").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(actions_of(dir.path() / "run", "A").front(), "BACK_RIGHT") << "argmax of a flat field: index 0";
}

TEST(python_controller, an_exception_fails_the_run_with_its_traceback) {
    const temp_dir dir;
    const auto r = run_maf({"run", experiment(dir, "Failing").string(), "--clock", "virtual", "--duration", "1",
                            "--out", (dir.path() / "run").string()});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("policies.Failing.predict raised"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("Traceback (most recent call last)"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("ValueError: this policy cannot decide"), std::string::npos) << r.err;
}

TEST(python_controller, a_return_that_is_no_action_fails_the_run_naming_the_controller_and_the_value) {
    const temp_dir dir;
    for (const auto& [cls, said] : std::vector<std::pair<std::string, std::string>>{
             {"ReturnsArray", "returned array([1, 2])"},
             {"ReturnsBadIndex", "returned BadIndex(), whose __index__ raised"},
             {"ReturnsHuge", "returned 1267650600228229401496703205376: an action index is 0 to 8"}}) {
        const auto r = run_maf({"run", experiment(dir, cls).string(), "--clock", "virtual", "--duration", "1", "--out",
                                (dir.path() / cls).string()});
        EXPECT_EQ(r.exit_code, 1) << cls << ": " << r.err;
        EXPECT_NE(r.err.find("policies." + cls + ".predict " + said), std::string::npos) << r.err;
    }
}

TEST(python_controller, one_that_sleeps_for_ever_ends_the_run_after_its_duration_and_the_grace_period) {
    const temp_dir dir;
    json doc = json::parse(read_file(experiment(dir, "Sleeps")));
    doc["run"]["grace_s"] = 1;
    const auto started = std::chrono::steady_clock::now();
    const auto r = run_maf(
        {"run", dir.write_json("sleeps.json", doc).string(), "--duration", "4", "--out", (dir.path() / "r").string()},
        {}, std::chrono::seconds(60));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(20));
    EXPECT_NE(r.err.find("agents[0] (VirtualDrone2D \"A\") failed: its step has not returned 1 s (run.grace_s) after "
                         "the stop (duration reached)"),
              std::string::npos)
        << r.err;
    const auto summary = json::parse(read_file(dir.path() / "r" / "summary.json"));
    EXPECT_TRUE(summary["finished"].get<bool>());
    EXPECT_TRUE(summary["failed"].get<bool>());
}

TEST(python_controller, missing_modules_classes_and_arguments_are_config_errors) {
    const temp_dir dir;
    const auto missing_class = run_maf({"validate", experiment(dir, "Spiral").string()});
    EXPECT_EQ(missing_class.exit_code, 2);
    EXPECT_NE(missing_class.err.find("agents[0].params.controller.params.config.class"), std::string::npos);
    EXPECT_NE(missing_class.err.find("has no class \"Spiral\""), std::string::npos) << missing_class.err;
    const auto bad_argument = run_maf({"validate", experiment(dir, "Square", {{"sides", 3}}).string()});
    EXPECT_EQ(bad_argument.exit_code, 2);
    EXPECT_NE(bad_argument.err.find("unexpected keyword argument 'sides'"), std::string::npos) << bad_argument.err;
    json doc = json::parse(read_file(experiment(dir, "Square")));
    doc["agents"][0]["params"]["controller"]["params"]["config"]["module"] = "no_such_module";
    const auto missing_module = run_maf({"validate", dir.write_json("missing.json", doc).string()});
    EXPECT_EQ(missing_module.exit_code, 2);
    EXPECT_NE(missing_module.err.find("No module named 'no_such_module'"), std::string::npos) << missing_module.err;
}

}  // namespace
}  // namespace maf::test
