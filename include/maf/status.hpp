#pragma once
// What a running experiment says about itself while it runs, for viewers and dashboards.

#include <cstdint>
#include <string>
#include <string_view>

#include "maf/communicator.hpp"

namespace maf {

/// The channel of `run_status`: the root process publishes it under "root" twice a second.
inline constexpr std::string_view status_channel = "maf.status";

/// A run's progress under the real-time clock.
struct run_status {
    static constexpr std::string_view type_name = "maf.RunStatus";
    std::string experiment;
    bool running = true;
    double wall_s = 0;             ///< since the first step
    std::uint64_t components = 0;  ///< stepped by this process
    std::uint64_t steps = 0;       ///< all of its components' steps so far
    std::uint64_t overruns = 0;    ///< steps that ended after the next one was due
};
void to_json(json& j, const run_status& s);
void from_json(const json& j, run_status& s);

}  // namespace maf
