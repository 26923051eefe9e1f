#pragma once
// The texts of the system's error numbers and signals, for messages, safe from any thread (strerror and
// strsignal share a static buffer).

#include <cstring>
#include <string>
#include <system_error>

namespace maf {

/// What `errno` value `error` means, as strerror says it ("No such file or directory").
[[nodiscard]] inline std::string errno_text(int error) {
    return std::generic_category().message(error);
}

/// What signal `sig` is, as strsignal says it ("Terminated").
[[nodiscard]] inline std::string signal_text(int sig) {
    const char* description = sigdescr_np(sig);
    return description != nullptr ? description : "signal " + std::to_string(sig);
}

}  // namespace maf
