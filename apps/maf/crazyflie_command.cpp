// `maf crazyflie-sim`: virtual Crazyflies on UDP ports until Ctrl-C.

#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "commands.hpp"
#include "crazyflie/virtual_crazyflies.hpp"
#include "maf/config.hpp"

namespace maf::cli {

int crazyflie_sim_command(const crazyflie_sim_options& o) {
    std::filesystem::create_directories(o.out);
    std::vector<swarm::vec2> starts;
    for (const auto& p : o.positions) {
        double x = 0;
        double y = 0;
        char comma = 0;
        std::istringstream in(p);
        if (!(in >> x >> comma >> y) || comma != ',' || !in.eof() || std::abs(x) > 1e6 || std::abs(y) > 1e6) {
            throw config_error("--positions", fmt::format("expected X,Y in metres (e.g. -0.5,1), found \"{}\"", p));
        }
        starts.push_back({x, y});
    }
    if (!starts.empty() && starts.size() != o.count) {
        throw config_error("--positions", fmt::format("{} positions for {} drones (--count): give one per drone",
                                                      starts.size(), o.count));
    }
    for (std::size_t i = starts.size(); i < o.count; ++i) {
        starts.push_back({0.5 * static_cast<double>(i), 0});  // a row along +x, half a metre apart
    }
    const auto drones = crazyflie::start_virtual_crazyflies(
        o.port, starts,
        crazyflie::drone_faults({o.loss, o.latency_ms, true, static_cast<std::uint8_t>(o.protocol)}, starts.size(),
                                {o.without_deck, o.unsettled, o.needs_arming}),
        0, std::make_shared<crazyflie::sim_recorder>(o.out / "crazyflie_sim.csv"));
    for (std::size_t i = 0; i < drones.size(); ++i) {
        const bool deck = std::find(o.without_deck.begin(), o.without_deck.end(), i) == o.without_deck.end();
        fmt::print("virtual Crazyflie at {} (protocol {}){}\n", drones[i]->uri(), o.protocol,
                   deck ? "" : " (no Lighthouse deck)");
    }
    fmt::print("true states in {}; Ctrl-C stops\n", (o.out / "crazyflie_sim.csv").string());
    std::fflush(stdout);
    wait_for_stop_signal();
    for (const auto& d : drones) {
        if (d->refused() > 0) {
            fmt::print("{}: refused {} datagrams from senders other than its client\n", d->uri(), d->refused());
        }
    }
    return 0;
}

}  // namespace maf::cli
