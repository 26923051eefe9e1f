#pragma once
// Timing for progress lines and benchmarks, shared by the commands (sweeps, training, `maf bench`).

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include <fmt/format.h>

namespace maf {

/// "1:02:03": a duration in seconds as hours, minutes and seconds (negative counts as 0).
[[nodiscard]] inline std::string hms(double seconds) {
    const auto s = static_cast<long>(std::max(0.0, seconds));
    return fmt::format("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60);
}

/// Seconds since `start` on the steady clock.
[[nodiscard]] inline double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The median over `repetitions` timings of `f()`, in seconds: the figure benchmarks report on a noisy machine.
template <class F>
[[nodiscard]] double median_seconds(int repetitions, F&& f) {
    std::vector<double> times;
    for (int r = 0; r < std::max(1, repetitions); ++r) {
        const auto start = std::chrono::steady_clock::now();
        f();
        times.push_back(seconds_since(start));
    }
    std::nth_element(times.begin(), times.begin() + static_cast<std::ptrdiff_t>(times.size() / 2), times.end());
    return times[times.size() / 2];
}

}  // namespace maf
