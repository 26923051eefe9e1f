// `maf metrics RUN_DIR`: figures of a recorded run.

#include <iostream>

#include "commands.hpp"
#include "record/metrics.hpp"

namespace maf::cli {

int metrics_command(const std::filesystem::path& run_dir, double threshold) {
    std::cout << record::run_metrics(run_dir, threshold).dump(2) << '\n';
    return 0;
}

}  // namespace maf::cli
