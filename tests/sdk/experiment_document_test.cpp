// The typed editor of experiment documents: what each edit changes, and what it leaves for the loader to report.

#include "maf/experiment_document.hpp"

#include <gtest/gtest.h>

namespace maf {
namespace {

using json = nlohmann::json;

json two_drones() {
    return json::parse(R"({
      "run": {"name": "t", "out": "somewhere"},
      "communicators": [{"class_name": "RedisCommunicator"}],
      "agents": [
        {"class_name": "VirtualDrone2D", "worker": "Process", "processes": 2, "hosts": "*",
         "params": {"config": {"agent_id": "a"}, "controller": {"class_name": "HillClimbingController"},
                    "communicator": {"class_name": "RedisCommunicator"}}},
        {"class_name": "HelloWorldAgent", "params": {"config": {"agent_id": "b"}}}],
      "log_handlers": [{"class_name": "PositionLogger"}]})");
}

TEST(experiment_document, sets_the_run_settings) {
    const json doc = experiment_document(two_drones())
                         .set_clock("virtual")
                         .set_duration(12.5)
                         .set_seed(7)
                         .set_threads(3)
                         .clear_out()
                         .take();
    EXPECT_EQ(doc["run"], json::parse(R"({"name": "t", "clock": "virtual", "duration": 12.5, "seed": 7,
                                          "threads": 3})"));
    EXPECT_EQ(experiment_document(json::object()).set_out("runs/x").take()["run"]["out"], "runs/x");
}

TEST(experiment_document, leaves_what_is_not_an_experiment_for_the_loader_to_report) {
    EXPECT_EQ(experiment_document(json::array({1})).set_clock("virtual").run_as_threads().take(), json::array({1}));
    json doc = two_drones();
    doc["run"] = "fast";
    doc["agents"] = 3;
    const json edited = experiment_document(doc).set_seed(1).scale_agents(0, 10).replace_controllers({}).take();
    EXPECT_EQ(edited, doc);
}

TEST(experiment_document, one_communicator_for_every_component_all_in_threads) {
    const json doc = experiment_document(two_drones())
                         .use_only_communicator({{"class_name", "MemoryCommunicator"}})
                         .run_as_threads()
                         .take();
    EXPECT_EQ(doc["communicators"], json::parse(R"([{"class_name": "MemoryCommunicator"}])"));
    const json& drone = doc["agents"][0];
    EXPECT_FALSE(drone["params"].contains("communicator"));
    EXPECT_EQ(drone["worker"], "Thread");
    EXPECT_FALSE(drone.contains("processes"));
    EXPECT_FALSE(drone.contains("hosts"));
    EXPECT_EQ(doc["log_handlers"][0]["worker"], "Thread");
}

TEST(experiment_document, adds_a_log_handler_unless_one_of_its_class_is_there) {
    experiment_document edit(two_drones());
    edit.add_log_handler({{"class_name", "WebViewer"}, {"params", {{"config", {{"port", 9000}}}}}});
    edit.add_log_handler({{"class_name", "WebViewer"}, {"params", {{"config", {{"port", 9001}}}}}});
    edit.add_log_handler({{"class_name", "PositionLogger"}});
    const json doc = edit.take();
    ASSERT_EQ(doc["log_handlers"].size(), 2U);
    EXPECT_EQ(doc["log_handlers"][1]["params"]["config"]["port"], 9000);
    EXPECT_EQ(experiment_document(json::object()).add_log_handler({{"class_name", "X"}}).take()["log_handlers"],
              json::parse(R"([{"class_name": "X"}])"));
    EXPECT_FALSE(experiment_document(two_drones()).drop_log_handlers().take().contains("log_handlers"));
}

TEST(experiment_document, replaces_the_controllers_of_the_agents_that_have_one) {
    const json dqn = {{"class_name", "DQNController"}, {"params", {{"config", {{"model", "m.pt"}}}}}};
    const json doc = experiment_document(two_drones()).replace_controllers(dqn).take();
    EXPECT_EQ(doc["agents"][0]["params"]["controller"], dqn);
    EXPECT_FALSE(doc["agents"][1]["params"].contains("controller"));
}

TEST(experiment_document, scales_a_swarm_in_threads_shards_or_a_process_each) {
    json doc = experiment_document(two_drones()).scale_agents(1, 50).take();
    EXPECT_EQ(doc["agents"][1]["count"], 50);
    EXPECT_FALSE(doc["agents"][1].contains("worker"));
    doc = experiment_document(doc).scale_agents(1, 60, true, 4).take();
    EXPECT_EQ(doc["agents"][1]["worker"], "Process");
    EXPECT_EQ(doc["agents"][1]["processes"], 4);
    doc = experiment_document(doc).scale_agents(1, 60, true).take();
    EXPECT_FALSE(doc["agents"][1].contains("processes")) << "a process per drone";
    EXPECT_EQ(experiment_document(doc).scale_agents(5, 1).take(), doc) << "no such entry: nothing changes";
}

}  // namespace
}  // namespace maf
