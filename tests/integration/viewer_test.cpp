// The viewer and the keyboard across processes: the reference default experiment on a real redis-server,
// its keyboard agent X in a process of its own, driven by key commands posted to the root's WebViewer.

#include <gtest/gtest.h>

#include <httplib.h>

#include <map>

#include "support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

struct row {
    double t;
    double x;
    double y;
    std::string action;
};

std::vector<row> rows_of(const std::filesystem::path& positions, const std::string& agent) {
    std::vector<row> out;
    for (const auto& f : csv_rows(positions, "time_s,agent_id,x,y,z,action")) {
        if (f[1] == agent) {
            out.push_back({std::stod(f[0]), std::stod(f[2]), std::stod(f[3]), f[5]});
        }
    }
    return out;
}

TEST(viewer, keys_reach_a_keyboard_agent_in_another_process_through_redis) {
    redis_server redis;
    temp_dir dir;
    json config = json::parse(read_file(test_data() / "reference-configs" / "default.json"));
    config["communicators"][0]["params"]["config"] = {{"port", redis.port()}};
    config["run"] = {{"name", "keys"}, {"duration", 9}};
    for (auto& a : config["agents"]) {
        if (a["params"]["config"]["agent_id"] == "X") {
            a["worker"] = "Process";
        }
        // Fields are not what this test is about; without them each step reads kilobytes from Redis, not a
        // megabyte of JSON, so the drones keep their period in the sanitizer builds too.
        a["params"]["config"]["publish_field"] = false;
    }
    const auto file = dir.write_json("keys.json", config);
    const int port = free_port();
    child_process run({maf_binary().string(), "run", file.string(), "--out", (dir.path() / "run").string(),
                       "--viewer-port", std::to_string(port)});
    httplib::Client http("127.0.0.1", port);
    http.set_connection_timeout(1s);
    ASSERT_TRUE(eventually(
        [&] {
            const auto res = http.Get("/api/state");
            return res && res->status == 200 && json::parse(res->body).value("keyboard", json::array()).size() == 1;
        },
        15s))
        << run.err();
    // The status counts every component, in the root and in the four worker processes.
    EXPECT_TRUE(eventually(
        [&] {
            // Until the first status arrives the state has "status": null.
            const auto res = http.Get("/api/state");
            if (!res) {
                return false;
            }
            const json status = json::parse(res->body).value("status", json{});
            return status.is_object() && status.value("components", 0) == 13;
        },
        5s))
        << http.Get("/api/state")->body;
    const auto post = [&](const std::string& action) {
        const auto res = http.Post("/api/key", json{{"agent", "X"}, {"action", action}}.dump(), "application/json");
        return res ? res->status : -1;
    };
    const auto sim_time = [&] { return json::parse(http.Get("/api/state")->body)["t"].get<double>(); };
    const double t_left = sim_time();
    ASSERT_EQ(post("LEFT"), 204);
    std::this_thread::sleep_for(2s);
    const double t_stop = sim_time();
    ASSERT_EQ(post("STOP"), 204);
    EXPECT_EQ(post("FLY"), 400);
    EXPECT_EQ(run.wait(30s), 0) << run.err();

    const auto x = rows_of(dir.path() / "run" / "positions.csv", "X");
    ASSERT_FALSE(x.empty());
    const auto at = [&](double t) {
        return *std::min_element(x.begin(), x.end(),
                                 [&](const row& a, const row& b) { return std::abs(a.t - t) < std::abs(b.t - t); });
    };
    const row start = at(t_left);
    const row stopped = at(t_stop);
    EXPECT_GT(stopped.y - start.y, 0.3) << "LEFT is +y";
    EXPECT_NEAR(stopped.x, start.x, 1e-9);
    const row end = x.back();
    for (const auto& r : x) {
        if (r.t > t_stop + 1.0) {
            EXPECT_EQ(r.action, "STOP") << r.t;
            EXPECT_NEAR(r.y, end.y, 1e-9) << r.t;
        }
    }
}

TEST(viewer, a_virtual_clock_run_shows_its_status_and_tick_rate) {
    temp_dir dir;
    // Enough drones that the run lasts while the page looks: the status was published in real time only, and
    // the page showed "-" for the tick rate of every virtual-clock run.
    const json area = {{"x_min", -20}, {"x_max", 20}, {"y_min", -20}, {"y_max", 20}};
    json uniform = area;
    uniform["seed"] = 1;
    const auto file = dir.write_json(
        "virtual.json", {{"run", {{"name", "virtual"}, {"clock", "virtual"}, {"duration", 100000}}},
                         {"environments", json::array({{{"class_name", "FieldModulationEnvironment"},
                                                        {"params", {{"config", {{"space_limit", area}}}}}}})},
                         {"agents", json::array({{{"class_name", "VirtualDrone2D"},
                                                  {"count", 500},
                                                  {"params",
                                                   {{"config",
                                                     {{"agent_id", "d{i}"},
                                                      {"initial_position", {{"uniform", uniform}}},
                                                      {"record_field", false},
                                                      {"publish_field", false}}},
                                                    {"controller", {{"class_name", "HillClimbingController"}}}}}}})}});
    const int port = free_port();
    child_process run({maf_binary().string(), "run", file.string(), "--out", (dir.path() / "run").string(),
                       "--viewer-port", std::to_string(port)});
    httplib::Client http("127.0.0.1", port);
    http.set_connection_timeout(1s);
    json first;
    json later;
    const auto status = [&] {
        const auto res = http.Get("/api/state");
        return res && res->status == 200 ? json::parse(res->body).value("status", json{}) : json{};
    };
    ASSERT_TRUE(eventually(
        [&] {
            first = status();
            return first.is_object() && first.value("steps", 0) > 0;
        },
        20s))
        << run.err();
    EXPECT_EQ(first["components"], 502);
    EXPECT_TRUE(first["running"].get<bool>());
    ASSERT_TRUE(eventually(
        [&] {
            later = status();
            return later.is_object() && later["wall_s"].get<double>() > first["wall_s"].get<double>();
        },
        10s));
    EXPECT_GT(later["steps"].get<std::uint64_t>(), first["steps"].get<std::uint64_t>()) << "the page's tick rate";
    run.signal(SIGINT);
    EXPECT_EQ(run.wait(30s), 0) << run.err();
}

}  // namespace
}  // namespace maf::test
