#include "hosts.hpp"

#include <unistd.h>

#include <algorithm>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "comm/redis_communicator.hpp"
#include "common.hpp"
#include "maf/record_file.hpp"
#include "supervisor.hpp"

namespace maf {

namespace {

using clock_type = std::chrono::steady_clock;
using namespace std::chrono_literals;

constexpr auto heartbeat_every = 500ms;
constexpr long heartbeat_ttl_ms = 2000;  // a host or root silent this long is gone

std::string heartbeat_key(const std::string& ns, const std::string& host) {
    return fmt::format("{}:hosts:{}", ns, host);
}
std::string jobs_key(const std::string& ns, const std::string& host) {
    return heartbeat_key(ns, host) + ":jobs";
}
std::string events_key(const std::string& prefix) {
    return prefix + ":host-events";
}
std::string log_key(const std::string& prefix, const std::string& host) {
    return fmt::format("{}:host-log:{}", prefix, host);
}
std::string root_key(const std::string& prefix) {
    return prefix + ":root";
}

std::string reply_text(const redisReply* r) {
    return r != nullptr && (r->type == REDIS_REPLY_STRING || r->type == REDIS_REPLY_STATUS)
               ? std::string(r->str, r->len)
               : std::string();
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

remote_hosts::remote_hosts(const experiment& ex, const std::vector<communicator*>& comms, std::filesystem::path run_dir,
                           spdlog::logger& log, run_control& control)
    : ex_(ex), dir_(std::move(run_dir)), log_(log), control_(control) {
    for (const auto& p : ex_.processes) {
        if (p.host.empty()) {
            continue;
        }
        if (!conn_) {
            // load_experiment saw to it that it is a RedisCommunicator.
            const auto& redis = dynamic_cast<const redis_communicator&>(*comms.at(p.components.front()->communicator));
            namespace_ = redis.key_namespace();
            prefix_ = redis.prefix();
            run_id_ = prefix_.substr(namespace_.size() + 1);
            conn_ = std::make_unique<redis_connection>(redis.address());
        }
        restarts_[&p] = 0;
    }
}

remote_hosts::~remote_hosts() = default;

remote_hosts::host& remote_hosts::host_named(const std::string& name) {
    auto [at, fresh] = hosts_.try_emplace(name);
    if (fresh) {
        at->second.name = name;
    }
    return at->second;
}

void remote_hosts::start(const std::string& log_level) {
    if (!conn_) {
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
    for (;;) {
        joined.clear();
        std::string cursor = "0";
        do {
            auto r = conn_->run({{"SCAN", cursor, "MATCH", heartbeat_key(namespace_, "*"), "COUNT", "1000"}});
            cursor = reply_text(r[0]->element[0]);
            for (std::size_t i = 0; i < r[0]->element[1]->elements; ++i) {
                const std::string key = reply_text(r[0]->element[1]->element[i]);
                if (!key.ends_with(":jobs")) {
                    joined.push_back(key.substr(heartbeat_key(namespace_, "").size()));
                }
            }
        } while (cursor != "0");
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
                conn_->address().describe()));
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
        h.log.open(dir_ / "hosts" / (name + ".log"), std::ios::app);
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
    const json job{{"run_id", run_id_},  {"prefix", prefix_},       {"config", config},
                   {"processes", names}, {"log_level", log_level_}, {"experiment", ex_.run.name}};
    static_cast<void>(conn_->run({{"RPUSH", jobs_key(namespace_, h.name), job.dump()},
                                  {"PEXPIRE", jobs_key(namespace_, h.name), std::to_string(heartbeat_ttl_ms * 5)}}));
    log_.info("host {} runs {}", h.name, describe(h.processes));
}

void remote_hosts::poll() {
    if (!conn_ || clock_type::now() < next_poll_) {
        return;
    }
    next_poll_ = clock_type::now() + 250ms;
    try {
        static_cast<void>(conn_->run({{"SET", root_key(prefix_), "1", "PX", std::to_string(heartbeat_ttl_ms)}}));
        collect_logs();
        handle_events();
        check_heartbeats();
    } catch (const communicator_error& e) {
        control_.fail("the hosts' supervision", e.what());
    }
}

void remote_hosts::collect_logs() {
    for (auto& [name, h] : hosts_) {
        // Chunks of lines; each LPOP of a count takes what arrived since the last poll.
        auto r = conn_->run({{"LPOP", log_key(prefix_, name), "1000"}});
        if (r[0]->type == REDIS_REPLY_ARRAY) {
            for (std::size_t i = 0; i < r[0]->elements; ++i) {
                h.log << reply_text(r[0]->element[i]);
            }
            h.log.flush();
        }
    }
}

void remote_hosts::handle_events() {
    auto r = conn_->run({{"LPOP", events_key(prefix_), "1000"}});
    if (r[0]->type != REDIS_REPLY_ARRAY) {
        return;
    }
    for (std::size_t i = 0; i < r[0]->elements; ++i) {
        const json event = json::parse(reply_text(r[0]->element[i]), nullptr, false);
        if (!event.is_object() || !event.contains("host")) {
            continue;
        }
        auto& h = host_named(event.value("host", ""));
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
        auto r = conn_->run({{"EXISTS", heartbeat_key(namespace_, name)}});
        if (r[0]->integer > 0) {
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
    if (!conn_) {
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
        static_cast<void>(conn_->run({{"DEL", root_key(prefix_)}}));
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

/// One run on this host: its directory, its worker processes, and where its log was read up to.
struct host_job {
    std::string prefix;
    std::filesystem::path dir;
    experiment ex;
    run_control control;
    std::unique_ptr<supervisor> workers;
    std::shared_ptr<spdlog::logger> log;
    std::uintmax_t log_sent = 0;
    bool reported = false;
    clock_type::time_point root_seen = clock_type::now();
};

class host_loop {
public:
    host_loop(const host_options& options, registry& reg)
        : options_(options),
          reg_(reg),
          conn_(redis_address{options.redis_host, options.redis_port, options.redis_db, options.password_env}) {}

    int run() {
        log_ = make_logger("host " + options_.name, options_.dir / "host.log", options_.log_level);
        log_->info("host {} joined {} (namespace {}); runs go to {}", options_.name, conn_.address().describe(),
                   options_.ns, std::filesystem::absolute(options_.dir).string());
        auto next_beat = clock_type::now();
        while (options_.signal == nullptr || options_.signal->load() == 0) {
            try {
                if (clock_type::now() >= next_beat) {
                    next_beat = clock_type::now() + heartbeat_every;
                    const json info{
                        {"pid", getpid()}, {"cores", std::thread::hardware_concurrency()}, {"jobs", jobs_.size()}};
                    static_cast<void>(conn_.run({{"SET", heartbeat_key(options_.ns, options_.name), info.dump(), "PX",
                                                  std::to_string(heartbeat_ttl_ms)}}));
                }
                // Waits for a job at most 100 ms, so that heartbeats and the jobs' supervision keep their pace.
                auto r = conn_.run({{"BLPOP", jobs_key(options_.ns, options_.name), "0.1"}});
                if (r[0]->type == REDIS_REPLY_ARRAY && r[0]->elements == 2) {
                    take(reply_text(r[0]->element[1]));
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
            static_cast<void>(conn_.run({{"DEL", heartbeat_key(options_.ns, options_.name)}}));
        } catch (const communicator_error& e) {
            log_->warn("{}", e.what());
        }
        return exit_ok;
    }

private:
    /// Starts the processes of a job; a job this host cannot run is reported to its root as a failure.
    void take(const std::string& text) {
        const json job = json::parse(text, nullptr, false);
        if (!job.is_object() || !job.contains("config") || !job.contains("run_id") || !job.contains("prefix")) {
            log_->warn("ignoring a job that is not maf's ({} bytes)", text.size());
            return;
        }
        try {
            start(job);
        } catch (const std::exception& e) {  // a config this machine cannot load: a plugin missing, say
            log_->error("cannot run the processes of {}: {}", job.value("run_id", ""), e.what());
            push_event(job.value("prefix", ""), "failed", fmt::format("cannot run its processes: {}", e.what()));
        }
    }

    void start(const json& job) {
        auto j = std::make_unique<host_job>();
        j->prefix = job.value("prefix", "");
        const std::string run_id = job.value("run_id", "");
        j->dir = options_.dir / job.value("experiment", "run") / run_id;
        std::filesystem::create_directories(j->dir);
        const auto config_file = j->dir / "config.json";
        write_record(config_file, job["config"].dump(2) + '\n');
        j->ex = load_experiment(job["config"], config_file, {}, reg_, component_checks::layout_only);
        j->log = make_logger("host " + options_.name, j->dir / "maf.log", options_.log_level);
        j->workers = std::make_unique<supervisor>(options_.executable, j->dir, run_id, job.value("log_level", "info"),
                                                  *j->log, j->control);
        for (const auto& name : job["processes"]) {
            const auto p = std::find_if(j->ex.processes.begin(), j->ex.processes.end(),
                                        [&](const auto& s) { return s.name == name.get<std::string>(); });
            if (p == j->ex.processes.end()) {
                j->control.fail(fmt::format("host {}", options_.name), fmt::format("the run has no process {}", name));
                break;
            }
            j->workers->start(*p);
        }
        log_->info("run {}: {} processes in {}", run_id, job["processes"].size(), j->dir.string());
        jobs_.push_back(std::move(j));
    }

    /// One look at a job; false once it has ended.
    bool supervise(host_job& j) {
        auto r = conn_.run({{"EXISTS", j.prefix + ":stop"}, {"EXISTS", root_key(j.prefix)}});
        if (r[1]->integer > 0) {
            j.root_seen = clock_type::now();
        }
        forward_log(j);
        const bool root_gone = clock_type::now() - j.root_seen > std::chrono::milliseconds(heartbeat_ttl_ms);
        if (r[0]->integer == 0 && !root_gone) {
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
        static_cast<void>(conn_.run({{"RPUSH", log_key(j.prefix, options_.name), chunk},
                                     {"PEXPIRE", log_key(j.prefix, options_.name), "60000"}}));
    }

    void report(host_job& j, const std::string& kind, const std::string& reason) {
        j.reported = j.reported || kind == "failed";
        push_event(j.prefix, kind, reason);
    }

    /// Tells the root of the run at `prefix` what became of this host's processes.
    void push_event(const std::string& prefix, const std::string& kind, const std::string& reason) {
        const json event{{"host", options_.name}, {"kind", kind}, {"reason", reason}};
        static_cast<void>(
            conn_.run({{"RPUSH", events_key(prefix), event.dump()}, {"PEXPIRE", events_key(prefix), "60000"}}));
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
    redis_connection conn_;
    std::shared_ptr<spdlog::logger> log_;
    std::vector<std::unique_ptr<host_job>> jobs_;
};

}  // namespace

int run_host(const host_options& options, registry& reg) {
    std::filesystem::create_directories(options.dir);
    host_loop loop(options, reg);
    return loop.run();
}

}  // namespace maf
