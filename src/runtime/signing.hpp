#pragma once
// What a root and its hosts trust each other by: a secret key they share, with which the root signs the jobs it
// sends and the hosts sign their announcements (HMAC-SHA256). docs/security.md says what it protects.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "runtime/experiment.hpp"

namespace maf {

/// The job key: a secret read from a file or an environment variable, never from Redis or the experiment. A
/// message signed with it is "maf-signed-1 <64 hex digits>\n<body>", the digits the HMAC-SHA256 of
/// "<purpose>\n<host>\n<body>", so that a job for one host cannot be handed to another.
class job_key {
public:
    /// The key in `file` when it is not empty (trailing white space dropped), else in environment variable `env`.
    /// Throws config_error at `where`, saying how to make one, when there is none, it is shorter than 16 bytes, or
    /// the file can be read by other users.
    [[nodiscard]] static job_key load(const std::filesystem::path& file, const std::string& env,
                                      const std::string& where);

    /// `body`, signed for `purpose` ("job", "host") and host `host`.
    [[nodiscard]] std::string sign(std::string_view purpose, std::string_view host, std::string_view body) const;
    /// The body of `message` when it is signed with this key for `purpose` and `host`; none otherwise.
    [[nodiscard]] std::optional<std::string_view> open(std::string_view purpose, std::string_view host,
                                                       std::string_view message) const;

private:
    explicit job_key(std::string secret) : secret_(std::move(secret)) {}
    [[nodiscard]] std::string mac(std::string_view purpose, std::string_view host, std::string_view body) const;
    std::string secret_;
};

/// The root's job key, where `run` says it is (`run.job_key_file`, else `run.job_key_env`).
[[nodiscard]] job_key load_job_key(const run_settings& run);

/// `bytes` random bytes from the system's generator, in hex (a job's id).
[[nodiscard]] std::string random_hex(std::size_t bytes);

}  // namespace maf
