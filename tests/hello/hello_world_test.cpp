#include "hello/hello_world.hpp"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include "builtins.hpp"
#include "comm/memory_communicator.hpp"
#include "runtime/experiment.hpp"
#include "support.hpp"

namespace maf::hello_world {
namespace {

class hello_world_test : public ::testing::Test {
protected:
    hello_world_test() : comm(config, {}) { register_builtins(reg); }

    std::unique_ptr<component> build(kind what, const std::string& cls, json cfg, std::string controller = "") {
        component_spec spec;
        spec.what = what;
        spec.path = "x[0]";
        spec.class_name = cls;
        spec.config = std::move(cfg);
        spec.controller_class = std::move(controller);
        spec.controller_config = json::object();
        return build_component(spec, reg, shared, 0);
    }

    context make_context(const std::string& id) {
        return context(comm, dir.path(), spdlog::default_logger(), {id, id, "hello_world", {}, 0}, services,
                       [](std::string_view) {});
    }

    registry reg;
    shared_values shared;
    json empty = json::object();
    config_reader config{empty, ""};
    memory_communicator comm;
    run_services services;
    test::temp_dir dir;
};

TEST_F(hello_world_test, controller_counts_its_hellos) {
    config_reader r(empty, "");
    controller c(r);
    EXPECT_EQ(c.predict({}), "[HelloWorldController says hello 1]");
    EXPECT_EQ(c.predict({}), "[HelloWorldController says hello 2]");
}

TEST_F(hello_world_test, the_paper_message_comes_out_of_agent_and_environment) {
    auto a = build(kind::agent, "HelloWorldAgent", {{"agent_id", "A"}}, "HelloWorldController");
    auto e = build(kind::environment, "HelloWorldEnvironment", json::object());
    auto actx = make_context("A");
    auto ectx = make_context("environments[0]");

    e->step(ectx, {});
    EXPECT_EQ(comm.read<state>(environments_channel, "environments[0]")->message,
              "[HelloWorldEnvironment says hello 1]");
    a->step(actx, {});
    const auto agent_state = comm.read<state>(agents_channel, "A");
    EXPECT_EQ(agent_state->message, "[[HelloWorldController says hello 1] | [HelloWorldAgent says hello 1]]");
    EXPECT_EQ(agent_state->counter, 1);
    e->step(ectx, {});
    EXPECT_EQ(comm.read<state>(environments_channel, "environments[0]")->message,
              "[[HelloWorldController says hello 1] | [HelloWorldAgent says hello 1]] | "
              "[HelloWorldEnvironment says hello 2]");
}

TEST_F(hello_world_test, environment_joins_every_agent) {
    comm.publish(agents_channel, "A", state{1, "[a]"});
    comm.publish(agents_channel, "B", state{1, "[b]"});
    auto e = build(kind::environment, "HelloWorldEnvironment", json::object());
    auto ctx = make_context("env");
    e->step(ctx, {});
    EXPECT_EQ(comm.read<state>(environments_channel, "env")->message,
              "[a] | [b] | [HelloWorldEnvironment says hello 1]");
}

TEST_F(hello_world_test, logger_records_each_message_as_csv) {
    comm.publish(environments_channel, "environments[0]", state{2, "[x, with comma] | [y]"});
    auto l = build(kind::log_handler, "HelloWorldLogger", {{"experiment_dir", "hello_world"}});
    auto ctx = make_context("log_handlers[0]");
    l->init(ctx);
    l->step(ctx, tick{std::chrono::milliseconds(1500), 0});
    l->shutdown(ctx);
    EXPECT_EQ(test::read_file(dir.path() / "hello_world.csv"),
              "time_s,environment,message\n1.500,environments[0],\"[x, with comma] | [y]\"\n");
}

TEST_F(hello_world_test, agent_refuses_a_controller_of_another_kind) {
    // A controller that decides something else than a hello message.
    class other final : public controller_of<int, int> {
    public:
        explicit other(config_reader&) {}
        int predict(const int& x) override { return x; }
    };
    reg.add<other>("OtherController", "test");
    try {
        static_cast<void>(build(kind::agent, "HelloWorldAgent", {{"agent_id", "A"}}, "OtherController"));
        FAIL() << "no error";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "x[0].params.controller.class_name");
        EXPECT_NE(std::string(e.what()).find("OtherController cannot drive this agent"), std::string::npos);
    }
}

}  // namespace
}  // namespace maf::hello_world
