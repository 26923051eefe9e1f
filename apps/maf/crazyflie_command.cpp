// `maf crazyflie-sim`: virtual Crazyflies on UDP ports until Ctrl-C; `maf bench crazyflies`: a swarm of them on
// virtual Crazyradios, flown by CFDrone2D in real time, and what its links achieved.

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "commands.hpp"
#include "crazyflie/cf_drone.hpp"
#include "crazyflie/virtual_crazyflies.hpp"
#include "maf/config.hpp"
#include "record/recording.hpp"

namespace maf::cli {

using nlohmann::json;

namespace {

/// Channel of virtual radio `r` of the benchmark: 80, 90, 100 ... (each radio on its own, as in a lab).
unsigned bench_channel(unsigned r) {
    return 80 + 10 * (r % 3) + r / 3;
}

/// `b.drones` CFDrone2D hill climbers in a grid 0.5 m apart, on `b.radios` virtual Crazyradios; `unplug` radio 1
/// half way through.
json crazyflie_swarm(const crazyflie_bench& b, bool unplug) {
    const auto side = static_cast<unsigned>(std::ceil(std::sqrt(static_cast<double>(b.drones))));
    const double half = 0.25 * (side - 1);
    const unsigned per = (b.drones + b.radios - 1) / b.radios;
    json starts = json::array();
    json agents = json::array();
    json radios = json::array();
    for (unsigned r = 0; r < b.radios; ++r) {
        radios.push_back(fmt::format("radio://{}/{}/2M/E7E7E7E701", r, bench_channel(r)));  // room for 100
    }
    for (unsigned i = 0; i < b.drones; ++i) {
        const unsigned col = i % side;
        const unsigned row = i / side;
        const json at{{"x", -half + 0.5 * col}, {"y", -half + 0.5 * row}};
        starts.push_back(at);
        const unsigned r = i / per;
        agents.push_back(
            {{"class_name", "CFDrone2D"},
             {"params",
              {{"config",
                {{"agent_id", fmt::format("radio://{}/{}/2M/E7E7E7E7{:02X}", r, bench_channel(r), 1 + i % per)},
                 {"initial_position", at}}},
               {"controller", {{"class_name", "HillClimbingController"}}}}}});
    }
    json sims{{"count", b.drones}, {"initial_positions", starts}, {"radios", radios}, {"loss", b.loss}};
    if (unplug) {
        sims["unplug"] = json::array({{{"radio", 1}, {"at_s", b.seconds / 2}}});
    }
    const json area{{"x_min", -half - 1}, {"x_max", half + 1}, {"y_min", -half - 1}, {"y_max", half + 1}};
    return {
        {"run", {{"name", "bench_crazyflies"}, {"duration", b.seconds}}},
        {"environments",
         json::array(
             {{{"class_name", "FieldModulationEnvironment"},
               {"params", {{"config", {{"space_limit", area}, {"modulations", json::array({{{"x", 0}, {"y", 0}}})}}}}}},
              {{"class_name", "VirtualCrazyflies"}, {"params", {{"config", sims}}}}})},
        {"agents", agents}};
}

/// The median and the worst (smallest, or with `largest` the largest) of `v`.
json spread(std::vector<double> v, bool largest) {
    if (v.empty()) {
        return nullptr;
    }
    std::sort(v.begin(), v.end());
    return {{"median", v[v.size() / 2]}, {"worst", largest ? v.back() : v.front()}};
}

/// Columns `at` of every row of `file` (a CSV with `header`), each by the row's first field; empty cells are left
/// out. The file is read once for all of them.
std::vector<std::map<std::string, double>> columns(const std::filesystem::path& file, std::string_view header,
                                                   const std::vector<std::size_t>& at) {
    std::vector<std::map<std::string, double>> out(at.size());
    record::csv_reader in(file, header);
    std::vector<std::string_view> row;
    while (in.next(row)) {
        for (std::size_t k = 0; k < at.size(); ++k) {
            if (!row[at[k]].empty()) {
                out[k][std::string(row[0])] = in.number(row[at[k]], "value");
            }
        }
    }
    return out;
}

/// What one run of the benchmark achieved, from its records.
json crazyflie_figures(const std::filesystem::path& run, int status, bool unplugged) {
    struct drone {
        double airborne = -1;  ///< first time in the air (s since the virtual Crazyflies started)
        bool flying = false, locked = false;
        double z = 0;
    };
    std::map<std::string, drone> drones;
    record::csv_reader sim(run / "crazyflie_sim.csv", "time_s,uri,x,y,z,yaw,flying,locked");
    std::vector<std::string_view> row;
    while (sim.next(row)) {
        auto& d = drones[std::string(row[1])];
        const double t = sim.time(row[0]);
        d.flying = row[6] == "1";
        d.locked = row[7] == "1";
        d.z = sim.number(row[4], "z");
        if (d.flying && d.airborne < 0) {
            d.airborne = t;
        }
    }
    std::vector<double> airborne;
    unsigned landed = 0;
    unsigned never = 0;
    for (const auto& [uri, d] : drones) {
        if (d.airborne < 0) {
            ++never;
        } else {
            airborne.push_back(d.airborne);
        }
        landed += !d.flying && !d.locked && d.z < 0.05 ? 1 : 0;
    }
    const auto sim_links =
        columns(run / "crazyflie_sim_links.csv", crazyflie::virtual_crazyflies::links_header, {2, 4});
    const auto& rates = sim_links[0];
    const auto& ages = sim_links[1];
    const auto links = columns(run / "crazyflie_links.csv", crazyflie::cf_drone::fleet::links_header, {1, 3, 4, 5});
    const auto& connected = links[0];
    const auto& landing = links[1];
    const auto& down = links[2];
    const auto& logs = links[3];
    const auto values = [](const std::map<std::string, double>& m) {
        std::vector<double> v;
        v.reserve(m.size());
        for (const auto& [k, x] : m) {
            v.push_back(x);
        }
        return v;
    };
    // From the first drone told to land to the last one down, of those that landed (an unplugged radio's fall).
    double first_landing = std::numeric_limits<double>::infinity();
    double last_down = 0;
    for (const auto& [uri, t] : down) {
        last_down = std::max(last_down, t);
        first_landing = std::min(first_landing, landing.contains(uri) ? landing.at(uri) : t);
    }
    const json summary = json::parse(std::ifstream(run / "summary.json"), nullptr, false);
    json out{{"exit_status", status},
             {"never_airborne", never},
             {"all_airborne_s",
              airborne.empty() ? json(nullptr) : json(*std::max_element(airborne.begin(), airborne.end()))},
             {"connected_s", spread(values(connected), true)},
             {"setpoints_per_s", spread(values(rates), false)},
             {"setpoint_age_p99_ms", spread(values(ages), true)},
             {"position_logs_per_s", spread(values(logs), false)},
             {"landed", landed},
             {"landing_s", down.empty() ? json(nullptr) : json(last_down - first_landing)}};
    if (unplugged) {
        out["reason"] = summary.is_object() ? summary.value("reason", std::string()) : std::string();
    }
    return out;
}

}  // namespace

int bench_crazyflies(registry& reg, const crazyflie_bench& b) {
    const auto dir = bench_temp_dir();
    json out{{"drones", b.drones}, {"radios", b.radios}, {"loss", b.loss}, {"seconds", b.seconds}};
    // The runs share dir/.toc-cache (beside their run directories): the first downloads the tables of contents.
    for (const auto& [name, unplug] : {std::pair{"uncached", false}, {"cached", false}, {"radio_1_unplugged", true}}) {
        if (unplug && b.radios < 2) {
            continue;
        }
        fmt::print(stderr, "maf bench crazyflies: {} drones on {} radios, {} run ({} s)\n", b.drones, b.radios, name,
                   b.seconds);
        const auto run = dir / "runs" / name;
        const int status = run_in_process(reg, crazyflie_swarm(b, unplug), run);
        out[name] = crazyflie_figures(run, status, unplug);
    }
    std::filesystem::remove_all(dir);
    std::cout << out.dump(2) << '\n';
    return 0;
}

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
                                {o.without_deck, o.unsettled, o.needs_arming, {}}),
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
