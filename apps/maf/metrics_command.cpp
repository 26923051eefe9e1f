// `maf metrics RUN_DIR`: figures of a recorded run; `maf compare RUN_A RUN_B`: the gap between two.

#include <iostream>
#include <map>

#include <fmt/format.h>

#include "commands.hpp"
#include "record/compare.hpp"
#include "record/metrics.hpp"
#include "record/recording.hpp"

namespace maf::cli {

std::optional<std::string> warn_if_unfinished(const std::filesystem::path& run_dir) {
    auto reason = record::unfinished_run(run_dir);
    if (reason) {
        fmt::print(stderr, "maf: warning: the run in {} is incomplete ({}): its records may end early\n",
                   run_dir.string(), *reason);
    }
    return reason;
}

int metrics_command(const std::filesystem::path& run_dir, double threshold) {
    const auto unfinished = warn_if_unfinished(run_dir);
    auto metrics = record::run_metrics(run_dir, threshold);
    if (unfinished) {
        metrics["incomplete"] = *unfinished;
    }
    std::cout << metrics.dump(2) << '\n';
    return 0;
}

int compare_command(const std::filesystem::path& a, const std::filesystem::path& b, double max_offset_s,
                    const std::vector<std::string>& pairs, const std::filesystem::path& plot, bool as_json) {
    std::map<std::string, std::string> matched;
    for (const auto& p : pairs) {
        const auto eq = p.find('=');
        if (eq == std::string::npos || eq == 0 || eq + 1 == p.size()) {
            throw config_error("--pair", fmt::format("expected ID_A=ID_B, found \"{}\"", p));
        }
        const auto [id_a, id_b] = std::pair(p.substr(0, eq), p.substr(eq + 1));
        for (const auto& [a_was, b_was] : matched) {
            if (a_was == id_a || b_was == id_b) {
                throw config_error(
                    "--pair", fmt::format("{} and {}={} pair an agent twice: one pair per agent", p, a_was, b_was));
            }
        }
        matched[id_a] = id_b;
    }
    const json c = record::compare_runs(a, b, max_offset_s, matched, plot);
    if (as_json) {
        std::cout << c.dump(2) << '\n';
        return 0;
    }
    const auto num = [](const json& v) { return v.is_number() ? fmt::format("{:.4f}", v.get<double>()) : "-"; };
    fmt::print("A: {}\nB: {}\ntime offset of B: {:+.3f} s (cross-correlation)\n\n", a.string(), b.string(),
               c["offset_s"].get<double>());
    fmt::print("{:<28} {:>8} {:>10} {:>10} {:>10} {:>10}\n", "agent", "samples", "rmse_m", "max_m", "dtw_m",
               "frechet_m");
    for (const auto& [id, f] : c["agents"].items()) {
        fmt::print("{:<28} {:>8} {:>10} {:>10} {:>10} {:>10}\n", id, f.value("samples", 0),
                   num(f.value("rmse_m", json())), num(f.value("max_error_m", json())), num(f.value("dtw_m", json())),
                   num(f.value("frechet_m", json())));
    }
    const json& m = c["mean"];
    fmt::print("{:<28} {:>8} {:>10} {:>10} {:>10} {:>10}\n", "mean", "", num(m["rmse_m"]), num(m["max_error_m"]),
               num(m["dtw_m"]), num(m["frechet_m"]));
    if (c.contains("swarm")) {
        fmt::print("\n{:<28} {:>10} {:>10} {:>12}\n", "swarm", "A", "B", "B - A");
        for (const auto& [key, f] : c["swarm"].items()) {
            fmt::print("{:<28} {:>10} {:>10} {:>12}\n", key, num(f["a"]), num(f["b"]), num(f["difference"]));
        }
    }
    for (const char* side : {"a_only", "b_only"}) {
        if (!c["unmatched"][side].empty()) {
            fmt::print("\nonly in {}: {}\n", side[0] == 'a' ? "A" : "B", c["unmatched"][side].dump());
        }
    }
    if (c.contains("plot")) {
        fmt::print("\noverlay: {}\n", c["plot"].get<std::string>());
    }
    return 0;
}

}  // namespace maf::cli
