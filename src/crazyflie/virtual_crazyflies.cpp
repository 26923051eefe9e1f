#include "crazyflie/virtual_crazyflies.hpp"

#include <limits>

#include <fmt/format.h>

namespace maf::crazyflie {

using namespace std::chrono_literals;

sim_recorder::sim_recorder(const std::filesystem::path& file)
    : out_(file), rows_("time_s,uri,x,y,z,yaw,flying,locked\n"), written_(std::chrono::steady_clock::now()) {}

sim_recorder::~sim_recorder() {
    const std::lock_guard lock(mutex_);
    write();
    if (error_) {
        fmt::print(stderr, "maf: {}\n", *error_);  // nobody is left to stop: say it
    }
}

void sim_recorder::operator()(const std::string& uri, double t, const true_state& s) {
    const std::lock_guard lock(mutex_);
    if (error_) {
        return;
    }
    rows_ += fmt::format("{:.3f},{},{:.4f},{:.4f},{:.4f},{:.2f},{},{}\n", t, uri, s.x, s.y, s.z, s.yaw_deg,
                         s.flying ? 1 : 0, s.locked ? 1 : 0);
    if (const auto now = std::chrono::steady_clock::now(); now - written_ >= 1s) {  // a killed run loses 1 s
        write();
        written_ = now;
    }
}

virtual_crazyflie::recorder recorder_of(const std::shared_ptr<sim_recorder>& r) {
    return [r](const std::string& uri, double t, const true_state& s) { (*r)(uri, t, s); };
}

std::optional<std::string> sim_recorder::error() const {
    const std::lock_guard lock(mutex_);
    return error_;
}

void sim_recorder::write() {
    if (error_) {
        return;
    }
    try {
        out_.append(rows_);
    } catch (const record_error& e) {
        error_ = e.what();
    }
    rows_.clear();
}

maf::config_keys virtual_crazyflies::config_keys() {
    return {
        key_of<int>("port", 19850, "UDP port of the first drone; the others take the next ones"),
        key_of<unsigned>("count", 5U, "how many drones, 1 to 100"),
        described_key("initial_positions", "an array of {x, y}", "all at the origin", "one start per drone"),
        key_of<double>("loss", 0.0, "probability that a packet is lost, in [0, 1)"),
        key_of<double>("latency_ms", 0.0, "delay of every packet (ms)"),
        key_of<unsigned>("protocol", unsigned{current_protocol},
                         "the firmware's CRTP version (8 rehearses firmware before 2025.02)"),
        described_key("without_deck", "an array of drone indices", "none", "drones without a Lighthouse deck"),
        described_key("unsettled", "an array of drone indices", "none", "drones whose estimate never settles"),
        described_key("needs_arming", "an array of drone indices", "none",
                      "drones whose motors wait to be armed (Bolts, 2.1 Brushless)"),
        described_key("drop_link", "an array of {drone, at_s, for_s}", "none",
                      "links that drop at a time, for a while"),
        key_of<std::string>("radio", "",
                            "a URI such as radio://0/80/2M/E7E7E7E7E7: the drones on a virtual Crazyradio"),
        key_of<std::vector<std::string>>("radios", {},
                                         "URIs of several virtual Crazyradios (radio://0/..., radio://1/...): the "
                                         "drones split over them in equal blocks"),
        described_key("unplug", "an array of {radio, at_s}", "none", "virtual Crazyradios unplugged at a time"),
        described_key("low_battery", "an array of {drone, at_s}", "none",
                      "batteries low from a time on (pm.vbat 3.2 V, pm.state 3; at_s 0: from the start)"),
    };
}

virtual_crazyflies::virtual_crazyflies(component_args& args) : port_(args.config.optional<int>("port", 19850)) {
    auto& c = args.config;
    const auto count = c.optional<unsigned>("count", 5);
    c.check(count >= 1 && count <= 100, "count", fmt::format("expected 1 to 100 drones, found {}", count));
    c.check(port_ > 0 && port_ + static_cast<int>(count) <= 65536, "port", "the drones' ports must lie in 1 to 65535");
    if (const json* list = c.raw("initial_positions")) {
        c.check(list->is_array() && list->size() == count, "initial_positions",
                fmt::format("expected {} positions {{x, y}}", count));
        for (std::size_t i = 0; i < count; ++i) {
            config_reader p((*list)[i], c.path_of("initial_positions") + fmt::format("[{}]", i));
            starts_.push_back({p.required<double>("x"), p.required<double>("y")});
            p.finish();
        }
    } else {
        starts_.assign(count, {0, 0});
    }
    faults_.loss = c.optional<double>("loss", 0);
    c.check(faults_.loss >= 0 && faults_.loss < 1, "loss", "expected a probability in [0, 1)");
    faults_.latency_ms = c.optional<double>("latency_ms", 0);
    const auto protocol = c.optional<unsigned>("protocol", current_protocol);
    c.check(protocol >= 1 && protocol <= 255, "protocol", "expected a CRTP protocol version, 1 to 255");
    faults_.protocol = static_cast<std::uint8_t>(protocol);
    lists_.without_deck = c.optional<std::vector<std::size_t>>("without_deck", {});
    lists_.unsettled = c.optional<std::vector<std::size_t>>("unsettled", {});
    lists_.needs_arming = c.optional<std::vector<std::size_t>>("needs_arming", {});
    if (const json* drops = c.raw("drop_link")) {
        c.check(drops->is_array(), "drop_link", "expected [{\"drone\": index, \"at_s\": seconds}]");
        for (std::size_t i = 0; i < drops->size(); ++i) {
            config_reader d((*drops)[i], c.path_of("drop_link") + fmt::format("[{}]", i));
            drops_.push_back({d.required<std::size_t>("drone"), d.required<double>("at_s"),
                              d.optional<double>("for_s", std::numeric_limits<double>::infinity())});
            d.finish();
        }
    }
    auto uris = c.optional<std::vector<std::string>>("radios", {});
    if (const auto radio = c.optional<std::string>("radio", ""); !radio.empty()) {
        c.check(uris.empty(), "radio", "give either radio or radios, not both");
        uris.push_back(radio);
    }
    const char* key = c.raw("radios") != nullptr ? "radios" : "radio";
    for (const auto& uri : uris) {
        try {
            radios_.push_back(parse_radio_uri(uri));
        } catch (const link_error& e) {
            throw config_error(c.path_of(key), e.what());
        }
        c.check(std::count_if(radios_.begin(), radios_.end(),
                              [&](const radio_address& r) { return r.dongle == radios_.back().dongle; }) == 1,
                key, fmt::format("two radios are dongle {}: give each its own number", radios_.back().dongle));
    }
    for (const auto& r : radios_) {
        c.check(r.address[4] + per_radio(count) <= 256, key,
                "the drones' addresses (the first + 0, 1, ...) must end within one byte");
    }
    if (const json* low = c.raw("low_battery")) {
        c.check(low->is_array(), "low_battery", "expected [{\"drone\": index, \"at_s\": seconds}]");
        for (std::size_t i = 0; i < low->size(); ++i) {
            config_reader l((*low)[i], c.path_of("low_battery") + fmt::format("[{}]", i));
            lists_.low_battery.emplace_back(l.required<std::size_t>("drone"), l.required<double>("at_s"));
            l.finish();
        }
    }
    if (const json* unplugs = c.raw("unplug")) {
        c.check(unplugs->is_array(), "unplug", "expected [{\"radio\": index, \"at_s\": seconds}]");
        for (std::size_t i = 0; i < unplugs->size(); ++i) {
            config_reader u((*unplugs)[i], c.path_of("unplug") + fmt::format("[{}]", i));
            unplugs_.push_back({u.required<std::size_t>("radio"), u.required<double>("at_s")});
            u.finish();
            c.check(unplugs_.back().radio < radios_.size(), "unplug",
                    fmt::format("radio {} of {} radios", unplugs_.back().radio, radios_.size()));
        }
    }
}

std::size_t virtual_crazyflies::per_radio(std::size_t count) const {
    return radios_.empty() ? count : (count + radios_.size() - 1) / radios_.size();
}

std::vector<std::unique_ptr<virtual_crazyflie>> start_virtual_crazyflies(
    int port, const std::vector<swarm::vec2>& starts, const std::vector<faults>& per_drone, std::uint64_t seed,
    const std::shared_ptr<sim_recorder>& recorder) {
    std::vector<std::unique_ptr<virtual_crazyflie>> drones;
    for (std::size_t i = 0; i < starts.size(); ++i) {
        drones.push_back(std::make_unique<virtual_crazyflie>(port + static_cast<int>(i),
                                                             true_state{starts[i].x, starts[i].y, 0, 0},
                                                             per_drone.at(i), seed + i, recorder_of(recorder)));
    }
    return drones;
}

std::vector<faults> drone_faults(const faults& all, std::size_t count, const drone_lists& lists) {
    const auto in = [](const std::vector<std::size_t>& list, std::size_t i) {
        return std::find(list.begin(), list.end(), i) != list.end();
    };
    std::vector<faults> out(count, all);
    for (std::size_t i = 0; i < count; ++i) {
        out[i].lighthouse_deck = !in(lists.without_deck, i);
        out[i].estimate_settles = !in(lists.unsettled, i);
        out[i].needs_arming = in(lists.needs_arming, i);
        for (const auto& [drone, at_s] : lists.low_battery) {
            out[i].low_battery_at_s = drone == i ? at_s : out[i].low_battery_at_s;
        }
    }
    return out;
}

virtual_crazyflies::~virtual_crazyflies() {
    if (!links_) {
        return;
    }
    std::string rows = std::string(links_header) + "\n";
    const auto row = [&](const std::string& uri, const link_figures& f) {
        rows += fmt::format("{},{:.2f},{:.2f},{:.0f},{:.0f},{},{}\n", uri, f.flying_s,
                            f.streamed_s > 0 ? static_cast<double>(f.setpoints) / f.streamed_s : 0.0,
                            f.setpoint_age_p50_ms, f.setpoint_age_p99_ms, f.log_packets, f.broadcasts);
    };
    for (const auto& d : drones_) {
        row(d->uri(), d->figures());
    }
    for (const auto& d : radio_drones_) {
        row(d->uri(), d->figures());
    }
    try {
        links_->replace(rows);
    } catch (const record_error& e) {
        fmt::print(stderr, "maf: {}\n", e.what());  // nobody is left to stop: say it
    }
}

void virtual_crazyflies::init(context& ctx) {
    recorder_ = std::make_shared<sim_recorder>(ctx.run_dir() / "crazyflie_sim.csv");
    links_.emplace(ctx.run_dir() / "crazyflie_sim_links.csv");
    const auto per_drone = drone_faults(faults_, starts_.size(), lists_);
    if (radios_.empty()) {
        drones_ = start_virtual_crazyflies(port_, starts_, per_drone, ctx.seed(), recorder_);
        ctx.log().info("virtual Crazyflies on udp://127.0.0.1:{} to {}", port_,
                       port_ + static_cast<int>(starts_.size()) - 1);
        return;
    }
    // On the radio: virtual Crazyradios in the run's radio pool, through which CFDrone2D's radio:// links go; drone
    // i on radio i / per, at that radio's first address + i % per.
    const std::size_t per = per_radio(starts_.size());
    auto pool = ctx.services().get<radio_pool>("crazyflie.radios", [] { return std::make_shared<radio_pool>(); });
    for (std::size_t r = 0; r < radios_.size(); ++r) {
        std::vector<std::shared_ptr<radio_crazyflie>> drones;
        for (std::size_t i = r * per; i < std::min(starts_.size(), (r + 1) * per); ++i) {
            radio_address a = radios_[r];
            a.address[4] = static_cast<std::uint8_t>(a.address[4] + i % per);
            radio_faults air{faults_.loss};
            for (const auto& d : drops_) {
                if (d.drone == i) {
                    air.dropout_from_s = d.at_s;
                    air.dropout_to_s = d.at_s + d.for_s;
                }
            }
            drones.push_back(std::make_shared<radio_crazyflie>(a, true_state{starts_[i].x, starts_[i].y, 0, 0},
                                                               per_drone[i], air, ctx.seed() + i,
                                                               recorder_of(recorder_)));
        }
        radio_drones_.insert(radio_drones_.end(), drones.begin(), drones.end());
        const std::size_t on_it = drones.size();
        dongles_.push_back(std::make_shared<virtual_crazyradio>(std::move(drones)));
        pool->provide(radios_[r].dongle, dongles_.back());
        ctx.log().info("virtual Crazyflies on a virtual Crazyradio {}, channel {}, {} addresses from {:02X}",
                       radios_[r].dongle, radios_[r].channel, on_it, fmt::join(radios_[r].address, ""));
    }
}

void virtual_crazyflies::step(context& ctx, const tick& t) {
    if (const auto error = recorder_->error()) {
        throw record_error(*error);
    }
    for (auto& u : unplugs_) {
        if (!u.done && t.seconds() >= u.at_s) {
            dongles_.at(u.radio)->unplug();
            u.done = true;
            ctx.log().warn("virtual Crazyradio {} unplugged (fault injection)", radios_[u.radio].dongle);
        }
    }
    for (auto& d : drops_) {  // on the radio the drones drop their links themselves, for `for_s`
        if (!d.done && t.seconds() >= d.at_s && d.drone < drones_.size()) {
            drones_[d.drone]->drop_link();
            d.done = true;
            ctx.log().warn("virtual Crazyflie {}: link dropped (fault injection)", drones_[d.drone]->uri());
        }
    }
}

}  // namespace maf::crazyflie
