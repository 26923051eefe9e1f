#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <hiredis/hiredis.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <iterator>
#include <optional>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "maf/experiment_document.hpp"
#include "maf/registry.hpp"
#include "maf/swarm/controller.hpp"
#include "maf/timing.hpp"
#include "runtime/experiment.hpp"
#include "runtime/launch.hpp"
#include "runtime/runtime.hpp"
#include "swarm/field.hpp"
#include "swarm/field_3d.hpp"

namespace maf::cli {

using nlohmann::json;

namespace {

/// Median over `repetitions` batches of the mean time of one call, in microseconds.
template <class F>
double median_us(int repetitions, int batch, F&& f) {
    return median_seconds(repetitions,
                          [&] {
                              for (int i = 0; i < batch; ++i) {
                                  f();
                              }
                          }) /
           batch * 1e6;
}

}  // namespace

namespace {

/// The 2D scene lifted into 3D: the same points spread over 0.4 to 0.75 m about the drone's height (0.55 m),
/// the wall at x = -2.5 in view.
int bench_perception_3d(int repetitions) {
    using namespace field;
    const std::vector<vec3> neighbours{{-2.2, 0.9, 0.5}, {-1.9, 1.2, 0.7}, {-2.4, 0.6, 0.45}, {-2.0, 0.75, 0.6}};
    const std::vector<vec3> points{
        {-2.1, 1.0, 0.55}, {-2.3, 0.8, 0.4}, {-1.8, 0.7, 0.75}, {-2.05, 1.1, 0.5}, {-2.25, 0.95, 0.65}};
    const scene_3d s{{-2.1, 0.9, 0.55}, neighbours, points, box{}};
    const params_3d p;
    perception_3d fast(p);
    std::vector<float> f(static_cast<std::size_t>(p.size) * p.size * p.size);
    volatile std::size_t sink = 0;
    const double reference = median_us(std::max(3, repetitions / 5), 1, [&] {
        sink = sink + decide_index(pool_3d<double>(reference_field_3d(s, p), p.size, p.pooling));
    });
    const double full = median_us(repetitions, 20, [&] { sink = sink + decide_index(fast.field(s, f)); });
    const double decision = median_us(repetitions, 20000, [&] { sink = sink + decide_index(fast.pool_only(s)); });
    const nlohmann::json out{{"full_step_us", full},
                             {"decision_step_us", decision},
                             {"reference_step_us", reference},
                             {"speedup_full_vs_reference", reference / full},
                             {"repetitions", repetitions},
                             {"scene", "4 neighbours and 5 points of interest in view, a wall in view, 84^3"}};
    std::cout << out.dump(2) << '\n';
    return 0;
}

}  // namespace

int bench_perception(int repetitions, bool three_d) {
    if (three_d) {
        return bench_perception_3d(repetitions);
    }
    using namespace field;
    // The scene: 4 neighbours and 5 points of interest in view, a wall in view.
    const std::vector<vec2> neighbours{{-2.2, 0.9}, {-1.9, 1.2}, {-2.4, 0.6}, {-2.0, 0.75}};
    const std::vector<vec2> points{{-2.1, 1.0}, {-2.3, 0.8}, {-1.8, 0.7}, {-2.05, 1.1}, {-2.25, 0.95}};
    const scene s{{-2.1, 0.9}, neighbours, points, limits{}};
    const params p;
    perception fast(p);
    std::vector<float> f(static_cast<std::size_t>(p.size) * p.size);
    volatile int sink = 0;
    const double reference = median_us(std::max(3, repetitions / 4), 20, [&] {
        sink = sink + static_cast<int>(decide(pool<double>(reference_field(s, p), p.size, p.pooling)));
    });
    const double full = median_us(repetitions, 2000, [&] { sink = sink + static_cast<int>(decide(fast.field(s, f))); });
    const double decision =
        median_us(repetitions, 20000, [&] { sink = sink + static_cast<int>(decide(fast.pool_only(s))); });
    const nlohmann::json out{{"full_step_us", full},
                             {"decision_step_us", decision},
                             {"reference_step_us", reference},
                             {"speedup_full_vs_reference", reference / full},
                             {"repetitions", repetitions},
                             {"scene", "4 neighbours and 5 points of interest in view, a wall in view, 84x84"}};
    std::cout << out.dump(2) << '\n';
    return 0;
}

namespace {

/// The swarm of `maf bench swarm`: 2 agents and 1 point of interest per square metre, every component at
/// the default 100 ms period, for `duration_s` of virtual or real time. `spatial`: VirtualDrone3D starting at
/// 0.9 m, the points of interest at heights from 0.3 to 1.5 m, floor and ceiling at 0 and 2 m.
json swarm_config(unsigned agents, double duration_s, bool decision_only, unsigned threads, const json& controller,
                  bool realtime = false, bool spatial = false, bool blocks = true) {
    const double side = std::sqrt(agents / 2.0);  // 2 agents per square metre
    const json area = {{"x_min", -side / 2}, {"x_max", side / 2}, {"y_min", -side / 2}, {"y_max", side / 2}};
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> coordinate(-side / 2, side / 2);
    std::uniform_real_distribution<double> height(0.3, 1.5);
    json points = json::array();
    for (auto i = static_cast<long>(side * side); i > 0; --i) {  // 1 point of interest per square metre
        points.push_back({{"x", coordinate(rng)}, {"y", coordinate(rng)}});
        if (spatial) {
            points.back()["z"] = height(rng);
        }
    }
    json uniform = area;
    uniform["seed"] = 2;
    json walls = area;
    json start = {{"uniform", uniform}};
    if (spatial) {
        walls["z_min"] = 0.0;
        walls["z_max"] = 2.0;
        start["z"] = 0.9;
    }
    json swarm = {
        {"run", {{"name", "bench_swarm"}, {"blocks", blocks}}},
        {"environments", json::array({{{"class_name", "FieldModulationEnvironment"},
                                       {"params", {{"config", {{"space_limit", walls}, {"modulations", points}}}}}}})},
        {"agents", json::array({{{"class_name", spatial ? "VirtualDrone3D" : "VirtualDrone2D"},
                                 {"count", agents},
                                 {"params",
                                  {{"config",
                                    {{"agent_id", "d{i}"},
                                     {"initial_position", start},
                                     {"record_field", !decision_only},
                                     {"publish_field", false}}},
                                   {"controller", controller}}}}})}};
    return experiment_document(std::move(swarm))
        .set_clock(realtime ? "realtime" : "virtual")
        .set_duration(duration_s)
        .set_threads(threads)
        .take();
}

}  // namespace

std::filesystem::path bench_temp_dir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "maf-bench-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) {
        throw std::runtime_error("cannot make a temporary directory for the benchmark run");
    }
    return pattern;
}

namespace {

/// Runs `config` in `dir`/run and returns its figures: under the virtual clock ticks/s for its `ticks`; in
/// real time (where `ticks` is unused) the steps, the share of the components' periods skipped, and the CPU
/// time per step.
/// CPU seconds of this process's children that have ended (Process workers, once reaped).
double children_cpu_s() {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

}  // namespace

int run_in_process(registry& reg, const json& config, const std::filesystem::path& out, run_settings* loaded) {
    run_overrides o;
    o.out = out;
    const auto ex = load_experiment(config, "bench.json", o, reg);
    if (loaded != nullptr) {
        *loaded = ex.run;
    }
    run_options options;
    options.log_level = "warn";
    options.executable = std::filesystem::read_symlink("/proc/self/exe");
    return run_root(ex, reg, options);
}

namespace {

json timed_run(registry& reg, const json& config, const std::filesystem::path& dir, unsigned agents, unsigned ticks) {
    const auto setup_start = std::chrono::steady_clock::now();
    const double children_start = children_cpu_s();
    run_settings run;
    const int status = run_in_process(reg, config, dir / "run", &run);
    const double workers_cpu = children_cpu_s() - children_start;
    const double total_s = seconds_since(setup_start);
    const json summary = json::parse(std::ifstream(dir / "run" / "summary.json"));
    std::filesystem::remove_all(dir / "run");
    if (status != 0) {
        throw std::runtime_error("the benchmark run failed: " + summary.value("reason", std::string("?")));
    }
    const double wall = summary["wall_s"].get<double>();
    json out{{"agents", agents},
             {"threads", run.threads == 0 ? std::thread::hardware_concurrency() : run.threads},
             {"wall_s", wall},
             {"setup_s", total_s - wall}};
    if (run.clock == clock_kind::virtual_time) {
        out["ticks"] = ticks;
        out["ticks_per_s"] = ticks / wall;
        out["agent_steps_per_s"] = static_cast<double>(agents) * ticks / wall;
        return out;
    }
    std::uint64_t steps = 0;
    std::uint64_t skipped = 0;
    std::uint64_t overruns = 0;
    for (const auto& c : summary["components"]) {
        steps += c["steps"].get<std::uint64_t>();
        skipped += c["skipped"].get<std::uint64_t>();
        overruns += c["overruns"].get<std::uint64_t>();
    }
    out["clock"] = "realtime";
    out["steps"] = steps;
    out["periods_due"] = steps + skipped;
    out["skipped_share"] =
        steps + skipped == 0 ? 0.0 : static_cast<double>(skipped) / static_cast<double>(steps + skipped);
    out["overruns"] = overruns;
    out["steps_per_s"] = static_cast<double>(steps) / wall;
    // Paced steps/s grow with the swarm by design; the CPU time per step is the cost to compare. The run's
    // CPU time: the root's, and its worker processes' after they ended.
    const double cpu = summary["cpu_s"].get<double>() + workers_cpu;
    out["cpu_s"] = cpu;
    out["workers_cpu_s"] = workers_cpu;
    out["cpu_us_per_step"] = steps == 0 ? 0.0 : cpu * 1e6 / static_cast<double>(steps);
    return out;
}

}  // namespace

int bench_swarm(registry& reg, const swarm_bench& b) {
    const auto dir = bench_temp_dir();
    const bool realtime = b.clock == "realtime";
    const double duration_s = realtime ? b.seconds : b.ticks * 0.1;
    const auto once = [&](bool blocks) {
        return timed_run(reg,
                         swarm_config(b.agents, duration_s, b.decision_only, b.threads,
                                      {{"class_name", "HillClimbingController"}}, realtime, b.spatial, blocks),
                         dir, b.agents, b.ticks);
    };
    // The figure a path is judged by: ticks/s under the virtual clock, the share of periods skipped in real time.
    const std::string figure = realtime ? "skipped_share" : "ticks_per_s";
    const auto median_of = [&](std::vector<json>& runs) {
        std::sort(runs.begin(), runs.end(), [&](const json& x, const json& y) { return x[figure] < y[figure]; });
        json out = runs[runs.size() / 2];
        json all = json::array();
        for (const auto& r : runs) {
            all.push_back(r[figure]);
        }
        out[figure + "_runs"] = all;
        return out;
    };
    json out;
    if (b.compare) {
        std::vector<json> components;
        std::vector<json> blocks;
        for (unsigned i = 0; i < b.repeat; ++i) {  // in alternation: the machine's drift falls on both
            components.push_back(once(false));
            blocks.push_back(once(true));
        }
        out = {{"components", median_of(components)}, {"blocks", median_of(blocks)}};
        if (!realtime) {
            out["blocks_over_components"] =
                out["blocks"][figure].get<double>() / out["components"][figure].get<double>();
        }
    } else {
        std::vector<json> runs;
        for (unsigned i = 0; i < b.repeat; ++i) {
            runs.push_back(once(b.blocks));
        }
        out = median_of(runs);
        out["blocks"] = b.blocks;
    }
    std::filesystem::remove_all(dir);
    out["decision_only"] = b.decision_only;
    out["drones"] = b.spatial ? "VirtualDrone3D" : "VirtualDrone2D";
    std::cout << out.dump(2) << '\n';
    return 0;
}

namespace {

/// CPU seconds `pid` has used so far (utime + stime of /proc/PID/stat), or a negative number.
double process_cpu_s(pid_t pid) {
    std::ifstream in(fmt::format("/proc/{}/stat", pid));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto close = text.rfind(')');  // the command name may hold spaces
    if (close == std::string::npos) {
        return -1;
    }
    std::istringstream fields(text.substr(close + 2));
    std::string skip;
    for (int i = 0; i < 11; ++i) {  // state ... cmajflt: fields 3 to 13
        fields >> skip;
    }
    double utime = 0;
    double stime = 0;
    fields >> utime >> stime;
    return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

/// A redis-server of the benchmark's own, on a free port of 127.0.0.1, stopped at the end.
class bench_redis {
public:
    bench_redis() {
        const int fd = socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in addr{};
        addr.sin_family = AF_INET;
        addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        socklen_t len = sizeof addr;
        if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&addr), len) != 0 ||
            getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
            throw std::runtime_error("cannot find a free port for the benchmark's redis-server");
        }
        port_ = ntohs(addr.sin_port);
        close(fd);
        const std::string port = std::to_string(port_);
        pid_ = launch({"redis-server", "--port", port, "--bind", "127.0.0.1", "--save", "", "--appendonly", "no",
                       "--loglevel", "warning"},
                      {"/dev/null", true});
        for (int i = 0; i < 100; ++i) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            int status = 0;
            if (waitpid(pid_, &status, WNOHANG) == pid_) {
                pid_ = -1;
                throw std::runtime_error(
                    "cannot start redis-server (Debian package redis-server), or pass --redis HOST:PORT of a "
                    "running one");
            }
            if (redisContext* c = redisConnect("127.0.0.1", port_); c != nullptr) {
                const bool up = c->err == 0;
                redisFree(c);
                if (up) {
                    return;
                }
            }
        }
        throw std::runtime_error("redis-server did not answer within 5 s");
    }
    bench_redis(const bench_redis&) = delete;
    bench_redis& operator=(const bench_redis&) = delete;
    ~bench_redis() {
        if (pid_ > 0) {
            kill(pid_, SIGTERM);
            waitpid(pid_, nullptr, 0);
        }
    }
    [[nodiscard]] int port() const noexcept { return port_; }
    [[nodiscard]] pid_t pid() const noexcept { return pid_; }

private:
    int port_ = 0;
    pid_t pid_ = -1;
};

}  // namespace

int bench_distributed(registry& reg, const distributed_bench& b) {
    std::optional<bench_redis> own;
    std::string host = "127.0.0.1";
    int port = 0;
    if (b.redis.empty()) {
        own.emplace();
        port = own->port();
    } else {
        const auto colon = b.redis.rfind(':');
        if (colon == std::string::npos) {
            throw std::runtime_error(fmt::format("--redis {}: expected HOST:PORT", b.redis));
        }
        host = b.redis.substr(0, colon);
        port = std::stoi(b.redis.substr(colon + 1));
    }
    json config =
        swarm_config(b.agents, b.seconds, b.decision_only, b.threads, {{"class_name", "HillClimbingController"}}, true);
    config = experiment_document(std::move(config))
                 .use_only_communicator(
                     {{"class_name", "RedisCommunicator"},
                      {"params", {{"config", {{"host", host}, {"port", port}, {"encoding", b.encoding}}}}}})
                 .scale_agents(0, b.agents, true, b.reference_layout ? 0 : std::min(b.processes, b.agents))
                 .take();
    const auto dir = bench_temp_dir();
    const double redis_start = own ? process_cpu_s(own->pid()) : -1;
    json out = timed_run(reg, config, dir, b.agents, 0);
    std::filesystem::remove_all(dir);
    out["decision_only"] = b.decision_only;
    out["layout"] = b.reference_layout ? "a process per drone" : "shards";
    out["processes"] = b.reference_layout ? b.agents : std::min(b.processes, b.agents);
    out["encoding"] = b.encoding;
    out["held_10_hz"] = out["skipped_share"].get<double>() <= 0.01;
    if (own) {
        // The server's CPU share of one core over the run (the run's setup included, which is short).
        out["redis_cpu_share"] = (process_cpu_s(own->pid()) - redis_start) / out["wall_s"].get<double>();
    }
    std::cout << out.dump(2) << '\n';
    return 0;
}

int bench_dqn(registry& reg, learning_library& learning, unsigned threads) {
    const unsigned t = threads == 0 ? std::thread::hardware_concurrency() : threads;
    json out{{"networks", learning.api().bench_networks(t)}};
    const auto dir = bench_temp_dir();
    json swarms = json::array();
    // The targets: 1,000 pooled DQN drones, 100 field DQN drones and 1,000 actor drones at >= 10 ticks/s.
    struct swarm_case {
        const char* name;
        bool field;
        learning::model_head head;
    };
    for (const auto& [name, field, head] : {swarm_case{"pooled", false, learning::model_head::q_values},
                                            swarm_case{"field", true, learning::model_head::q_values},
                                            swarm_case{"actor", false, learning::model_head::velocity}}) {
        learning::input_spec input;
        input.what = field ? learning::input_spec::kind::field : learning::input_spec::kind::pooled;
        const auto model = dir / fmt::format("{}.pt", name);
        learning.api().write_random_model(model, input, 1, head);
        const unsigned agents = field ? 100 : 1000;
        const json controller{
            {"class_name", head == learning::model_head::q_values ? "DQNController" : "ActorController"},
            {"params", {{"config", {{"model", model.string()}, {"input", field ? "field" : "pooled"}}}}}};
        json r = timed_run(reg, swarm_config(agents, 5.0, !field, threads, controller), dir, agents, 50);
        r["input"] = field ? "field" : "pooled";
        r["controller"] = controller["class_name"];
        swarms.push_back(r);
    }
    std::filesystem::remove_all(dir);
    out["swarms"] = swarms;
    std::cout << out.dump(2) << '\n';
    return 0;
}

int bench_python(registry& reg, int repetitions) {
    const auto dir = bench_temp_dir();
    // A trivial policy shows the crossing into Python; a greedy one (numpy's argmax) what a real one adds.
    std::ofstream(dir / "maf_bench_policies.py") << "import numpy as np\n"
                                                    "class Stop:\n"
                                                    "    def predict(self, observation):\n"
                                                    "        return 'STOP'\n"
                                                    "class Greedy:\n"
                                                    "    def predict(self, observation):\n"
                                                    "        return int(np.argmax(observation.pooled))\n";
    shared_values shared;
    const auto make = [&](const std::string& name, const json& config) {
        const auto* r = reg.find(kind::controller, name);
        if (r == nullptr) {
            throw std::runtime_error(name + " is not registered");
        }
        config_reader c(config, "bench", dir);
        c.declare(r->keys, r->name);
        auto made = std::get<controller_factory>(r->factory)(c, shared);
        if (dynamic_cast<swarm::drone_controller*>(made.get()) == nullptr) {
            throw std::runtime_error(name + " is not a drone controller");
        }
        return std::unique_ptr<swarm::drone_controller>(static_cast<swarm::drone_controller*>(made.release()));
    };
    std::vector<float> field(std::size_t{84} * 84, 0.5F);
    const std::array<double, 9> pooled{1, 2, 3, 4, 5, 6, 7, 8, 9};
    swarm::drone_observation decision_only{{0.1, 0.2, 0.55}, {}, pooled};
    swarm::drone_observation with_field = decision_only;
    with_field.field = field;
    volatile int sink = 0;
    const auto time = [&](swarm::drone_controller& c, const swarm::drone_observation& o) {
        return median_us(repetitions, 2000,
                         [&] { sink = sink + static_cast<int>(c.predict(o).in(swarm::planar_table)); });
    };
    auto hill = make("HillClimbingController", json::object());
    auto stop = make("PythonController", {{"module", "maf_bench_policies"}, {"class", "Stop"}});
    auto greedy = make("PythonController", {{"module", "maf_bench_policies"}, {"class", "Greedy"}});
    const double hill_us = time(*hill, decision_only);
    const json out{{"hill_climbing_us", hill_us},
                   {"python_stop_us", time(*stop, decision_only)},
                   {"python_greedy_us", time(*greedy, decision_only)},
                   {"python_greedy_with_field_us", time(*greedy, with_field)},
                   {"repetitions", repetitions},
                   {"note", "median time of one predict(); the Python policies get position, pooled and field"}};
    stop.reset();
    greedy.reset();
    std::filesystem::remove_all(dir);
    std::cout << out.dump(2) << '\n';
    return 0;
}

}  // namespace maf::cli
