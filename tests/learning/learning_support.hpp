#pragma once
// What the learning tests share: the shipped experiments and `maf eval` through the binary.

#include <gtest/gtest.h>

#include <string>

#include "support.hpp"

namespace maf::test {

inline std::filesystem::path experiment_file(const std::string& name) {
    return source_dir() / "experiments" / name;
}

/// `maf eval MODEL EXPERIMENT --json` for 60 simulated seconds, with the model's exploration `epsilon`.
inline json eval_json(const std::filesystem::path& model, const std::filesystem::path& out, double epsilon,
                      const std::string& experiment = "circle_around_center.json") {
    using namespace std::chrono_literals;
    const auto r = run_maf({"eval", model.string(), experiment_file(experiment).string(), "--json", "--duration", "60",
                            "--epsilon", std::to_string(epsilon), "--out", out.string()},
                           {}, 120s);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(r.out);
}

}  // namespace maf::test
