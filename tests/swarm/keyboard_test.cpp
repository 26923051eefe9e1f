#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include <spdlog/spdlog.h>

#include "comm/memory_communicator.hpp"
#include "swarm/keyboard.hpp"

namespace maf::swarm {
namespace {

struct keyboard_fixture : ::testing::Test {
    json empty = json::object();
    config_reader comm_config{empty, ""};
    memory_communicator comm{comm_config, communicator_options{"", nullptr}};
    run_services services;
    context ctx{comm,
                std::filesystem::temp_directory_path(),
                spdlog::default_logger(),
                {"X", "X", "test", {}, 0},
                services,
                [](std::string_view) {}};

    std::unique_ptr<keyboard> make(json config) {
        config_reader r(config, "agents[0].params.controller.params.config");
        auto k = std::make_unique<keyboard>(r);
        k->init(ctx);
        return k;
    }
};

TEST_F(keyboard_fixture, announces_its_agent_and_starts_stopped) {
    auto k = make({{"agent_id", "X"}, {"hold_to_move", true}});
    const auto binding = comm.read<keyboard_binding>(keyboard_channel, "X");
    ASSERT_NE(binding, nullptr);
    EXPECT_TRUE(binding->hold_to_move);
    EXPECT_EQ(k->predict({}).in(swarm::planar_table), swarm::index_of(swarm::action::stop));
}

TEST_F(keyboard_fixture, the_latest_command_sticks_and_garbage_changes_nothing) {
    auto k = make({{"agent_id", "X"}});
    comm.publish(keys_channel, "X", keyboard_command{"FRONT_LEFT", 1});
    EXPECT_EQ(k->predict({}).in(swarm::planar_table), swarm::index_of(swarm::action::front_left));
    EXPECT_EQ(k->predict({}).in(swarm::planar_table), swarm::index_of(swarm::action::front_left))
        << "sticks until the next command";
    comm.publish(keys_channel, "Y", keyboard_command{"BACK", 2});
    EXPECT_EQ(k->predict({}).in(swarm::planar_table), swarm::index_of(swarm::action::front_left))
        << "another agent's keys";
    comm.publish(keys_channel, "X", keyboard_command{"SIDEWAYS", 3});
    EXPECT_EQ(k->predict({}).in(swarm::planar_table), swarm::index_of(swarm::action::front_left))
        << "an unknown action";
    comm.publish(keys_channel, "X", keyboard_command{"STOP", 4});
    EXPECT_EQ(k->predict({}).in(swarm::planar_table), swarm::index_of(swarm::action::stop));
}

TEST_F(keyboard_fixture, a_3d_drone_takes_the_3d_tables_names) {
    auto k = make({{"agent_id", "X"}});
    drone_observation o;
    o.actions = &spatial_table;
    EXPECT_EQ(k->predict(o).in(spatial_table), spatial_table.stop()) << "STOP before any key";
    comm.publish(keys_channel, "X", keyboard_command{"UP_FRONT", 1});
    EXPECT_EQ(spatial_table[k->predict(o).in(spatial_table)].name, "UP_FRONT");
    comm.publish(keys_channel, "X", keyboard_command{"DOWN", 2});
    EXPECT_EQ(spatial_table[k->predict(o).in(spatial_table)].name, "DOWN");
}

TEST(keyboard, needs_the_agent_it_drives) {
    json config = json::object();
    config_reader r(config, "agents[4].params.controller.params.config");
    try {
        keyboard k(r);
        FAIL() << "accepted a config without agent_id";
    } catch (const config_error& e) {
        EXPECT_NE(std::string(e.what()).find("agents[4].params.controller.params.config.agent_id"), std::string::npos)
            << e.what();
    }
}

}  // namespace
}  // namespace maf::swarm
