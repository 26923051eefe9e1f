// `maf crazyflie-sim`: virtual Crazyflies on UDP ports until Ctrl-C.

#include <fmt/format.h>

#include "commands.hpp"
#include "crazyflie/cf_drone.hpp"

namespace maf::cli {

int crazyflie_sim_command(const crazyflie_sim_options& o) {
    std::filesystem::create_directories(o.out);
    auto recorder = std::make_shared<crazyflie::sim_recorder>(o.out / "crazyflie_sim.csv");
    std::vector<std::unique_ptr<crazyflie::virtual_crazyflie>> drones;
    for (unsigned i = 0; i < o.count; ++i) {
        crazyflie::faults f{o.loss, o.latency_ms,
                            std::find(o.without_deck.begin(), o.without_deck.end(), i) == o.without_deck.end()};
        const double x = 0.5 * static_cast<double>(i);  // a row along +x, half a metre apart
        drones.push_back(std::make_unique<crazyflie::virtual_crazyflie>(
            o.port + static_cast<int>(i), crazyflie::true_state{x, 0, 0, 0}, f, i,
            [recorder](const std::string& uri, double t, const crazyflie::true_state& s) { (*recorder)(uri, t, s); }));
        fmt::print("virtual Crazyflie at {}{}\n", drones.back()->uri(),
                   f.lighthouse_deck ? "" : " (no Lighthouse deck)");
    }
    fmt::print("true states in {}; Ctrl-C stops\n", (o.out / "crazyflie_sim.csv").string());
    std::fflush(stdout);
    wait_for_stop_signal();
    return 0;
}

}  // namespace maf::cli
