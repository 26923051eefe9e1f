// `maf metrics RUN_DIR`: figures of a recorded run.

#include <iostream>

#include "commands.hpp"
#include "record/metrics.hpp"

namespace maf::cli {

void add_metrics_command(CLI::App& app, int& status) {
    struct options {
        std::filesystem::path run_dir;
        double threshold = 0.3;
    };
    auto o = std::make_shared<options>();
    auto* metrics = app.add_subcommand("metrics", "figures of a recorded run: distances, encounters, limits, paths");
    metrics->add_option("run_dir", o->run_dir, "a run directory with positions.csv")
        ->required()
        ->check(CLI::ExistingDirectory);
    metrics->add_option("--threshold", o->threshold, "distance below which two agents count as a close encounter (m)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    metrics->callback([o, &status] {
        std::cout << record::run_metrics(o->run_dir, o->threshold).dump(2) << '\n';
        status = 0;
    });
}

}  // namespace maf::cli
