#include "supervisor.hpp"

#include "maf/errors.hpp"
#include "runtime/launch.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <thread>

#include <fmt/format.h>

namespace maf {

namespace {

using clock_type = std::chrono::steady_clock;

bool abnormal(int status) {
    return !(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

}  // namespace

std::string describe_exit(int status) {
    if (WIFSIGNALED(status)) {
        return fmt::format("was killed by signal {} ({})", WTERMSIG(status), signal_text(WTERMSIG(status)));
    }
    if (WIFEXITED(status)) {
        return WEXITSTATUS(status) == 0 ? "exited" : fmt::format("exited with status {}", WEXITSTATUS(status));
    }
    return fmt::format("ended with wait status {}", status);
}

supervisor::supervisor(const std::filesystem::path& executable, const std::filesystem::path& run_dir,
                       const std::string& run_id, const std::string& log_level, spdlog::logger& log,
                       run_control& control)
    : worker_args_{executable.string(), "worker", "--run-dir",   run_dir.string(),
                   "--run-id",          run_id,   "--log-level", log_level},
      log_(log),
      control_(control) {}

supervisor::~supervisor() {
    stop(std::chrono::seconds(0));
}

void supervisor::start(const process_spec& spec) {
    children_.push_back({&spec});
    launch(children_.back());
}

void supervisor::poll() {
    for (auto& c : children_) {
        int status = 0;
        if (c.pid <= 0 || waitpid(c.pid, &status, WNOHANG) != c.pid) {
            continue;
        }
        const pid_t pid = std::exchange(c.pid, -1);
        if (!abnormal(status)) {
            log_.warn("{} (process {}) exited before the run ended", c.spec->describe(), pid);
        } else if (c.spec->restart_on_failure && c.restarts < c.spec->max_restarts) {
            ++c.restarts;
            log_.warn("{} (process {}) {}; restarting it ({} of {})", c.spec->describe(), pid, describe_exit(status),
                      c.restarts, c.spec->max_restarts);
            launch(c);
        } else {
            fail(c, pid, status);
        }
    }
}

void supervisor::stop(std::chrono::duration<double> grace) {
    using namespace std::chrono_literals;
    const auto give_up = clock_type::now() + grace;
    for (const auto& c : children_) {
        if (c.pid > 0) {
            // sooner than its next look at the stop key; an emergency stop is passed on as one
            kill(c.pid, control_.emergency_stopped() ? SIGQUIT : SIGTERM);
        }
    }
    for (auto& c : children_) {
        while (c.pid > 0) {
            int status = 0;
            if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
                // A child still starting (a restart, say) has no handler yet, and the SIGTERM sent above ends it:
                // that is the stop asked for, not a failure.
                const bool terminated =
                    WIFSIGNALED(status) && (WTERMSIG(status) == SIGTERM || WTERMSIG(status) == SIGQUIT);
                if (abnormal(status) && !terminated) {
                    fail(c, c.pid, status);
                }
                c.pid = -1;
            } else if (clock_type::now() >= give_up) {
                log_.warn("{} (process {}) did not stop within {} s; killing it", c.spec->describe(), c.pid,
                          grace.count());
                control_.fail(c.spec->describe(),
                              fmt::format("its process {} did not stop within {:g} s (run.grace_s) of the stop and was "
                                          "killed; what it had not written is lost",
                                          c.pid, grace.count()));
                kill(-c.pid, SIGKILL);
                waitpid(c.pid, &status, 0);
                c.pid = -1;
            } else {
                std::this_thread::sleep_for(10ms);
            }
        }
    }
}

void supervisor::launch(child& c) {
    auto args = worker_args_;
    args.insert(args.end(), {"--process", c.spec->name});
    c.pid = maf::launch(args);
    log_.info("{} started as process {}", c.spec->describe(), c.pid);
}

void supervisor::fail(const child& c, pid_t pid, int status) {
    control_.fail(c.spec->describe(), fmt::format("its process {} {}", pid, describe_exit(status)));
}

}  // namespace maf
