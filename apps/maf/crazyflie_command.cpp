// `maf crazyflie-sim`: virtual Crazyflies on UDP ports until Ctrl-C.

#include <fmt/format.h>

#include "commands.hpp"
#include "crazyflie/cf_drone.hpp"

namespace maf::cli {

namespace {

struct crazyflie_sim_options {
    int port = 19850;
    unsigned count = 1;
    std::filesystem::path out = ".";
    double loss = 0;
    double latency_ms = 0;
    std::vector<std::size_t> without_deck;
};

int crazyflie_sim_command(const crazyflie_sim_options& o) {
    std::filesystem::create_directories(o.out);
    std::vector<swarm::vec2> starts;
    for (unsigned i = 0; i < o.count; ++i) {
        starts.push_back({0.5 * static_cast<double>(i), 0});  // a row along +x, half a metre apart
    }
    const auto drones =
        crazyflie::start_virtual_crazyflies(o.port, starts, {o.loss, o.latency_ms, true}, o.without_deck, 0,
                                            std::make_shared<crazyflie::sim_recorder>(o.out / "crazyflie_sim.csv"));
    for (std::size_t i = 0; i < drones.size(); ++i) {
        const bool deck = std::find(o.without_deck.begin(), o.without_deck.end(), i) == o.without_deck.end();
        fmt::print("virtual Crazyflie at {}{}\n", drones[i]->uri(), deck ? "" : " (no Lighthouse deck)");
    }
    fmt::print("true states in {}; Ctrl-C stops\n", (o.out / "crazyflie_sim.csv").string());
    std::fflush(stdout);
    wait_for_stop_signal();
    return 0;
}

}  // namespace

void add_crazyflie_sim_command(CLI::App& app, int& status) {
    auto o = std::make_shared<crazyflie_sim_options>();
    auto* sim = app.add_subcommand("crazyflie-sim", "virtual Crazyflies on UDP ports (udp://127.0.0.1:PORT...)");
    sim->add_option("--port", o->port, "the first drone's port; the others follow")
        ->capture_default_str()
        ->check(CLI::Range(1, 65535));
    sim->add_option("--count", o->count, "number of drones")->capture_default_str()->check(CLI::Range(1U, 100U));
    sim->add_option("--out", o->out, "where crazyflie_sim.csv goes")->capture_default_str();
    sim->add_option("--loss", o->loss, "probability that a datagram is lost, either way")->check(CLI::Range(0.0, 0.99));
    sim->add_option("--latency-ms", o->latency_ms, "delay of every reply")->check(CLI::NonNegativeNumber);
    sim->add_option("--without-deck", o->without_deck, "drones (0, 1, ...) without a Lighthouse deck");
    sim->callback([o, &status] {
        install_signal_handlers();
        status = crazyflie_sim_command(*o);
    });
}

}  // namespace maf::cli
