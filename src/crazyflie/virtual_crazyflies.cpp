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
    if (const auto radio = c.optional<std::string>("radio", ""); !radio.empty()) {
        try {
            radio_ = parse_radio_uri(radio);
        } catch (const link_error& e) {
            throw config_error(c.path_of("radio"), e.what());
        }
        c.check(radio_->address[4] + count <= 256, "radio",
                "the drones' addresses (the first + 0, 1, ...) must end "
                "within one byte");
    }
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
    }
    return out;
}

void virtual_crazyflies::init(context& ctx) {
    recorder_ = std::make_shared<sim_recorder>(ctx.run_dir() / "crazyflie_sim.csv");
    const auto per_drone = drone_faults(faults_, starts_.size(), lists_);
    if (!radio_) {
        drones_ = start_virtual_crazyflies(port_, starts_, per_drone, ctx.seed(), recorder_);
        ctx.log().info("virtual Crazyflies on udp://127.0.0.1:{} to {}", port_,
                       port_ + static_cast<int>(starts_.size()) - 1);
        return;
    }
    // On the radio: a virtual Crazyradio in the run's radio pool, through which CFDrone2D's radio:// links go.
    std::vector<std::shared_ptr<radio_crazyflie>> drones;
    for (std::size_t i = 0; i < starts_.size(); ++i) {
        radio_address a = *radio_;
        a.address[4] = static_cast<std::uint8_t>(a.address[4] + i);
        radio_faults air{faults_.loss};
        for (const auto& d : drops_) {
            if (d.drone == i) {
                air.dropout_from_s = d.at_s;
                air.dropout_to_s = d.at_s + d.for_s;
            }
        }
        drones.push_back(std::make_shared<radio_crazyflie>(a, true_state{starts_[i].x, starts_[i].y, 0, 0},
                                                           per_drone[i], air, ctx.seed() + i, recorder_of(recorder_)));
    }
    radio_drones_ = drones;
    ctx.services()
        .get<radio_pool>("crazyflie.radios", [] { return std::make_shared<radio_pool>(); })
        ->provide(radio_->dongle, std::make_shared<virtual_crazyradio>(std::move(drones)));
    ctx.log().info("virtual Crazyflies on a virtual Crazyradio {}, channel {}, {} addresses from {:02X}",
                   radio_->dongle, radio_->channel, starts_.size(), fmt::join(radio_->address, ""));
}

void virtual_crazyflies::step(context& ctx, const tick& t) {
    if (const auto error = recorder_->error()) {
        throw record_error(*error);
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
