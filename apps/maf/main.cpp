// The maf command line: one subcommand per file (commands.hpp), the built-in classes from the composition
// root, and the exit statuses of the README (0 done, 1 failed, 2 config or usage error).

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "builtins.hpp"
#include "commands.hpp"
#include "runtime/runtime.hpp"

int main(int argc, char** argv) {
    CLI::App app{
        "maf: a multi-agent framework for collective-intelligence and drone-swarm research.\n"
        "Runs the experiment a JSON file describes, in threads or processes, in real or virtual time.",
        "maf"};
    app.set_version_flag("--version", std::string("maf ") + MAF_VERSION);
    app.require_subcommand(1);

    int status = 0;
    try {
        maf::registry reg;
        maf::register_builtins(reg);
        maf::cli::add_run_commands(app, reg, status);
        maf::cli::add_field_command(app, status);
        maf::cli::add_metrics_command(app, status);
        maf::cli::add_bench_commands(app, reg, status);
        maf::cli::add_view_command(app, status);
        maf::cli::add_plot_command(app, status);
        maf::cli::add_crazyflie_sim_command(app, status);
        try {
            app.parse(argc, argv);
        } catch (const CLI::ParseError& e) {
            const int code = app.exit(e);
            return code == 0 ? 0 : maf::exit_config_error;
        }
        return status;
    } catch (const maf::config_error& e) {
        fmt::print(stderr, "maf: config error: {}\n", e.what());
        return maf::exit_config_error;
    } catch (const std::exception& e) {
        fmt::print(stderr, "maf: error: {}\n", e.what());
        return maf::exit_failure;
    }
}
