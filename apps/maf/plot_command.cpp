// `maf plot RUN_DIR [--out DIR]`: figures of a recorded run.

#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "record/plot.hpp"

namespace maf::cli {

int plot_command(const std::filesystem::path& run_dir, const std::filesystem::path& out) {
    static_cast<void>(warn_if_unfinished(run_dir));
    const auto figures = record::plot_run(record::read_recording(run_dir), out.empty() ? run_dir : out);
    for (const auto& s : figures["skipped"]) {
        fmt::print(stderr, "maf plot: warning: no figure of {}: {}\n", s["file"].get<std::string>(),
                   s["reason"].get<std::string>());
    }
    std::cout << figures.dump(2) << '\n';
    return 0;
}

}  // namespace maf::cli
