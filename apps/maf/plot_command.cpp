// `maf plot RUN_DIR [--out DIR]`: figures of a recorded run.

#include <iostream>

#include "commands.hpp"
#include "record/plot.hpp"

namespace maf::cli {

void add_plot_command(CLI::App& app, int& status) {
    struct options {
        std::filesystem::path run_dir;
        std::filesystem::path out;
    };
    auto o = std::make_shared<options>();
    auto* plot = app.add_subcommand("plot", "draw a recorded run: trajectories.png/.svg and field contact sheets");
    plot->add_option("run_dir", o->run_dir, "a run directory with positions.csv")
        ->required()
        ->check(CLI::ExistingDirectory);
    plot->add_option("--out", o->out, "where the figures go (default: the run directory)");
    plot->callback([o, &status] {
        const auto figures = record::plot_run(record::read_recording(o->run_dir), o->out.empty() ? o->run_dir : o->out);
        std::cout << figures.dump(2) << '\n';
        status = 0;
    });
}

}  // namespace maf::cli
