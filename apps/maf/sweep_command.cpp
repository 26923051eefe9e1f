// `maf sweep SWEEP.json`: the runs of a sweep as parallel maf processes, resumable, with a progress line,
// then sweep.csv and sweep.png (docs/sweeps.md).

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <thread>

#include <fmt/format.h>

#include "commands.hpp"
#include "maf/errors.hpp"
#include "maf/record_file.hpp"
#include "maf/timing.hpp"
#include "record/metrics.hpp"
#include "record/sweep.hpp"
#include "runtime/experiment.hpp"
#include "runtime/launch.hpp"
#include "runtime/runtime.hpp"

namespace maf::cli {

namespace {

using clock_type = std::chrono::steady_clock;
using record::sweep_result;
using record::sweep_run;

/// The parameters of a run, for messages: "agents[*].params.config.max_vel=0.5, seed 2".
std::string describe_run(const record::sweep_spec& s, const sweep_run& r) {
    std::string out;
    for (std::size_t p = 0; p < s.parameters.size(); ++p) {
        out += fmt::format("{}={}, ", s.parameters[p].path, s.combinations[r.combination][p].dump());
    }
    return out + fmt::format("seed {}", r.seed);
}

/// A finished run's result, if `dir` holds one (the run reached its duration and its metrics are written).
std::optional<sweep_result> finished(const std::filesystem::path& dir, const sweep_run& run) {
    std::ifstream in(dir / "sweep_result.json");
    if (!in) {
        return std::nullopt;
    }
    const json j = json::parse(in, nullptr, false);
    if (!j.is_object() || !j.contains("metrics")) {
        return std::nullopt;
    }
    return sweep_result{run, true, "", j.value("wall_s", 0.0), j["metrics"]};
}

/// The last non-empty line of a file (a failed run's reason, from its log).
std::string last_line(const std::filesystem::path& file) {
    std::ifstream in(file);
    std::string line;
    std::string last;
    while (std::getline(in, line)) {
        if (line.find_first_not_of(" \t\r") != std::string::npos) {
            last = line;
        }
    }
    return last;
}

/// Holds `dir` for one sweep at a time: a second `maf sweep` into it would run the same runs and mark the
/// other's half-written ones failed. An flock, so a killed sweep leaves no stale lock.
class folder_lock {
public:
    explicit folder_lock(const std::filesystem::path& dir) : file_(dir / "sweep.lock") {
        fd_ = ::open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd_ < 0) {
            throw std::runtime_error(fmt::format("cannot open {}: {}", file_.string(), errno_text(errno)));
        }
        if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
            ::close(fd_);
            throw std::runtime_error(fmt::format(
                "another maf sweep is running into {}: wait for it to end, or give another --out", dir.string()));
        }
    }
    folder_lock(const folder_lock&) = delete;
    folder_lock& operator=(const folder_lock&) = delete;
    ~folder_lock() { ::close(fd_); }  // releases the lock

private:
    std::filesystem::path file_;
    int fd_ = -1;
};

/// Keeps a copy of the sweep file in `dir`, which holds one sweep: resuming another one into it would mix their
/// rows. The copy is compared as JSON, so reformatting the file is no other sweep.
void claim_folder(const std::filesystem::path& file, const std::filesystem::path& dir) {
    const json sweep = read_json_file(file);
    const auto copy = dir / "sweep.json";
    if (std::filesystem::exists(copy)) {
        json held;
        try {
            held = read_json_file(copy);
        } catch (const config_error& e) {
            throw config_error("", fmt::format("{} is corrupt ({}): it is maf sweep's copy of the sweep file; if the "
                                               "runs in {} are of this sweep, remove it to resume them, or give "
                                               "another --out",
                                               copy.string(), e.what(), dir.string()));
        }
        if (held != sweep) {
            throw config_error(
                "", fmt::format("{} holds another sweep (its sweep.json differs): give another --out", dir.string()));
        }
    }
    write_record(copy, sweep.dump(2) + '\n');
}

struct running {
    std::size_t index;  // into the sweep's runs
    sweep_run run;
    std::filesystem::path dir;
    clock_type::time_point start;
};

}  // namespace

int sweep_command(const std::filesystem::path& file, std::optional<std::filesystem::path> out, unsigned jobs) {
    const record::sweep_spec spec = record::read_sweep(file);
    const std::filesystem::path dir = out ? *out : std::filesystem::path("runs") / "sweeps" / spec.name;
    std::filesystem::create_directories(dir / "runs");
    const folder_lock lock(dir);
    claim_folder(file, dir);
    const auto runs = record::sweep_runs(spec);
    const std::string maf = std::filesystem::read_symlink("/proc/self/exe").string();
    const std::string folder = std::filesystem::absolute(spec.experiment).parent_path().lexically_normal().string();
    if (jobs == 0) {
        jobs = std::max(1U, std::thread::hardware_concurrency());
    }

    std::map<std::size_t, sweep_result> results;  // by run index
    std::vector<std::size_t> todo;
    for (std::size_t i = 0; i < runs.size(); ++i) {
        const auto run_dir = dir / "runs" / runs[i].name;
        if (auto r = finished(run_dir, runs[i])) {
            results.emplace(i, std::move(*r));
        } else {
            std::filesystem::remove_all(run_dir);  // cut short by an earlier interruption: run again
            todo.push_back(i);
        }
    }
    fmt::print(stderr, "maf sweep: {} runs ({} combinations x {} seeds), {} to do, {} already done; {} at a time\n",
               runs.size(), spec.combinations.size(), spec.seeds.size(), todo.size(), results.size(), jobs);
    install_signal_handlers();
    const auto start = clock_type::now();
    const bool tty = isatty(STDERR_FILENO) == 1;
    auto last_report = start;
    std::map<pid_t, running> active;
    std::size_t next = 0;
    std::size_t done_now = 0;
    std::size_t failed = 0;
    const auto report = [&](bool force) {
        const auto now = clock_type::now();
        if (!force && now - last_report < (tty ? std::chrono::milliseconds(250) : std::chrono::seconds(10))) {
            return;
        }
        last_report = now;
        const double elapsed = std::chrono::duration<double>(now - start).count();
        const std::size_t total = results.size();
        const double left =
            done_now > 0 ? elapsed / static_cast<double>(done_now) * static_cast<double>(todo.size() - done_now) : 0;
        constexpr std::size_t bar = 30;
        const std::size_t filled = runs.empty() ? bar : bar * total / runs.size();
        fmt::print(stderr, "{}maf sweep: [{}{}] {}/{} runs, {} failed, elapsed {}, left ~{}{}", tty ? "\r" : "",
                   std::string(filled, '#'), std::string(bar - filled, '.'), total, runs.size(), failed, hms(elapsed),
                   done_now > 0 ? hms(left) : "?", tty ? "  " : "\n");
    };
    while ((next < todo.size() && received_signal().load() == 0) || !active.empty()) {
        while (active.size() < jobs && next < todo.size() && received_signal().load() == 0) {
            const sweep_run& run = runs[todo[next]];
            const auto run_dir = dir / "runs" / run.name;
            json experiment = record::sweep_experiment(spec, run.combination);
            experiment["run"]["folder"] = experiment["run"].value("folder", folder);
            experiment["run"]["name"] = experiment["run"].value("name", plain_name_of(spec.experiment.stem().string()));
            const auto config = dir / "runs" / (run.name + ".json");
            write_record(config, experiment.dump(2) + '\n');
            std::vector<std::string> args{
                maf,       "run",      config.string(), "--out", run_dir.string(), "--seed", std::to_string(run.seed),
                "--clock", spec.clock, "--log-level",   "warn"};
            if (spec.duration_s) {
                args.insert(args.end(), {"--duration", fmt::format("{}", *spec.duration_s)});
            }
            active.emplace(launch(args, {dir / "runs" / (run.name + ".log")}),
                           running{todo[next], run, run_dir, clock_type::now()});
            ++next;
        }
        int status = 0;
        const pid_t pid = waitpid(-1, &status, WNOHANG);
        if (pid <= 0) {
            if (received_signal().load() != 0) {
                for (const auto& [child, unused] : active) {
                    kill(child, SIGINT);  // each stops as maf run does on Ctrl-C; it is run again on resume
                }
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            report(false);
            continue;
        }
        const auto it = active.find(pid);
        if (it == active.end()) {
            continue;
        }
        const running r = it->second;
        active.erase(it);
        const double wall = seconds_since(r.start);
        const std::size_t i = r.index;
        if (received_signal().load() != 0) {  // stopped by the interruption, however it ended: run again on resume
            results.emplace(i, sweep_result{r.run, false, "interrupted", wall, json(), true});
            continue;
        }
        if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
            try {
                json metrics = record::run_metrics(r.dir, spec.threshold_m);
                write_record(r.dir / "sweep_result.json", json{{"wall_s", wall}, {"metrics", metrics}}.dump(2));
                results.emplace(i, sweep_result{r.run, true, "", wall, std::move(metrics)});
            } catch (const std::exception& e) {
                results.emplace(i, sweep_result{r.run, false, e.what(), wall, json()});
            }
        } else {
            const std::string why = last_line(dir / "runs" / (r.run.name + ".log"));
            results.emplace(i, sweep_result{r.run, false, why.empty() ? "it exited abnormally" : why, wall, json()});
        }
        ++done_now;
        if (!results.at(i).ok) {
            ++failed;
            fmt::print(stderr, "{}maf sweep: run {} ({}) failed: {}\n", tty ? "\n" : "", r.run.name,
                       describe_run(spec, r.run), results.at(i).error);
        }
        report(true);
    }
    if (tty) {
        fmt::print(stderr, "\n");
    }
    std::vector<sweep_result> rows;
    rows.reserve(results.size());
    for (auto& [i, r] : results) {
        rows.push_back(std::move(r));
    }
    record::write_sweep_csv(dir / "sweep.csv", spec, rows);
    if (rows.size() == runs.size()) {
        record::write_sweep_plot(dir / "sweep.png", spec, rows);
    }
    if (received_signal().load() != 0) {
        const auto done = std::count_if(rows.begin(), rows.end(), [](const sweep_result& r) { return !r.interrupted; });
        fmt::print(stderr, "maf sweep: interrupted with {} of {} runs done; the same command resumes it\n", done,
                   runs.size());
        return exit_failure;
    }
    std::size_t failures = 0;
    for (const auto& r : rows) {
        failures += r.ok ? 0 : 1;
    }
    fmt::print(stderr, "maf sweep: {} runs, {} failed; {} and {}\n", rows.size(), failures,
               (dir / "sweep.csv").string(), (dir / "sweep.png").string());
    return failures == 0 ? exit_ok : exit_failure;
}

}  // namespace maf::cli
