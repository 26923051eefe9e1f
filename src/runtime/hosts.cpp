#include "hosts.hpp"

#include <unistd.h>

#include <algorithm>
#include <set>
#include <thread>
#include <tuple>

#include <fmt/format.h>

#include "common.hpp"
#include "maf/record_file.hpp"
#include "supervisor.hpp"

namespace maf {

namespace {

using clock_type = std::chrono::steady_clock;
using namespace std::chrono_literals;

constexpr auto heartbeat_every = 500ms;
constexpr auto heartbeat_ttl = 2000ms;  // a host or root silent this long is gone
constexpr auto report_ttl = 60s;        // the hosts' reports and logs, until the root reads them
// A job's text, at most: the experiment and its place in it (a 60 MB job took a host 1.18 GB to parse).
constexpr std::size_t max_job_bytes = std::size_t{8} << 20;
// How far a job's issue time may be from the host's clock: older ones are replays (or the clocks disagree).
constexpr auto max_job_age = 300s;
constexpr std::size_t job_id_bytes = 16;
constexpr std::size_t longest_run_id = 100 + 17;  // the experiment's name, '-' and 16 hex digits (root.cpp)

/// Seconds since the epoch, which a root and its hosts agree on (to the minute, at least).
std::int64_t wall_seconds() {
    return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// Keys of the rendezvous of every run (where hosts meet roots) and of one run.
std::string heartbeat_key(const std::string& host) {
    return "hosts:" + host;
}
std::string jobs_key(const std::string& host) {
    return heartbeat_key(host) + ":jobs";
}
constexpr std::string_view events_key = "host-events";
constexpr std::string_view root_key = "root";
std::string log_key(const std::string& host) {
    return "host-log:" + host;
}

/// "a shard 1 of 2 (...), b#3 (...)": what a host runs, for messages.
std::string describe(const std::vector<const process_spec*>& processes) {
    std::string out;
    for (const auto* p : processes) {
        out += (out.empty() ? "" : ", ") + p->describe();
    }
    return out;
}

}  // namespace

// ---- the root's side ----

remote_hosts::remote_hosts(const experiment& ex, const std::vector<communicator*>& comms, std::string run_id,
                           std::filesystem::path run_dir, spdlog::logger& log, run_control& control)
    : ex_(ex), run_id_(std::move(run_id)), dir_(std::move(run_dir)), log_(log), control_(control) {
    for (const auto& p : ex_.processes) {
        if (p.host.empty()) {
            continue;
        }
        if (!hosts_meet_) {
            key_.emplace(load_job_key(ex_.run));
            // load_experiment saw to it that the communicator has a rendezvous.
            communicator& comm = *comms.at(p.components.front()->communicator);
            hosts_meet_ = comm.make_rendezvous(rendezvous_scope::every_run);
            run_meet_ = comm.make_rendezvous(rendezvous_scope::run);
        }
        restarts_[&p] = 0;
    }
}

remote_hosts::~remote_hosts() = default;

bool remote_hosts::announced(const std::string& name) {
    std::optional<std::string> beat;
    if (is_plain_name(name)) {
        beat = hosts_meet_->get(heartbeat_key(name));
        if (!beat) {
            return false;  // gone since the keys were listed
        }
        if (key_->open("host", name, *beat)) {
            return true;
        }
    }
    if (refused_.insert(name).second) {
        log_.warn("ignoring the host announced as \"{}\": {}", name,
                  beat ? "its heartbeat is not signed with this run's job key (the host has another key, or it is "
                         "not a maf host)"
                       : "that is not a host's name");
    }
    return false;
}

remote_hosts::host& remote_hosts::host_named(const std::string& name) {
    auto [at, fresh] = hosts_.try_emplace(name);
    if (fresh) {
        at->second.name = name;
    }
    return at->second;
}

void remote_hosts::start(const std::string& log_level) {
    if (!hosts_meet_) {
        return;
    }
    log_level_ = log_level;
    std::set<std::string> named;
    bool any = false;
    for (const auto& [p, count] : restarts_) {
        if (p->host == "*") {
            any = true;
        } else {
            named.insert(p->host);
        }
    }
    const auto give_up = clock_type::now() + std::chrono::duration<double>(ex_.run.host_timeout_s);
    std::vector<std::string> joined;
    run_meet_->put(root_key, "1", heartbeat_ttl);  // the hosts take jobs of live runs only
    for (;;) {
        joined.clear();
        for (auto& name : hosts_meet_->keys_with(heartbeat_key(""))) {
            if (!name.ends_with(":jobs") && announced(name)) {
                joined.push_back(std::move(name));
            }
        }
        std::sort(joined.begin(), joined.end());
        std::vector<std::string> missing;
        std::set_difference(named.begin(), named.end(), joined.begin(), joined.end(), std::back_inserter(missing));
        if (missing.empty() && (!any || !joined.empty())) {
            break;
        }
        if (clock_type::now() >= give_up || control_.stopping()) {
            std::string names;
            for (const auto& m : missing) {
                names += (names.empty() ? "" : ", ") + m;
            }
            throw std::runtime_error(fmt::format(
                "{} within {} s (run.host_timeout_s): start `maf host --redis {} --name NAME` on each machine",
                missing.empty() ? "no host joined" : "these hosts did not join: " + names, ex_.run.host_timeout_s,
                hosts_meet_->describe()));
        }
        std::this_thread::sleep_for(100ms);
    }
    std::size_t next_any = 0;
    for (const auto& p : ex_.processes) {
        if (!p.host.empty()) {
            host_named(p.host == "*" ? joined[next_any++ % joined.size()] : p.host).processes.push_back(&p);
        }
    }
    std::filesystem::create_directories(dir_ / "hosts");
    for (auto& [name, h] : hosts_) {
        h.log.open(path_under(dir_ / "hosts", name + ".log"), std::ios::app);
        send(h);
    }
    next_poll_ = clock_type::now();
    poll();
}

void remote_hosts::send(host& h) {
    json names = json::array();
    for (const auto* p : h.processes) {
        names.push_back(p->name);
    }
    json config = ex_.document;  // as config.json has it: the run directory is the root's
    config["run"].erase("out");
    const json job{{"run_id", run_id_},       {"config", config},           {"processes", names},
                   {"log_level", log_level_}, {"experiment", ex_.run.name}, {"job_id", random_hex(job_id_bytes)},
                   {"issued", wall_seconds()}};
    const std::string body = job.dump();
    if (body.size() > max_job_bytes) {
        throw std::runtime_error(
            fmt::format("the job for host {} is {}, and a host takes at most {}: make the "
                        "experiment smaller (entries with \"count\", not one per drone)",
                        h.name, format_bytes(body.size()), format_bytes(max_job_bytes)));
    }
    hosts_meet_->push(jobs_key(h.name), key_->sign("job", h.name, body), heartbeat_ttl * 5);
    log_.info("host {} runs {}", h.name, describe(h.processes));
}

void remote_hosts::poll() {
    if (!hosts_meet_ || clock_type::now() < next_poll_) {
        return;
    }
    next_poll_ = clock_type::now() + 250ms;
    try {
        run_meet_->put(root_key, "1", heartbeat_ttl);
        collect_logs();
        handle_events();
        check_heartbeats();
    } catch (const communicator_error& e) {
        control_.fail("the hosts' supervision", e.what());
    }
}

void remote_hosts::collect_logs() {
    for (auto& [name, h] : hosts_) {
        // Chunks of lines; each pop takes what arrived since the last poll.
        for (const auto& chunk : run_meet_->pop(log_key(name), 1000)) {
            h.log << chunk;
        }
        h.log.flush();
    }
}

void remote_hosts::handle_events() {
    for (const auto& text : run_meet_->pop(events_key, 1000)) {
        const json event = json::parse(text, nullptr, false);
        if (!event.is_object() || !event.contains("host")) {
            continue;
        }
        const auto known = hosts_.find(event.value("host", ""));
        if (known == hosts_.end()) {
            continue;  // not a host of this run's
        }
        auto& h = known->second;
        if (event.value("kind", "") == "done") {
            h.done = true;
        } else if (!control_.stopping()) {
            control_.fail(fmt::format("host {}", h.name), event.value("reason", std::string("an unknown failure")));
        }
    }
}

void remote_hosts::check_heartbeats() {
    for (auto& [name, h] : hosts_) {
        if (h.done || h.silent || control_.stopping()) {
            continue;
        }
        if (announced(name)) {
            continue;
        }
        h.silent = true;
        const bool may_restart = std::all_of(h.processes.begin(), h.processes.end(), [&](const auto* p) {
            return p->restart_on_failure && restarts_[p] < p->max_restarts;
        });
        host* other = nullptr;
        for (auto& [n, o] : hosts_) {
            if (&o != &h && !o.silent && !o.done) {
                other = &o;
            }
        }
        if (may_restart && other != nullptr) {
            log_.warn("host {} went silent (no heartbeat for 2 s); restarting {} on host {}", name,
                      describe(h.processes), other->name);
            for (const auto* p : h.processes) {
                ++restarts_[p];
            }
            host moved;
            moved.name = other->name;
            moved.processes = std::exchange(h.processes, {});
            send(moved);
            other->processes.insert(other->processes.end(), moved.processes.begin(), moved.processes.end());
            continue;
        }
        control_.fail(fmt::format("host {}", name),
                      fmt::format("no heartbeat for 2 s (the machine, its `maf host` or the network is down); it "
                                  "ran {}",
                                  describe(h.processes)));
    }
}

void remote_hosts::stop(std::chrono::duration<double> grace) {
    if (!hosts_meet_) {
        return;
    }
    const auto give_up = clock_type::now() + grace + 2s;
    try {
        for (;;) {
            collect_logs();
            handle_events();
            const bool all_done = std::all_of(hosts_.begin(), hosts_.end(), [](const auto& h) {
                return h.second.done || h.second.silent || h.second.processes.empty();
            });
            if (all_done || clock_type::now() >= give_up) {
                break;
            }
            std::this_thread::sleep_for(100ms);
        }
        run_meet_->erase(root_key);
    } catch (const communicator_error& e) {
        log_.warn("could not hear the hosts out: {}", e.what());
    }
    for (const auto& [name, h] : hosts_) {
        if (!h.done && !h.silent && !h.processes.empty()) {
            log_.warn("host {} did not report that its processes ended", name);
        }
    }
}

// ---- the host's side ----

namespace {

/// One run on this host: its directory, its worker processes, where its log was read up to, and the run's
/// communicator (for its stop) and rendezvous (for the root's heartbeat, the reports and the log).
struct host_job {
    std::string run_id;
    std::filesystem::path dir;
    experiment ex;
    run_control control;
    std::unique_ptr<supervisor> workers;
    std::shared_ptr<spdlog::logger> log;
    std::unique_ptr<communicator> comm;
    std::unique_ptr<rendezvous> meet;
    std::uintmax_t log_sent = 0;
    bool reported = false;
    clock_type::time_point root_seen = clock_type::now();
};

class host_loop {
public:
    host_loop(const host_options& options, registry& reg)
        : options_(options),
          reg_(reg),
          key_(job_key::load(options.job_key_file, options.job_key_env,
                             options.job_key_file.empty() ? "--job-key-env" : "--job-key-file")) {}

    int run() {
        log_ = make_logger("host " + options_.name, options_.dir / "host.log", options_.log_level);
        std::tie(meet_comm_, meet_) = meeting("", rendezvous_scope::every_run);
        log_->info("host {} joined {}; runs go to {}", options_.name, meet_->describe(),
                   std::filesystem::absolute(options_.dir).string());
        auto next_beat = clock_type::now();
        while (options_.signal == nullptr || options_.signal->load() == 0) {
            try {
                if (clock_type::now() >= next_beat) {
                    next_beat = clock_type::now() + heartbeat_every;
                    const json info{{"pid", getpid()},
                                    {"cores", std::thread::hardware_concurrency()},
                                    {"jobs", jobs_.size()},
                                    {"time", wall_seconds()}};
                    meet_->put(heartbeat_key(options_.name), key_.sign("host", options_.name, info.dump()),
                               heartbeat_ttl);
                }
                // Waits for a job at most 100 ms, so that heartbeats and the jobs' supervision keep their pace.
                for (const auto& job : meet_->pop(jobs_key(options_.name), 1, 100ms)) {
                    take(job);
                }
                for (auto it = jobs_.begin(); it != jobs_.end();) {
                    it = supervise(**it) ? std::next(it) : jobs_.erase(it);
                }
            } catch (const communicator_error& e) {
                log_->error("{}; trying again in 1 s", e.what());
                std::this_thread::sleep_for(1s);
            }
        }
        log_->info("stopping: ending the processes of {} runs", jobs_.size());
        for (auto& j : jobs_) {
            j->workers->stop(0s);
            report(*j, "failed", fmt::format("host {} was stopped", options_.name));
            finish(*j);
        }
        try {
            meet_->erase(heartbeat_key(options_.name));
        } catch (const communicator_error& e) {
            log_->warn("{}", e.what());
        }
        return exit_ok;
    }

private:
    /// The communicator the host meets roots through, opened, for the run `run_id` (empty: for every run), and
    /// its rendezvous of `scope`.
    std::pair<std::unique_ptr<communicator>, std::unique_ptr<rendezvous>> meeting(const std::string& run_id,
                                                                                  rendezvous_scope scope) {
        auto comm = build_communicator(options_.meet, reg_, {run_id, log_});
        comm->open();
        auto meet = comm->make_rendezvous(scope);
        if (!meet) {
            throw config_error(options_.meet.path, fmt::format("{} has no rendezvous: hosts cannot meet through it",
                                                               options_.meet.class_name));
        }
        return {std::move(comm), std::move(meet)};
    }

    /// Starts the processes of a job; a job this host cannot run is reported to its root as a failure, and one
    /// that is not a job of a live run signed with the key is refused and logged.
    void take(const std::string& text) {
        json job;
        try {
            job = accepted(text);
        } catch (const std::runtime_error& e) {
            log_->warn("refused a job of {}: {}", format_bytes(text.size()), e.what());
            return;
        }
        auto j = std::make_unique<host_job>();
        j->run_id = job["run_id"].get<std::string>();
        try {
            std::tie(j->comm, j->meet) = meeting(j->run_id, rendezvous_scope::run);
            if (!j->meet->contains(root_key)) {
                log_->warn("refused a job of run {}: the run is not live (its root has no heartbeat)", j->run_id);
                return;
            }
            j->dir = path_under(options_.dir, std::filesystem::path(job["experiment"].get<std::string>()) / j->run_id);
            if (!first_sight(j->dir, job["job_id"].get<std::string>())) {
                log_->warn("refused a job of run {}: job {} was taken already (a replay)", j->run_id,
                           job["job_id"].get<std::string>());
                return;
            }
            start(job, *j);
            jobs_.push_back(std::move(j));
        } catch (const std::exception& e) {  // a config this machine cannot load: a plugin missing, say
            log_->error("cannot run the processes of {}: {}", j->run_id, e.what());
            if (j->meet) {
                push_event(*j->meet, "failed", fmt::format("cannot run its processes: {}", e.what()));
            }
        }
    }

    /// The job in `text` when it is one this host may take: no larger than the cap, signed with the key for this
    /// host, of the shape the root sends, and issued within max_job_age. Throws std::runtime_error saying why not.
    [[nodiscard]] json accepted(const std::string& text) const {
        if (text.size() > max_job_bytes) {
            throw std::runtime_error(fmt::format("larger than the {} a job may be", format_bytes(max_job_bytes)));
        }
        const auto body = key_.open("job", options_.name, text);
        if (!body) {
            throw std::runtime_error(
                fmt::format("it is not signed with this host's job key for host {} (a root "
                            "with another key, or not a root)",
                            options_.name));
        }
        json job;
        try {
            job = parse_json_text(std::string(*body), "the job");
        } catch (const config_error& e) {
            throw std::runtime_error(e.what());
        }
        const auto text_at = [&](const char* field) {
            return job.contains(field) && job[field].is_string() ? job[field].get<std::string>() : std::string();
        };
        const json* processes = job.is_object() && job.contains("processes") ? &job["processes"] : nullptr;
        const bool shaped =
            job.is_object() && job.contains("config") && job["config"].is_object() && processes != nullptr &&
            processes->is_array() && !processes->empty() &&
            std::all_of(processes->begin(), processes->end(), [](const json& p) { return p.is_string(); }) &&
            job.contains("issued") && job["issued"].is_number_integer() &&
            text_at("job_id").size() == 2 * job_id_bytes && is_log_level(text_at("log_level"));
        if (!shaped) {
            throw std::runtime_error("it is not a job of maf's (a field is missing or of the wrong type)");
        }
        if (!is_plain_name(text_at("experiment")) || !is_plain_name(text_at("run_id"), longest_run_id)) {
            throw std::runtime_error(fmt::format("its experiment \"{}\" or run \"{}\" is not a plain name",
                                                 text_at("experiment"), text_at("run_id")));
        }
        const auto age = std::chrono::seconds(wall_seconds() - job["issued"].get<std::int64_t>());
        if (age > max_job_age || age < -max_job_age) {
            throw std::runtime_error(fmt::format(
                "it was issued {} (a replay, or this machine's clock is off by more than {} s)",
                age.count() > 0 ? fmt::format("{} s ago", age.count()) : fmt::format("{} s ahead", -age.count()),
                max_job_age.count()));
        }
        return job;
    }

    /// Whether job `id` is new to run directory `dir`: the ids taken are kept there, so that a replay is refused
    /// even by a host started again.
    static bool first_sight(const std::filesystem::path& dir, const std::string& id) {
        const auto seen = dir / "jobs-taken";
        std::ifstream in(seen);
        std::string taken;
        for (std::string line; std::getline(in, line);) {
            if (line == id) {
                return false;
            }
            taken += line + '\n';
        }
        std::filesystem::create_directories(dir);
        write_record(seen, taken + id + '\n');
        return true;
    }

    void start(const json& job, host_job& j) {
        const auto config_file = j.dir / "config.json";
        write_record(config_file, job["config"].dump(2) + '\n');
        j.ex = load_experiment(job["config"], config_file, {}, reg_, component_checks::layout_only);
        j.log = make_logger("host " + options_.name, j.dir / "maf.log", options_.log_level);
        j.workers = std::make_unique<supervisor>(options_.executable, j.dir, j.run_id,
                                                 job["log_level"].get<std::string>(), *j.log, j.control);
        for (const auto& name : job["processes"]) {
            const auto p = std::find_if(j.ex.processes.begin(), j.ex.processes.end(),
                                        [&](const auto& s) { return s.name == name.get<std::string>(); });
            if (p == j.ex.processes.end()) {
                j.control.fail(fmt::format("host {}", options_.name), fmt::format("the run has no process {}", name));
                break;
            }
            j.workers->start(*p);
        }
        log_->info("run {}: {} processes in {}", j.run_id, job["processes"].size(), j.dir.string());
    }

    /// One look at a job; false once it has ended.
    bool supervise(host_job& j) {
        const bool stopped = j.comm->stop_requested();
        if (j.meet->contains(root_key)) {
            j.root_seen = clock_type::now();
        }
        forward_log(j);
        const bool root_gone = clock_type::now() - j.root_seen > heartbeat_ttl;
        if (!stopped && !root_gone) {
            j.workers->poll();  // not once the run stops: then its processes end as they should
            if (j.control.failed() && !j.reported) {
                report(j, "failed", j.control.reason());
            }
            return true;
        }
        if (root_gone) {
            log_->warn("the root of {} is silent; stopping its processes", j.dir.string());
        }
        j.workers->stop(std::chrono::duration<double>(j.ex.run.grace_s));
        if (j.control.failed() && !j.reported) {
            report(j, "failed", j.control.reason());
        }
        finish(j);
        return false;
    }

    /// Sends the log's new complete lines.
    void forward_log(host_job& j) {
        std::ifstream in(j.dir / "maf.log", std::ios::binary);
        in.seekg(static_cast<std::streamoff>(j.log_sent));
        std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const auto end = chunk.rfind('\n');
        if (end == std::string::npos) {
            return;
        }
        chunk.resize(end + 1);
        j.log_sent += chunk.size();
        j.meet->push(log_key(options_.name), chunk, report_ttl);
    }

    void report(host_job& j, const std::string& kind, const std::string& reason) {
        j.reported = j.reported || kind == "failed";
        push_event(*j.meet, kind, reason);
    }

    /// Tells the root of a run what became of this host's processes.
    void push_event(rendezvous& run, const std::string& kind, const std::string& reason) {
        const json event{{"host", options_.name}, {"kind", kind}, {"reason", reason}};
        run.push(events_key, event.dump(), report_ttl);
    }

    void finish(host_job& j) {
        try {
            forward_log(j);
            report(j, "done", "");
        } catch (const communicator_error& e) {
            log_->warn("could not report the end of {}: {}", j.dir.string(), e.what());
        }
        log_->info("run in {} ended", j.dir.string());
    }

    const host_options& options_;
    registry& reg_;
    job_key key_;
    std::shared_ptr<spdlog::logger> log_;
    std::unique_ptr<communicator> meet_comm_;
    std::unique_ptr<rendezvous> meet_;
    std::vector<std::unique_ptr<host_job>> jobs_;
};

}  // namespace

int run_host(const host_options& options, registry& reg) {
    host_loop loop(options, reg);  // its key first: a host without one makes nothing
    std::filesystem::create_directories(options.dir);
    return loop.run();
}

}  // namespace maf
