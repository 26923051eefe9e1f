// `maf train` and `maf eval`: the learning library's loop, with a readable summary.

#include <algorithm>
#include <cmath>
#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "learning/train.hpp"

namespace maf::cli {

int train_command(registry& reg, learning_library& learning, const std::filesystem::path& file,
                  const std::filesystem::path& out, unsigned threads) {
    learning::train_options o;
    o.out = out;
    o.threads = threads;
    install_signal_handlers();
    o.signal = &received_signal();
    const auto summary = learning.api().train(file, o, reg);
    std::cout << summary.dump(2) << '\n';
    if (!summary["finished"].get<bool>()) {
        fmt::print(stderr, "maf train: {}; model.pt, best.pt and summary.json hold what it had learnt\n",
                   summary["stopped"].get<std::string>());
    }
    return 0;
}

namespace {

/// The mean over agents of one per-agent figure of `maf metrics`.
double agents_mean(const nlohmann::json& metrics, const std::string& key) {
    double sum = 0;
    int n = 0;
    for (const auto& [id, a] : metrics["per_agent"].items()) {
        if (a[key].is_number()) {
            sum += a[key].get<double>();
            ++n;
        }
    }
    return n ? sum / n : NAN;
}

/// The largest over agents of one per-agent figure.
double agents_max(const nlohmann::json& metrics, const std::string& key) {
    double out = NAN;
    for (const auto& [id, a] : metrics["per_agent"].items()) {
        if (a[key].is_number()) {
            out = std::isnan(out) ? a[key].get<double>() : std::max(out, a[key].get<double>());
        }
    }
    return out;
}

}  // namespace

int eval_command(registry& reg, learning_library& learning, const std::filesystem::path& model,
                 const std::filesystem::path& experiment, const learning::eval_options& options, bool as_json) {
    const auto sides = learning.api().evaluate(model, experiment, options, reg);
    if (as_json) {
        std::cout << sides.dump(2) << '\n';
        return 0;
    }
    const auto& a = sides["as_written"];
    const bool actor = sides.contains("actor");
    const auto& b = sides[actor ? "actor" : "dqn"];
    const auto min_pair = [](const nlohmann::json& m) {
        return m["min_pairwise_distance"].is_object() ? m["min_pairwise_distance"]["distance_m"].get<double>() : NAN;
    };
    fmt::print("{:<42} {:>14} {:>14}\n", fmt::format("{} ({:g} s)", experiment.stem().string(), options.duration_s),
               "as written", actor ? "actor" : "DQN");
    fmt::print("{:<42} {:>14.3f} {:>14.3f}\n", "minimum pair distance (m)", min_pair(a), min_pair(b));
    fmt::print("{:<42} {:>14} {:>14}\n", "steps outside the limits", a["steps_outside_limits"].dump(),
               b["steps_outside_limits"].dump());
    fmt::print("{:<42} {:>14.3f} {:>14.3f}\n", "mean distance to nearest point of interest (m)",
               agents_mean(a, "mean_distance_to_nearest_poi_m"), agents_mean(b, "mean_distance_to_nearest_poi_m"));
    fmt::print("{:<42} {:>14.2f} {:>14.2f}\n", "mean path length (m)", agents_mean(a, "path_length_m"),
               agents_mean(b, "path_length_m"));
    fmt::print("{:<42} {:>14.3f} {:>14.3f}\n", "mean speed (m/s)", agents_mean(a, "mean_speed_mps"),
               agents_mean(b, "mean_speed_mps"));
    fmt::print("{:<42} {:>14.3f} {:>14.3f}\n", "speed spread (m/s)", agents_mean(a, "speed_spread_mps"),
               agents_mean(b, "speed_spread_mps"));
    fmt::print("{:<42} {:>14.2f} {:>14.2f}\n", "largest acceleration (m/s^2)", agents_max(a, "max_acceleration_mps2"),
               agents_max(b, "max_acceleration_mps2"));
    fmt::print("{:<42} {:>14.4f} {:>14.4f}\n", "mean reward per drone-step",
               a["mean_reward_per_drone_step"].get<double>(), b["mean_reward_per_drone_step"].get<double>());
    fmt::print("{:<42} {:>14.2f} {:>14.2f}\n", "reward per drone and episode",
               a["reward_per_drone_and_episode"].get<double>(), b["reward_per_drone_and_episode"].get<double>());
    fmt::print("records: {} and {}\n", a["run"].get<std::string>(), b["run"].get<std::string>());
    return 0;
}

}  // namespace maf::cli
