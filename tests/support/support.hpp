#pragma once
// Test helpers: temporary directories, child processes (the real maf binary), a real redis-server.

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace maf::test {

using json = nlohmann::json;

/// Paths the build passes in.
[[nodiscard]] std::filesystem::path maf_binary();
[[nodiscard]] std::filesystem::path example_plugin();
[[nodiscard]] std::filesystem::path source_dir();
/// tests/data: the golden cases and the reference configurations (tests/data/README.md).
[[nodiscard]] std::filesystem::path test_data();

/// How much longer than in a plain build a run needs to do the same work: MAF_TEST_TIME_SCALE (the sanitizer
/// presets set it; 1 when unset). Tests that give a real-time run a fixed time to do something scale it.
[[nodiscard]] double time_scale();

/// A fresh directory, removed with its contents at the end of the test.
class temp_dir {
public:
    temp_dir();
    temp_dir(const temp_dir&) = delete;
    temp_dir& operator=(const temp_dir&) = delete;
    ~temp_dir();
    [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }
    /// Writes `j` to `name` in this directory and returns its path.
    std::filesystem::path write_json(const std::string& name, const json& j) const;

private:
    std::filesystem::path path_;
};

[[nodiscard]] std::string read_file(const std::filesystem::path& file);
/// The lines `file` holds (0 when it does not exist yet).
[[nodiscard]] std::size_t line_count(const std::filesystem::path& file);
/// The rows of a CSV record whose first line must be `header` (else std::runtime_error), split at commas;
/// rows with another number of fields than the header (a last line cut short) are left out.
[[nodiscard]] std::vector<std::vector<std::string>> csv_rows(const std::filesystem::path& file,
                                                             const std::string& header);

/// A child process with its standard output and error captured in files.
class child_process {
public:
    explicit child_process(const std::vector<std::string>& args, const std::filesystem::path& cwd = {});
    child_process(const child_process&) = delete;
    child_process& operator=(const child_process&) = delete;
    ~child_process();  ///< kills the process if it is still running

    [[nodiscard]] pid_t pid() const noexcept { return pid_; }
    void signal(int sig) const;
    /// Waits for the exit; kills it and returns -1 after `timeout`. Returns the wait status.
    int wait(std::chrono::milliseconds timeout = std::chrono::seconds(60));
    [[nodiscard]] bool running();
    [[nodiscard]] std::string out() const { return read_file(out_file_); }
    [[nodiscard]] std::string err() const { return read_file(err_file_); }

private:
    pid_t pid_ = -1;
    temp_dir io_;
    std::filesystem::path out_file_;
    std::filesystem::path err_file_;
};

/// The outcome of running the maf binary to completion.
struct result {
    int exit_code;  ///< -1 when it did not exit normally (killed, timed out)
    std::string out;
    std::string err;
};
/// Runs `command` (a program and its arguments) to completion.
[[nodiscard]] result run_command(const std::vector<std::string>& command, const std::filesystem::path& cwd = {},
                                 std::chrono::milliseconds timeout = std::chrono::seconds(60));
[[nodiscard]] result run_maf(const std::vector<std::string>& args, const std::filesystem::path& cwd = {},
                             std::chrono::milliseconds timeout = std::chrono::seconds(60));

/// Polls `condition` every 20 ms until it holds or `timeout` passes; returns whether it held.
template <class F>
bool eventually(F&& condition, std::chrono::milliseconds timeout = std::chrono::seconds(10));

/// A free TCP port on 127.0.0.1.
[[nodiscard]] int free_port();

/// A real redis-server on 127.0.0.1 (with more of its command-line `options`), stopped at the end of the test.
class redis_server {
public:
    explicit redis_server(int port = 0, const std::vector<std::string>& options = {});
    redis_server(const redis_server&) = delete;
    redis_server& operator=(const redis_server&) = delete;
    ~redis_server();
    [[nodiscard]] int port() const noexcept { return port_; }
    /// Kills the server at once (SIGKILL), as a crash would.
    void kill();
    /// Number of keys in database 0.
    [[nodiscard]] long long key_count() const;

private:
    int port_;
    std::unique_ptr<child_process> process_;
};

/// redis-server's options for the ACL user "maf" that docs/security.md gives (its line, read from the page), with
/// `password`, and the default user off.
[[nodiscard]] std::vector<std::string> redis_acl_options(const std::string& password);

/// The `n` maf worker processes of the root `root`, once all run the worker command (between fork and exec
/// a child still shows the root's command line); empty after 10 s without them.
[[nodiscard]] std::vector<pid_t> worker_processes(pid_t root, std::size_t n);

/// Processes whose parent is `pid`.
[[nodiscard]] std::vector<pid_t> children_of(pid_t pid);
[[nodiscard]] bool process_exists(pid_t pid);

template <class F>
bool eventually(F&& condition, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
        if (condition()) {
            return true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return condition();
}

}  // namespace maf::test
