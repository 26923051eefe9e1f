#pragma once
// Starting child processes: the worker processes of a run, a sweep's runs, a benchmark's redis-server.

#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace maf {

struct launch_options {
    std::optional<std::filesystem::path> output;  ///< stdout and stderr go to this file (made or emptied); none: ours
    bool search_path = false;                     ///< `args[0]` is a program name looked up on PATH
};

/// Starts `args` as a child process in a process group of its own (a terminal's Ctrl-C reaches this process
/// only, which stops its children in order) that gets SIGTERM when this process dies, so that none is left
/// behind. Call it from a thread that outlives the child (the main thread): the signal follows the thread that
/// started the child. Throws std::runtime_error naming `args[0]` when no process can be made; one that cannot run
/// the program exits with status 127.
[[nodiscard]] pid_t launch(const std::vector<std::string>& args, const launch_options& options = {});

}  // namespace maf
