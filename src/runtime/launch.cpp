#include "runtime/launch.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <stdexcept>

#include <fmt/format.h>

#include "maf/errors.hpp"

namespace maf {

pid_t launch(const std::vector<std::string>& args, const launch_options& options) {
    if (args.empty()) {
        throw std::invalid_argument("launch: no program");
    }
    std::vector<char*> argv;
    argv.reserve(args.size() + 1);
    for (const auto& a : args) {
        argv.push_back(const_cast<char*>(a.c_str()));  // NOLINT(cppcoreguidelines-pro-type-const-cast): C API
    }
    argv.push_back(nullptr);
    // Opened before the fork: the child only duplicates it (it must not allocate).
    int out = -1;
    if (options.output) {
        out = open(options.output->c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (out < 0) {
            throw std::runtime_error(fmt::format("cannot start {}: cannot write {}: {}", args[0],
                                                 options.output->string(), errno_text(errno)));
        }
    }
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) {
        const int error = errno;
        if (out >= 0) {
            close(out);
        }
        throw std::runtime_error(fmt::format("cannot start {}: {}", args[0], errno_text(error)));
    }
    if (pid == 0) {
        setpgid(0, 0);
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != parent) {
            _exit(1);  // the parent died before the signal was set
        }
        if (out >= 0) {
            dup2(out, STDOUT_FILENO);  // dup2 clears O_CLOEXEC on the copies
            dup2(out, STDERR_FILENO);
        }
        if (options.search_path) {
            execvp(argv[0], argv.data());
        } else {
            execv(argv[0], argv.data());
        }
        _exit(127);
    }
    setpgid(pid, pid);  // also here: the parent may signal the group before the child has run
    if (out >= 0) {
        close(out);
    }
    return pid;
}

}  // namespace maf
