#include "maf/registry.hpp"

#include <gtest/gtest.h>

#include "builtins.hpp"
#include "runtime/experiment.hpp"
#include "support.hpp"

namespace maf {
namespace {

std::string load_error(registry& reg, const std::filesystem::path& lib) {
    try {
        reg.load_plugin(lib);
    } catch (const std::runtime_error& e) {
        return e.what();
    }
    return "";
}

TEST(registry, builtins_are_registered_explicitly_with_descriptions) {
    registry reg;
    EXPECT_TRUE(reg.all().empty());
    register_builtins(reg);
    const auto all = reg.all();
    for (const auto* name : {"HelloWorldAgent", "HelloWorldEnvironment", "HelloWorldLogger", "HelloWorldController",
                             "MemoryCommunicator", "RedisCommunicator"}) {
        const bool found = std::any_of(all.begin(), all.end(), [&](auto* r) { return r->name == name; });
        EXPECT_TRUE(found) << name;
    }
    for (const auto* r : all) {
        EXPECT_FALSE(r->description.empty()) << r->name;
        EXPECT_EQ(r->origin, "built-in");
    }
    EXPECT_NE(reg.find(kind::agent, "HelloWorldAgent"), nullptr);
    EXPECT_EQ(reg.find(kind::controller, "HelloWorldAgent"), nullptr);
    EXPECT_EQ(reg.names(kind::communicator), (std::vector<std::string>{"MemoryCommunicator", "RedisCommunicator"}));
}

TEST(registry, a_taken_name_is_an_error) {
    registry reg;
    register_builtins(reg);
    try {
        reg.add(kind::agent, "HelloWorldAgent", "again", component_factory{});
        FAIL() << "no error";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("already registered"), std::string::npos);
    }
}

TEST(registry, two_registries_are_independent) {
    registry a;
    registry b;
    register_builtins(a);
    a.load_plugin(test::example_plugin());
    EXPECT_NE(a.find(kind::agent, "CounterAgent"), nullptr);
    EXPECT_EQ(b.find(kind::agent, "CounterAgent"), nullptr);
    register_builtins(b);  // no clash with a's registrations
    EXPECT_EQ(b.find(kind::agent, "CounterAgent"), nullptr);
}

TEST(plugins, load_registers_the_plugin_classes_with_their_origin) {
    registry reg;
    reg.load_plugin(test::example_plugin());
    const auto* agent = reg.find(kind::agent, "CounterAgent");
    ASSERT_NE(agent, nullptr);
    EXPECT_EQ(agent->origin, test::example_plugin().string());
    EXPECT_NE(reg.find(kind::controller, "CounterController"), nullptr);
}

TEST(plugins, missing_library_is_a_clear_error) {
    registry reg;
    const auto what = load_error(reg, "/nonexistent/libnothing.so");
    EXPECT_NE(what.find("/nonexistent/libnothing.so does not exist"), std::string::npos) << what;
}

TEST(plugins, library_without_entry_point_is_a_clear_error) {
    registry reg;
    const auto what = load_error(reg, MAF_TEST_NOT_A_PLUGIN);
    EXPECT_NE(what.find("is not a maf plugin"), std::string::npos) << what;
    EXPECT_NE(what.find("MAF_PLUGIN"), std::string::npos) << what;
    EXPECT_TRUE(reg.all().empty());
}

TEST(plugins, duplicate_class_names_are_a_clear_error_and_leave_no_half_registration) {
    registry reg;
    reg.load_plugin(test::example_plugin());
    const auto before = reg.all().size();
    const auto what = load_error(reg, test::example_plugin());
    EXPECT_NE(what.find("\"CounterAgent\""), std::string::npos) << what;
    EXPECT_NE(what.find("already registered"), std::string::npos) << what;
    EXPECT_EQ(reg.all().size(), before);
}

TEST(plugins, an_experiment_names_plugin_classes) {
    registry reg;
    register_builtins(reg);
    const json doc = {
        {"plugins", json::array({test::example_plugin().string()})},
        {"agents",
         json::array({{{"class_name", "CounterAgent"},
                       {"params",
                        {{"config", {{"agent_id", "c"}}},
                         {"controller",
                          {{"class_name", "CounterController"}, {"params", {{"config", {{"increment", 2}}}}}}}}}}})}};
    const auto ex = load_experiment(doc, "p.json", {}, reg);
    ASSERT_EQ(ex.plugins.size(), 1U);
    EXPECT_EQ(ex.components[0].class_name, "CounterAgent");
}

TEST(plugins, an_experiment_with_a_bad_plugin_names_its_path) {
    registry reg;
    register_builtins(reg);
    const json doc = {{"plugins", json::array({"libmissing.so"})},
                      {"log_handlers", json::array({{{"class_name", "HelloWorldLogger"}}})}};
    try {
        static_cast<void>(load_experiment(doc, "/tmp/p.json", {}, reg));
        FAIL() << "no error";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "plugins[0]");
        EXPECT_NE(std::string(e.what()).find("/tmp/libmissing.so does not exist"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace maf
