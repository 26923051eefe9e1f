// Five CFDrone2D (and CFDrone3D) agents flying five virtual Crazyflies over UDP: take-off, flight without collisions
// and landing on SIGINT, also with packet loss and latency; a drone without its deck; a controller that dies
// mid-flight; a dropped link. Judged by the virtual Crazyflies' true states (crazyflie_sim.csv).

#include <gtest/gtest.h>

#include <array>

#include <signal.h>

#include <algorithm>
#include <map>

#include <fmt/format.h>
#include <httplib.h>

#include "support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

struct sim_row {
    double t;
    double z;
    bool flying;
    bool locked;
};

/// The header of crazyflie_sim_links.csv: each virtual drone's view of its link.
constexpr const char* sim_links_header =
    "uri,flying_s,setpoints_per_s,setpoint_age_p50_ms,setpoint_age_p99_ms,log_packets,broadcasts";

/// Each drone's rows of crazyflie_sim.csv, in time order.
std::map<std::string, std::vector<sim_row>> sim_rows(const std::filesystem::path& file) {
    std::map<std::string, std::vector<sim_row>> out;
    for (const auto& f : csv_rows(file, "time_s,uri,x,y,z,yaw,flying,locked")) {
        out[f[1]].push_back({std::stod(f[0]), std::stod(f[4]), f[6] == "1", f[7] == "1"});
    }
    return out;
}

/// experiments/circle_around_center_cf.json on free ports, with a short Kalman settle, changed by `edit`.
std::filesystem::path experiment(const temp_dir& dir, const std::function<void(json&)>& edit = {}) {
    json config = json::parse(read_file(source_dir() / "experiments" / "circle_around_center_cf.json"));
    int port = free_port();
    while (port + 5 > 65535 || port < 1024) {
        port = free_port();
    }
    auto& sims = config["environments"][1]["params"]["config"];
    sims["port"] = port;
    for (std::size_t i = 0; i < config["agents"].size(); ++i) {
        auto& c = config["agents"][i]["params"]["config"];
        c["agent_id"] = "udp://127.0.0.1:" + std::to_string(port + static_cast<int>(i));
        c["kalman_settle_s"] = 0.2;
    }
    config["log_handlers"][1]["params"]["config"]["agent_id"] = config["agents"][4]["params"]["config"]["agent_id"];
    if (edit) {
        edit(config);
    }
    return dir.write_json("cf.json", config);
}

/// Runs the experiment for `flight`, then stops it with SIGINT; returns the exit code.
int fly(const temp_dir& dir, const std::filesystem::path& file, std::chrono::seconds flight,
        std::string* err = nullptr) {
    child_process run({maf_binary().string(), "run", file.string(), "--out", (dir.path() / "run").string()});
    std::this_thread::sleep_for(flight);
    run.signal(SIGINT);
    const int status = run.wait(60s);
    if (err != nullptr) {
        *err = run.err();
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void expect_all_flew_and_landed(const std::map<std::string, std::vector<sim_row>>& drones, std::size_t count) {
    ASSERT_EQ(drones.size(), count);
    for (const auto& [uri, rows] : drones) {
        ASSERT_FALSE(rows.empty());
        EXPECT_TRUE(std::any_of(rows.begin(), rows.end(), [](const sim_row& r) { return r.flying && r.z > 0.4; }))
            << uri << " never reached its height";
        EXPECT_FALSE(rows.back().flying) << uri << " still flying at the end";
        EXPECT_FALSE(rows.back().locked) << uri << " locked: it fell rather than landed";
        EXPECT_LT(rows.back().z, 0.02) << uri;
    }
}

TEST(crazyflies, five_take_off_fly_apart_and_land_on_sigint) {
    temp_dir dir;
    std::string err;
    ASSERT_EQ(fly(dir, experiment(dir), 16s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
    const auto metrics = run_maf({"metrics", (dir.path() / "run").string()});
    ASSERT_EQ(metrics.exit_code, 0) << metrics.err;
    const json m = json::parse(metrics.out);
    EXPECT_GT(m["min_pairwise_distance"]["distance_m"].get<double>(), 0.3) << m.dump(2);
    EXPECT_GT(m["steps"].get<int>(), 50);

    // The sim-to-real gap as numbers (maf compare): the same experiment with VirtualDrone2D, and the
    // virtual Crazyflies' true states against what the drones reported.
    const auto sim = run_maf({"run", (source_dir() / "experiments" / "circle_around_center.json").string(), "--clock",
                              "virtual", "--duration", "16", "--out", (dir.path() / "sim").string()});
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    const json flown = json::parse(read_file(dir.path() / "run" / "config.json"));
    std::vector<std::string> args{"compare", (dir.path() / "sim").string(), (dir.path() / "run").string(), "--json"};
    for (std::size_t i = 0; i < flown["agents"].size(); ++i) {
        args.push_back("--pair");
        args.push_back(std::string(1, "ABCDX"[i]) + "=" +
                       flown["agents"][i]["params"]["config"]["agent_id"].get<std::string>());
    }
    const auto gap = run_maf(args);
    ASSERT_EQ(gap.exit_code, 0) << gap.err;
    const json g = json::parse(gap.out);
    EXPECT_GT(g["offset_s"].get<double>(), 0) << "the Crazyflies circle later: they take off first";
    EXPECT_LT(g["mean"]["rmse_m"].get<double>(), 0.15) << g.dump(2);
    EXPECT_LT(g["mean"]["frechet_m"].get<double>(), 0.3) << g.dump(2);
    EXPECT_LT(std::abs(g["swarm"]["min_pair_distance_m"]["difference"].get<double>()), 0.1) << g.dump(2);
    const auto truth = run_maf(
        {"compare", (dir.path() / "run").string(), (dir.path() / "run" / "crazyflie_sim.csv").string(), "--json"});
    ASSERT_EQ(truth.exit_code, 0) << truth.err;
    const json t = json::parse(truth.out);
    EXPECT_EQ(t["agents"].size(), 5U);
    EXPECT_LT(t["mean"]["rmse_m"].get<double>(), 0.05) << "reported positions follow the true ones: " << t.dump(2);
}

TEST(crazyflies, five_cfdrone3d_climb_to_points_of_interest_above_them_within_their_band_and_land) {
    // circle_around_center_cf in a 3D world: the points of interest at 0.9 m, above the take-off height (0.55 m)
    // and within view (0.5 m), so that the hill climbers rise toward them by velocity-world setpoints.
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        auto& env = c["environments"][0]["params"]["config"];
        env["space_limit"]["z_min"] = 0.0;
        env["space_limit"]["z_max"] = 2.0;
        for (auto& p : env["modulations"]) {
            p["z"] = 0.9;
        }
        for (auto& a : c["agents"]) {
            a["class_name"] = "CFDrone3D";
            a["params"]["config"]["altitude_band"] = {{"min", 0.3}, {"max", 1.0}};
        }
        c["log_handlers"].erase(1);  // X's FieldStateLogger: a 3D drone keeps its field to itself by default
    });
    ASSERT_EQ(fly(dir, file, 16s, &err), 0) << err;
    const auto drones = sim_rows(dir.path() / "run" / "crazyflie_sim.csv");
    expect_all_flew_and_landed(drones, 5);
    int climbed = 0;
    for (const auto& [uri, rows] : drones) {
        const double top =
            std::max_element(rows.begin(), rows.end(), [](const sim_row& a, const sim_row& b) { return a.z < b.z; })->z;
        EXPECT_LE(top, 1.0 + 0.05) << uri << " flew above its altitude band";
        climbed += top > 0.7 ? 1 : 0;
    }
    EXPECT_GE(climbed, 4) << "the drones rose toward the points of interest at 0.9 m";
    const auto positions = read_file(dir.path() / "run" / "positions.csv");
    EXPECT_NE(positions.find(",UP"), std::string::npos) << "the controllers chose UP moves of the 3D table";
}

TEST(crazyflies, the_udp_experiment_flies_a_standalone_crazyflie_sim_started_at_its_positions) {
    // experiments/circle_around_center_udp.json against `maf crazyflie-sim --positions`, as the README runs them,
    // on free ports.
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "circle_around_center_udp.json"));
    ASSERT_EQ(config["environments"].size(), 1U) << "the simulator is not part of the experiment";
    int port = free_port();
    while (port + 5 > 65535 || port < 1024) {
        port = free_port();
    }
    for (std::size_t i = 0; i < config["agents"].size(); ++i) {
        auto& c = config["agents"][i]["params"]["config"];
        ASSERT_EQ(c["agent_id"], "udp://127.0.0.1:" + std::to_string(19850 + i));
        c["agent_id"] = "udp://127.0.0.1:" + std::to_string(port + static_cast<int>(i));
        c["kalman_settle_s"] = 0.2;
    }
    config["log_handlers"][1]["params"]["config"]["agent_id"] = config["agents"][4]["params"]["config"]["agent_id"];
    child_process sim({maf_binary().string(), "crazyflie-sim", "--port", std::to_string(port), "--out",
                       (dir.path() / "sim").string(), "--positions", "-1,1", "0,1", "0,0", "-1,0", "-0.5,0.5"});
    ASSERT_TRUE(eventually([&] { return sim.out().find("Ctrl-C stops") != std::string::npos; })) << sim.err();
    EXPECT_NE(sim.out().find("udp://127.0.0.1:" + std::to_string(port + 4)), std::string::npos) << sim.out();
    const auto r = run_maf({"run", dir.write_json("udp.json", config).string(), "--duration", "12", "--out",
                            (dir.path() / "run").string()},
                           {}, 60s);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    sim.signal(SIGINT);
    EXPECT_EQ(sim.wait(20s), 0) << sim.err();
    expect_all_flew_and_landed(sim_rows(dir.path() / "sim" / "crazyflie_sim.csv"), 5);
}

TEST(crazyflies, a_dqn_driven_swarm_flies_and_lands_on_sigint) {
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        for (auto& a : c["agents"]) {
            a["params"]["controller"] = {
                {"class_name", "DQNController"},
                {"params",
                 {{"config",
                   {{"model", (source_dir() / "experiments" / "models" / "circle_around_center_dqn.pt").string()},
                    {"input", "pooled"}}}}}};
        }
    });
    ASSERT_EQ(fly(dir, file, 12s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
    const auto metrics = run_maf({"metrics", (dir.path() / "run").string()});
    ASSERT_EQ(metrics.exit_code, 0) << metrics.err;
    const json m = json::parse(metrics.out);
    EXPECT_GT(m["min_pairwise_distance"]["distance_m"].get<double>(), 0.3) << m.dump(2);
}

TEST(crazyflies, a_continuous_swarm_flies_variable_speeds_within_its_acceleration_and_lands) {
    temp_dir dir;
    std::string err;
    constexpr double max_accel = 1.0;  // m/s^2: 0.1 m/s per 100 ms step
    const auto file = experiment(dir, [&](json& c) {
        for (std::size_t i = 0; i < c["agents"].size(); ++i) {
            auto& a = c["agents"][i];
            a["params"]["config"]["max_accel"] = max_accel;
            // Three gradient climbers and two TD3 actors: both kinds of continuous action.
            a["params"]["controller"] =
                i < 3
                    ? json{{"class_name", "GradientController"}}
                    : json{
                          {"class_name", "ActorController"},
                          {"params",
                           {{"config",
                             {{"model",
                               (source_dir() / "experiments" / "models" / "circle_around_center_td3.pt").string()}}}}}};
        }
    });
    ASSERT_EQ(fly(dir, file, 14s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
    const auto metrics = run_maf({"metrics", (dir.path() / "run").string()});
    ASSERT_EQ(metrics.exit_code, 0) << metrics.err;
    EXPECT_GT(json::parse(metrics.out)["min_pairwise_distance"]["distance_m"].get<double>(), 0.3) << metrics.out;
    // The commanded velocities: every drone's, never past max_vel, changing by at most max_accel per step.
    std::map<std::string, std::vector<std::array<double, 3>>> commanded;
    for (const auto& row : csv_rows(dir.path() / "run" / "velocities.csv", "time_s,agent_id,vx,vy,vz")) {
        commanded[row[1]].push_back({std::stod(row[0]), std::stod(row[2]), std::stod(row[3])});
    }
    ASSERT_EQ(commanded.size(), 5U);
    std::set<long> speeds;
    for (const auto& [id, rows] : commanded) {
        ASSERT_GT(rows.size(), 30U) << id;
        for (std::size_t k = 0; k < rows.size(); ++k) {
            const double speed = std::hypot(rows[k][1], rows[k][2]);
            EXPECT_LE(speed, 0.35 + 1e-6) << id;
            speeds.insert(std::lround(speed * 100));
            if (k > 0 && rows[k][0] - rows[k - 1][0] < 0.15) {  // consecutive steps
                // 1e-5: the file holds 6 decimals.
                EXPECT_LE(std::hypot(rows[k][1] - rows[k - 1][1], rows[k][2] - rows[k - 1][2]), max_accel * 0.1 + 1e-5)
                    << id << " at " << rows[k][0];
            }
        }
    }
    EXPECT_GT(speeds.size(), 10U) << "the speeds vary";
}

TEST(crazyflies, land_with_20_percent_loss_and_50_ms_latency) {
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        c["environments"][1]["params"]["config"]["loss"] = 0.2;
        c["environments"][1]["params"]["config"]["latency_ms"] = 50;
    });
    // The drones connect one after the other, each in 1 to 4 s at this loss, then wait 5 s or more for a
    // settled estimate.
    ASSERT_EQ(fly(dir, file, 22s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
}

/// The experiment with its drones on a virtual Crazyradio: radio://0/80/2M/E7E7E7E7E7 and the next four.
std::filesystem::path radio_experiment(const temp_dir& dir, const std::function<void(json&)>& edit = {}) {
    return experiment(dir, [&](json& c) {
        c["environments"][1]["params"]["config"]["radio"] = "radio://0/80/2M/E7E7E7E7E7";
        for (std::size_t i = 0; i < c["agents"].size(); ++i) {
            c["agents"][i]["params"]["config"]["agent_id"] = fmt::format("radio://0/80/2M/E7E7E7E7{:02X}", 0xE7 + i);
        }
        c["log_handlers"][1]["params"]["config"]["agent_id"] = c["agents"][4]["params"]["config"]["agent_id"];
        if (edit) {
            edit(c);
        }
    });
}

/// The experiment with its drones on two virtual Crazyradios: radio://0/80/2M/E7E7E7E7E7 to E9 and
/// radio://1/90/2M/E7E7E7E7E7 and E8.
std::filesystem::path two_radio_experiment(const temp_dir& dir, const std::function<void(json&)>& edit = {}) {
    return experiment(dir, [&](json& c) {
        c["environments"][1]["params"]["config"]["radios"] = {"radio://0/80/2M/E7E7E7E7E7",
                                                              "radio://1/90/2M/E7E7E7E7E7"};
        for (std::size_t i = 0; i < c["agents"].size(); ++i) {
            c["agents"][i]["params"]["config"]["agent_id"] =
                i < 3 ? fmt::format("radio://0/80/2M/E7E7E7E7{:02X}", 0xE7 + i)
                      : fmt::format("radio://1/90/2M/E7E7E7E7{:02X}", 0xE7 + i - 3);
        }
        c["log_handlers"][1]["params"]["config"]["agent_id"] = c["agents"][4]["params"]["config"]["agent_id"];
        if (edit) {
            edit(c);
        }
    });
}

TEST(crazyflies, five_fly_circle_around_center_on_two_radios_at_once_and_land) {
    // Through the radio link's own code: the dongles' requests, safelink, acks and retries, two dongles at once.
    temp_dir dir;
    std::string err;
    ASSERT_EQ(fly(dir, two_radio_experiment(dir), 10s, &err), 0) << err;
    const auto drones = sim_rows(dir.path() / "run" / "crazyflie_sim.csv");
    expect_all_flew_and_landed(drones, 5);
    EXPECT_TRUE(drones.contains("radio://0/80/2M/E7E7E7E7E9"));
    EXPECT_TRUE(drones.contains("radio://1/90/2M/E7E7E7E7E8"));
    // Both ends of each link wrote what it carried: the drones connected, took off and logged their positions,
    // and the virtual drones got setpoints in the air (20 Hz sent).
    const auto links = csv_rows(dir.path() / "run" / "crazyflie_links.csv",
                                "uri,connected_s,airborne_s,landing_s,landed_s,position_logs_per_s");
    ASSERT_EQ(links.size(), 5U);
    for (const auto& l : links) {
        EXPECT_FALSE(l[1].empty()) << l[0] << " never connected";
        EXPECT_FALSE(l[2].empty()) << l[0] << " never took off";
        EXPECT_GT(std::stod(l[3]), 5) << l[0] << ": position logs per second (10 asked)";
    }
    const auto sims = csv_rows(dir.path() / "run" / "crazyflie_sim_links.csv", sim_links_header);
    ASSERT_EQ(sims.size(), 5U);
    for (const auto& l : sims) {
        EXPECT_GT(std::stod(l[1]), 1) << l[0] << ": seconds in the air";
        EXPECT_GT(std::stod(l[2]), 10) << l[0] << ": setpoints per second in the air";
        EXPECT_LT(std::stod(l[4]), 500) << l[0]
                                        << ": the age of the last setpoint (p99, ms) stayed below the "
                                           "firmware's level-out";
    }
}

/// two_radio_experiment with a sixth virtual Crazyflie, radio://1/90/2M/E7E7E7E7E9, which no agent flies; the
/// agents in the high-level commander's `group` (0: none).
std::filesystem::path with_a_bystander(const temp_dir& dir, int group) {
    return two_radio_experiment(dir, [&](json& c) {
        auto& sims = c["environments"][1]["params"]["config"];
        sims["count"] = 6;
        sims["initial_positions"].push_back({{"x", 1.0}, {"y", 1.0}});
        for (auto& a : c["agents"]) {
            a["params"]["config"]["group"] = group;
        }
    });
}

TEST(crazyflies, the_fleet_takes_off_and_lands_by_broadcast_which_reaches_every_drone_of_a_channel_but_other_groups) {
    // Take-off and landing went to each drone by unicast, one after the other over each radio.
    temp_dir dir;
    std::string err;
    ASSERT_EQ(fly(dir, with_a_bystander(dir, 0), 12s, &err), 0) << err;
    EXPECT_NE(err.find("take-off of 5 drones: broadcast on radio://0/80/2M (3 drones), radio://1/90/2M (2 drones)"),
              std::string::npos)
        << err;
    EXPECT_NE(err.find("landing of 5 drones: broadcast on"), std::string::npos) << err;
    auto drones = sim_rows(dir.path() / "run" / "crazyflie_sim.csv");
    const std::string bystander = "radio://1/90/2M/E7E7E7E7E9";
    ASSERT_TRUE(drones.contains(bystander));
    EXPECT_TRUE(std::any_of(drones[bystander].begin(), drones[bystander].end(), [](const sim_row& r) {
        return r.flying;
    })) << "a broadcast to all groups reaches a drone no agent flies: it took off, and landed with the others";
    expect_all_flew_and_landed(drones, 6);
    // Every drone of the fleet began to climb, and to descend, at the same moment.
    const auto links = csv_rows(dir.path() / "run" / "crazyflie_links.csv",
                                "uri,connected_s,airborne_s,landing_s,landed_s,position_logs_per_s");
    ASSERT_EQ(links.size(), 5U);
    for (const auto& l : links) {
        EXPECT_NEAR(std::stod(l[2]), std::stod(links[0][2]), 0.11) << l[0] << " took off apart from the others";
        EXPECT_NEAR(std::stod(l[3]), std::stod(links[0][3]), 0.11) << l[0] << " began to land apart from the others";
    }
    for (const auto& l : csv_rows(dir.path() / "run" / "crazyflie_sim_links.csv", sim_links_header)) {
        EXPECT_GE(std::stoi(l[6]), 2 * 5) << l[0] << ": the take-off and the landing, five copies each";
    }

    // In a group of their own, the drones of the run leave the bystander alone.
    temp_dir grouped;
    ASSERT_EQ(fly(grouped, with_a_bystander(grouped, 3), 12s, &err), 0) << err;
    EXPECT_NE(err.find("radio://1/90/2M (2 drones, group mask 0x04)"), std::string::npos) << err;
    drones = sim_rows(grouped.path() / "run" / "crazyflie_sim.csv");
    EXPECT_TRUE(
        std::none_of(drones[bystander].begin(), drones[bystander].end(), [](const sim_row& r) { return r.flying; }));
    drones.erase(bystander);
    expect_all_flew_and_landed(drones, 5);
}

/// Flies two_radio_experiment for 11 s (2 s in the air), pulls the emergency stop with `pull`, and checks that every
/// drone's motors went off at once, while it flew, and that the run failed saying `why`.
void expect_emergency_stop(const temp_dir& dir, const std::vector<std::string>& extra,
                           const std::function<void(child_process&)>& pull, const std::string& why) {
    std::vector<std::string> args{maf_binary().string(), "run", two_radio_experiment(dir).string(), "--out",
                                  (dir.path() / "run").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    child_process run(args);
    std::this_thread::sleep_for(11s);  // in the air by then: see the checks below
    pull(run);
    const int status = run.wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1) << run.err();
    EXPECT_NE(run.err().find("emergency stop (" + why + ")"), std::string::npos) << run.err();
    EXPECT_NE(run.err().find("emergency stop of 5 drones: broadcast on radio://0/80/2M (3 drones), radio://1/90/2M"),
              std::string::npos)
        << run.err();
    for (const auto& [uri, rows] : sim_rows(dir.path() / "run" / "crazyflie_sim.csv")) {
        EXPECT_TRUE(rows.back().locked) << uri << ": locked until rebooted";
        EXPECT_EQ(rows.back().z, 0) << uri;
        // From 0.55 m a drone whose motors stop is down (2 m/s in the model) 0.3 s later: locked while high, it was
        // stopped, not landed first.
        const auto fell = std::find_if(rows.begin(), rows.end(), [](const sim_row& r) { return r.locked; });
        ASSERT_NE(fell, rows.end());
        EXPECT_TRUE(std::any_of(rows.begin(), fell, [](const sim_row& r) { return r.z > 0.4; }))
            << uri << " never flew";
        EXPECT_GT(fell->z, 0.2) << uri << ": locked while still high, not after a landing";
    }
    const json summary = json::parse(read_file(dir.path() / "run" / "summary.json"));
    EXPECT_TRUE(summary["failed"].get<bool>());
    EXPECT_NE(summary.dump().find("motors cut, locked until it is rebooted"), std::string::npos) << summary.dump(2);
}

TEST(crazyflies, sigquit_cuts_every_motor_at_once_and_the_run_fails_saying_so) {
    temp_dir dir;
    expect_emergency_stop(
        dir, {}, [](child_process& run) { run.signal(SIGQUIT); }, "SIGQUIT");
}

TEST(crazyflies, the_viewers_stop_button_cuts_every_motor_at_once) {
    temp_dir dir;
    const int port = free_port();
    expect_emergency_stop(
        dir, {"--viewer-port", std::to_string(port)},
        [&](child_process&) {
            httplib::Client viewer("127.0.0.1", port);
            const auto res = viewer.Post("/api/stop", "{}", "application/json");  // what the page's button sends
            ASSERT_TRUE(res);
            EXPECT_EQ(res->status, 204);
        },
        "the viewer's stop button");
}

TEST(crazyflies, sigquit_reaches_drones_flown_from_worker_processes) {
    // The root passes an emergency stop on to its workers as SIGQUIT, where SIGTERM would only land them.
    redis_server redis;
    temp_dir dir;
    const auto file = experiment(dir, [&](json& c) {
        c["communicators"][0] = {{"class_name", "RedisCommunicator"},
                                 {"params", {{"config", {{"port", redis.port()}}}}}};
        for (auto& a : c["agents"]) {
            a["worker"] = "Process";
        }
    });
    child_process run({maf_binary().string(), "run", file.string(), "--out", (dir.path() / "run").string()});
    std::this_thread::sleep_for(12s);
    run.signal(SIGQUIT);
    const int status = run.wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1) << run.err();
    EXPECT_NE(run.err().find("emergency stop (SIGQUIT)"), std::string::npos) << run.err();
    const auto drones = sim_rows(dir.path() / "run" / "crazyflie_sim.csv");
    ASSERT_EQ(drones.size(), 5U);
    for (const auto& [uri, rows] : drones) {
        const auto fell = std::find_if(rows.begin(), rows.end(), [](const sim_row& r) { return r.locked; });
        ASSERT_NE(fell, rows.end()) << uri << " was not stopped";
        EXPECT_TRUE(std::any_of(rows.begin(), fell, [](const sim_row& r) { return r.z > 0.4; }))
            << uri << " never flew";
        EXPECT_GT(fell->z, 0.2) << uri << ": locked while still high, not after a landing";
    }
}

TEST(crazyflies, a_low_battery_or_a_drone_leaving_its_geofence_lands_that_drone_and_the_summary_says_why) {
    // Nothing watched the battery or the arena: a drone flew on at low power, or wherever its estimate went.
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        c["environments"][1]["params"]["config"]["low_battery"] = json::array({{{"drone", 1}, {"at_s", 8.5}}});
        const json start = c["environments"][1]["params"]["config"]["initial_positions"][2];
        const double x = start["x"].get<double>();
        const double y = start["y"].get<double>();
        c["agents"][2]["params"]["config"]["geofence"] = {
            {"x_min", x - 0.01}, {"x_max", x + 0.01}, {"y_min", y - 0.01}, {"y_max", y + 0.01}};
        c["agents"][2]["params"]["config"]["geofence_margin_m"] = 0.05;
    });
    ASSERT_EQ(fly(dir, file, 14s, &err), 0) << err;
    const json summary = json::parse(read_file(dir.path() / "run" / "summary.json"));
    std::string notes;
    for (const auto& c : summary["components"]) {
        for (const auto& n : c.value("notes", json::array())) {
            notes += c["component"].get<std::string>() + ": " + n.get<std::string>() + "\n";
        }
    }
    const json flown = json::parse(read_file(file));
    const std::string second = flown["agents"][1]["params"]["config"]["agent_id"];
    const std::string third = flown["agents"][2]["params"]["config"]["agent_id"];
    EXPECT_NE(notes.find("drone " + second + ": battery low (pm.state 3, 3.20 V): landing"), std::string::npos)
        << notes;
    EXPECT_NE(notes.find("drone " + third + ": its estimate ("), std::string::npos) << notes;
    EXPECT_NE(notes.find("by more than geofence_margin_m 0.05 m: landing"), std::string::npos) << notes;
    const auto log = read_file(dir.path() / "run" / "maf.log");
    EXPECT_NE(log.find("battery low"), std::string::npos) << "in the log too";
    const auto drones = sim_rows(dir.path() / "run" / "crazyflie_sim.csv");
    for (const auto& uri : {second, third}) {
        const auto& rows = drones.at(uri);
        const auto last_flying = std::find_if(rows.rbegin(), rows.rend(), [](const sim_row& r) { return r.flying; });
        ASSERT_NE(last_flying, rows.rend()) << uri << " never flew";
        EXPECT_LT(last_flying->t, rows.back().t - 1) << uri << " landed well before the others";
        EXPECT_FALSE(rows.back().locked) << uri;
    }
}

TEST(crazyflies, a_radio_unplugged_mid_flight_is_reported_with_its_drones_and_the_others_land) {
    temp_dir dir;
    std::string err;
    const auto file = two_radio_experiment(dir, [](json& c) {
        c["environments"][1]["params"]["config"]["unplug"] = json::array({{{"radio", 1}, {"at_s", 8.5}}});
    });
    EXPECT_EQ(fly(dir, file, 12s, &err), 1);
    EXPECT_NE(err.find("the Crazyradio is gone (LIBUSB_ERROR_NO_DEVICE): was it unplugged?"), std::string::npos) << err;
    EXPECT_NE(err.find("radio://1/90/2M/"), std::string::npos) << "names a drone of that radio: " << err;
    const auto drones = sim_rows(dir.path() / "run" / "crazyflie_sim.csv");
    for (const auto& [uri, rows] : drones) {
        ASSERT_FALSE(rows.empty());
        EXPECT_TRUE(std::any_of(rows.begin(), rows.end(), [](const sim_row& r) { return r.flying; })) << uri;
        if (uri.starts_with("radio://0/")) {
            EXPECT_FALSE(rows.back().flying) << uri << " still flying";
            EXPECT_FALSE(rows.back().locked) << uri << " fell rather than landed";
        }
    }
}

TEST(crazyflies, radio_dropouts_of_0_8_and_1_5_s_mid_flight_end_landed_and_the_longer_one_brings_its_logs_back) {
    // 100 exchanges without an ack (0.3 s alone on a dongle, 0.5 s among five) ended the link for good: the pilot
    // stopped without landing and the firmware dropped the drone at 2 s. After 1 s without a packet the firmware
    // deletes every log block: the second drone then landed blind, its position frozen in the records.
    temp_dir dir;
    std::string err;
    const auto file = radio_experiment(dir, [](json& c) {
        c["environments"][1]["params"]["config"]["drop_link"] =
            json::array({{{"drone", 0}, {"at_s", 8.5}, {"for_s", 0.8}}, {{"drone", 1}, {"at_s", 8.5}, {"for_s", 1.5}}});
    });
    ASSERT_EQ(fly(dir, file, 14s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
    const auto log = read_file(dir.path() / "run" / "maf.log");
    EXPECT_NE(log.find("drone radio://0/80/2M/E7E7E7E7E7: no packet for"), std::string::npos) << log;
    EXPECT_NE(log.find("drone radio://0/80/2M/E7E7E7E7E7: packets again after"), std::string::npos) << log;
    EXPECT_EQ(log.find("drone radio://0/80/2M/E7E7E7E7E7: no log data"), std::string::npos) << "0.8 s: kept\n" << log;
    EXPECT_NE(log.find("drone radio://0/80/2M/E7E7E7E7E8: no log data for over 1000 ms (the firmware deletes its log "
                       "blocks after a second without a packet): created them again"),
              std::string::npos)
        << log;
    double highest = 0;
    double last = -1;
    for (const auto& r : csv_rows(dir.path() / "run" / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        if (r[1] == "radio://0/80/2M/E7E7E7E7E8") {
            last = std::stod(r[4]);
            highest = std::max(highest, last);
        }
    }
    EXPECT_GT(highest, 0.4) << "it flew";
    EXPECT_LT(last, 0.1) << "its records end with its landing, not frozen in the air";
}

TEST(crazyflies, bolts_are_armed_before_they_take_off) {
    // A Bolt or 2.1 Brushless spins its motors only once armed: without arming none took off.
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        c["environments"][1]["params"]["config"]["needs_arming"] = {0, 1, 2, 3, 4};
    });
    ASSERT_EQ(fly(dir, file, 12s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
}

TEST(crazyflies, bolts_on_firmware_before_protocol_12_are_armed_through_the_platform_port) {
    // Firmware 2023.06 to 2026.03 (protocols 6 to 11) arms through the platform port: armed only through the
    // supervisor, which that firmware lacks, these Bolts never spun their motors.
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        c["environments"][1]["params"]["config"]["needs_arming"] = {0, 1, 2, 3, 4};
        c["environments"][1]["params"]["config"]["protocol"] = 8;
    });
    ASSERT_EQ(fly(dir, file, 12s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
}

TEST(crazyflies, firmware_before_2025_flies_on_type_5_hover_setpoints) {
    // Protocol 8 firmware reads the hover setpoint type 10 as a zero setpoint: with it nothing took off.
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) { c["environments"][1]["params"]["config"]["protocol"] = 8; });
    ASSERT_EQ(fly(dir, file, 12s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
}

/// That the drone at `agent` of `file`'s run never flew, and that no drone was left flying.
void expect_grounded(const std::filesystem::path& file, const std::filesystem::path& run, std::size_t agent,
                     const std::string& err) {
    const auto drones = sim_rows(run / "crazyflie_sim.csv");
    const std::string uri = json::parse(read_file(file))["agents"][agent]["params"]["config"]["agent_id"];
    EXPECT_NE(err.find(uri), std::string::npos) << "names the drone: " << err;
    ASSERT_TRUE(drones.contains(uri));
    for (const auto& r : drones.at(uri)) {
        ASSERT_FALSE(r.flying) << "took off at " << r.t;
    }
    for (const auto& [other, rows] : drones) {
        EXPECT_FALSE(rows.back().flying) << other << " left flying";
    }
}

TEST(crazyflies, a_drone_whose_estimate_never_settles_never_takes_off_and_the_run_says_why) {
    // A fixed 2 s wait after the Kalman reset took off on whatever the estimate was.
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        // Without a deck to ask about, the variances flat at the Kalman filter's ceiling give it away.
        c["environments"][1]["params"]["config"]["unsettled"] = {1};
        c["environments"][1]["params"]["config"]["without_deck"] = {1};
        c["agents"][1]["params"]["config"]["required_deck"] = "";
        c["agents"][1]["params"]["config"]["estimate_timeout_s"] = 3;
    });
    EXPECT_EQ(fly(dir, file, 8s, &err), 1);
    EXPECT_NE(err.find("the position estimate did not settle within 3 s (kalman.varPX is 100, the filter's "
                       "ceiling: no position measurement reaches the estimator)"),
              std::string::npos)
        << err;
    expect_grounded(file, dir.path() / "run", 1, err);
}

TEST(crazyflies, a_drone_far_from_its_initial_position_is_refused) {
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        const json start = c["environments"][1]["params"]["config"]["initial_positions"][3];
        c["agents"][3]["params"]["config"]["initial_position"] = {{"x", start["x"].get<double>() + 1},
                                                                  {"y", start["y"]}};
        c["agents"][0]["params"]["config"]["initial_position"] = start;  // where it is: flies
    });
    EXPECT_EQ(fly(dir, file, 8s, &err), 1);
    EXPECT_NE(err.find("m from its initial_position"), std::string::npos) << err;
    expect_grounded(file, dir.path() / "run", 3, err);
}

TEST(crazyflies, a_drone_without_its_lighthouse_deck_never_takes_off_and_the_run_says_why) {
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) { c["environments"][1]["params"]["config"]["without_deck"] = {2}; });
    EXPECT_EQ(fly(dir, file, 8s, &err), 1);
    EXPECT_NE(err.find("deck.bcLighthouse4 is not 1"), std::string::npos) << err;
    expect_grounded(file, dir.path() / "run", 2, err);
}

TEST(crazyflies, a_controller_that_dies_mid_flight_still_lands_its_drone) {
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        c["plugins"] = json::array({MAF_TEST_COMPONENTS});
        c["agents"][0]["params"]["controller"] = {{"class_name", "FailingController"},
                                                  {"params", {{"config", {{"fail_at", 110}}}}}};  // in the air: 11 s
    });
    EXPECT_EQ(fly(dir, file, 20s, &err), 1);
    EXPECT_NE(err.find("controller crashed"), std::string::npos) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 5);
}

TEST(crazyflies, a_dropped_link_ends_in_a_locked_or_landed_drone_never_a_stale_command) {
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        c["environments"][1]["params"]["config"]["drop_link"] = {{{"drone", 0}, {"at_s", 9}}};
    });
    fly(dir, file, 16s, &err);
    const auto drones = sim_rows(dir.path() / "run" / "crazyflie_sim.csv");
    const std::string first = json::parse(read_file(file))["agents"][0]["params"]["config"]["agent_id"];
    ASSERT_TRUE(drones.contains(first));
    const auto& rows = drones.at(first);
    EXPECT_TRUE(std::any_of(rows.begin(), rows.end(), [](const sim_row& r) { return r.flying; }));
    // The link drops 9 s into the run and the run lasts 16 s (plus the landing of the others): the drone
    // stopped flying seconds before the end (the watchdog locks it 2 s after its last setpoint), it did not
    // go on with its last command.
    const auto last_flying = std::find_if(rows.rbegin(), rows.rend(), [](const sim_row& r) { return r.flying; });
    EXPECT_LT(last_flying->t, rows.back().t - 3) << "flew until " << last_flying->t << " of " << rows.back().t;
    EXPECT_FALSE(rows.back().flying);
    EXPECT_TRUE(rows.back().locked || rows.back().z < 0.02);
}

TEST(crazyflies, fly_in_one_run_with_a_virtual_drone) {
    temp_dir dir;
    std::string err;
    const auto file = experiment(dir, [](json& c) {
        auto& sims = c["environments"][1]["params"]["config"];
        sims["count"] = 4;
        sims["initial_positions"].erase(4);
        c["agents"][4] = {{"class_name", "VirtualDrone2D"},
                          {"params",
                           {{"config", {{"agent_id", "X"}, {"initial_position", {{"x", -0.5}, {"y", 0.5}}}}},
                            {"controller", {{"class_name", "HillClimbingController"}}}}}};
        c["log_handlers"][1]["params"]["config"]["agent_id"] = "X";
    });
    ASSERT_EQ(fly(dir, file, 14s, &err), 0) << err;
    expect_all_flew_and_landed(sim_rows(dir.path() / "run" / "crazyflie_sim.csv"), 4);
    const auto metrics = run_maf({"metrics", (dir.path() / "run").string()});
    ASSERT_EQ(metrics.exit_code, 0) << metrics.err;
    const json m = json::parse(metrics.out);
    EXPECT_EQ(m["agents"], 5) << "four Crazyflies and the virtual drone in one record";
    EXPECT_TRUE(m["per_agent"].contains("X"));
    EXPECT_GT(m["min_pairwise_distance"]["distance_m"].get<double>(), 0.3) << m.dump(2);
}

}  // namespace
}  // namespace maf::test
