#include "crazyflie/cf_drone.hpp"

#include "crazyflie/pilot.hpp"
#include "crazyflie/virtual_crazyflies.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "swarm/motion.hpp"
#include "swarm/readers.hpp"

namespace maf::crazyflie {

namespace {

using namespace std::chrono_literals;

std::size_t index_of(const std::vector<std::string>& names, const std::string& name) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
}

}  // namespace

namespace {

maf::config_keys drone_keys(bool spatial) {
    maf::config_keys keys{
        required_key<std::string>("agent_id", "the drone's URI: radio://0/80/2M/E7E7E7E7E7 or udp://HOST:PORT"),
        key_of<double>("max_vel", 0.35, "speed of every move (m/s, at most 1)"),
        key_of<double>("default_height", 0.55, "the height it takes off to and flies at (m)"),
        key_of<double>("total_time", 600.0, "it lands after this many seconds"),
        key_of<std::vector<std::string>>("log_variables",
                                         {"stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.yaw"},
                                         "the position variables it logs (at most 6 floats; x and y needed)"),
        key_of<double>("log_interval_ms", 100.0, "period of the position log (ms)"),
        key_of<std::string>("required_deck", "deck.bcLighthouse4", "refuse to fly without this deck (empty: none)"),
        key_of<double>("kalman_settle_s", 0.0,
                       "an extra wait after the Kalman reset (s; 2 on firmware without variances)"),
        key_of<double>("estimate_timeout_s", 10.0,
                       "fail the run when the position estimate takes longer to settle (s)"),
        key_of<double>("max_position_variance", 0.001,
                       "the largest kalman.varPX/Y/Z taken for a position fix (m^2; raise it for UWB positioning)"),
        key_of<double>("start_tolerance_m", 0.5, "refuse to take off farther than this from initial_position (m)"),
        key_of<double>("takeoff_battery_v", 3.7, "refuse to take off below this battery voltage (pm.vbat, V)"),
        described_key("geofence", "{x_min, x_max, y_min, y_max}", "the environment's space_limit",
                      "land when the estimate leaves it by more than geofence_margin_m"),
        key_of<double>("geofence_margin_m", 0.3, "how far past the geofence the estimate may go (m)"),
        key_of<int>("group", 0,
                    "the high-level commander's group, 1 to 8, so that broadcasts on a shared channel reach only the "
                    "run's drones (0: none, all broadcasts)"),
        described_key("initial_position", "{x, y}", "none", "where the drone should be before take-off"),
    };
    if (spatial) {
        const auto band = swarm::altitude_band_keys();
        keys.insert(keys.end(), band.begin(), band.end());
    }
    for (const auto& part : {swarm::motion_keys(), swarm::drone_senses::config_keys(spatial)}) {
        keys.insert(keys.end(), part.begin(), part.end());
    }
    return keys;
}

}  // namespace

maf::config_keys cf_drone::config_keys() {
    return drone_keys(false);
}

maf::config_keys cf_drone_3d::config_keys() {
    return drone_keys(true);
}

cf_drone::cf_drone(component_args& args, const swarm::action_table& table)
    : table_(table),
      controller_(args.take_controller<swarm::drone_controller>("a drone controller such as HillClimbingController")),
      uri_(args.config.required<std::string>("agent_id")),
      motion_(table, swarm::read_motion_limits(args.config, args.config.optional<double>("max_vel", 0.35))),
      default_height_(args.config.positive("default_height", 0.55)),
      total_time_s_(args.config.positive("total_time", 600)),
      log_variables_(args.config.optional<std::vector<std::string>>(
          "log_variables", {"stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.yaw"})),
      log_interval_ms_(static_cast<std::uint16_t>(args.config.positive("log_interval_ms", 100))),
      required_deck_(args.config.optional<std::string>("required_deck", "deck.bcLighthouse4")),
      max_position_variance_(args.config.positive("max_position_variance", 0.001)),
      group_(args.config.optional<int>("group", 0)),
      senses_(args, *controller_, table),
      flight_(pilot_settings{uri_, default_height_, args.config.optional<double>("kalman_settle_s", 0.0),
                             args.config.positive("estimate_timeout_s", 10.0), std::nullopt,
                             args.config.positive("start_tolerance_m", 0.5)}) {
    const double max_vel = motion_.limits().max_vel;
    args.config.check(max_vel >= 0 && max_vel <= 1, "max_vel", fmt::format("expected 0 to 1 m/s, found {}", max_vel));
    args.config.check(
        uri_.starts_with("udp://") || uri_.starts_with("radio://"), "agent_id",
        fmt::format("expected the drone's URI (radio://0/80/2M/E7E7E7E7E7 or udp://HOST:PORT), found \"{}\"", uri_));
    x_at_ = index_of(log_variables_, "stateEstimate.x");
    y_at_ = index_of(log_variables_, "stateEstimate.y");
    z_at_ = index_of(log_variables_, "stateEstimate.z");
    yaw_at_ = index_of(log_variables_, "stateEstimate.yaw");
    args.config.check(x_at_ < log_variables_.size() && y_at_ < log_variables_.size(), "log_variables",
                      "must include stateEstimate.x and stateEstimate.y (the position the controller needs)");
    args.config.check(group_ >= 0 && group_ <= 8, "group", fmt::format("expected 0 to 8, found {}", group_));
    pilot_settings& ps = flight_.settings();
    ps.take_off_together = true;
    if (table.dimensions() == 3) {
        ps.altitude_band = swarm::read_altitude_band(args.config);
        args.config.check(ps.altitude_band->first > 0 && ps.altitude_band->first <= default_height_ &&
                              default_height_ <= ps.altitude_band->second,
                          "altitude_band.max",
                          fmt::format("expected 0 < min <= default_height ({} m) <= max, found {} to {}",
                                      default_height_, ps.altitude_band->first, ps.altitude_band->second));
    }
    high_level_s_ = high_level_duration_s(ps);
    ps.takeoff_battery_v = args.config.optional<double>("takeoff_battery_v", 3.7);
    ps.geofence_margin_m = args.config.optional<double>("geofence_margin_m", 0.3);
    args.config.check(ps.geofence_margin_m >= 0, "geofence_margin_m", "expected a distance of 0 m or more");
    if (const json* fence = args.config.raw("geofence")) {
        config_reader g(*fence, args.config.path_of("geofence"));
        swarm::limits l{g.required<double>("x_min"), g.required<double>("x_max"), g.required<double>("y_min"),
                        g.required<double>("y_max")};
        g.finish();
        args.config.check(l.x_min < l.x_max && l.y_min < l.y_max, "geofence",
                          "expected x_min < x_max and y_min < y_max");
        ps.geofence = l;
        geofence_set_ = true;
    }
    if (const json* start = args.config.raw("initial_position")) {
        config_reader p(*start, args.config.path_of("initial_position"));
        flight_.expect_at(swarm::vec2{p.required<double>("x"), p.required<double>("y")});
        p.finish();
    }
    has_z_ = z_at_ < log_variables_.size();
    has_yaw_ = yaw_at_ < log_variables_.size();
    std::size_t bytes = 0;
    for (const auto& v : log_variables_) {
        args.config.check(v.find('.') != std::string::npos, "log_variables",
                          fmt::format("\"{}\" is not group.name", v));
        bytes += 4;  // floats: stateEstimate.*
    }
    args.config.check(bytes <= 26, "log_variables", "at most 6 float variables fit in one log block");
}

cf_drone::fleet::fleet(const std::filesystem::path& run_dir, std::shared_ptr<spdlog::logger> log)
    : log_(std::move(log)), links_(run_dir / "crazyflie_links.csv"), rows_(std::string(links_header) + "\n") {}

cf_drone::fleet::~fleet() {
    try {
        links_.replace(rows_);
    } catch (const record_error& e) {
        fmt::print(stderr, "maf: {}\n", e.what());  // nobody is left to stop: say it
    }
}

double cf_drone::fleet::since_start() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
}

void cf_drone::fleet::report(const std::string& row) {
    const std::lock_guard lock(mutex_);
    rows_ += row;
}

void cf_drone::fleet::add(cf_drone* d) {
    const std::lock_guard lock(mutex_);
    drones_.push_back(d);
}

void cf_drone::fleet::remove(cf_drone* d) {
    const std::lock_guard lock(mutex_);
    drones_.erase(std::remove(drones_.begin(), drones_.end(), d), drones_.end());
}

void cf_drone::fleet::broadcast(const std::vector<cf_drone*>& drones, const char* what,
                                const std::function<packet(const cf_drone&, std::uint8_t)>& command) {
    struct channel {
        std::vector<cf_drone*> drones;
        std::uint8_t mask = 0;
        bool grouped = true;
    };
    std::map<std::string, channel> channels;
    std::size_t alone = 0;
    for (auto* d : drones) {
        const std::string domain = d->client_ ? d->client_->broadcast_domain() : std::string();
        if (domain.empty()) {
            ++alone;  // a UDP link: its pilot's unicast only
            continue;
        }
        auto& c = channels[domain];
        c.drones.push_back(d);
        c.grouped = c.grouped && d->group_ > 0;
        c.mask = static_cast<std::uint8_t>(c.mask | (d->group_ > 0 ? 1U << (d->group_ - 1) : 0U));
    }
    std::vector<std::string> said;
    for (auto& [domain, c] : channels) {
        // One packet per command: drones of one channel flying to other heights get theirs.
        std::set<std::vector<std::uint8_t>> sent;
        for (auto* d : c.drones) {
            const packet p = command(*d, c.grouped ? c.mask : all_groups);
            if (!sent.insert(p.bytes()).second) {
                continue;
            }
            try {
                d->client_->broadcast(p);
            } catch (const link_error& e) {
                log_->warn("{}: {}; its drones get the {} by unicast only", domain, e.what(), what);
            }
        }
        said.push_back(fmt::format("{} ({} drones{})", domain, c.drones.size(),
                                   c.grouped ? fmt::format(", group mask {:#04x}", c.mask) : ""));
    }
    log_->info("{} of {} drones: broadcast on {}{}", what, drones.size(), said.empty() ? "no radio" : "",
               fmt::join(said, ", "));
    if (alone > 0) {
        log_->info("{} of {} drones on links without broadcast: by unicast", what, alone);
    }
}

void cf_drone::fleet::ready() {
    const std::lock_guard lock(mutex_);
    if (took_off_) {
        return;
    }
    for (auto* d : drones_) {
        const std::lock_guard drone(d->mutex_);
        if (d->flight_.phase() != flight_phase::ready) {
            return;  // the last to be ready starts the take-off
        }
    }
    took_off_ = true;
    broadcast(drones_, "take-off", [](const cf_drone& d, std::uint8_t mask) {
        return encode(d.high_level_for(high_level_command::takeoff_2, mask));
    });
    const auto now = std::chrono::steady_clock::now();
    for (auto* d : drones_) {
        const std::lock_guard drone(d->mutex_);
        static_cast<void>(d->flight_.take_off(now));  // its pilot sends the take-off by unicast too
    }
}

void cf_drone::fleet::land_all() {
    const std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    std::vector<cf_drone*> airborne;
    for (auto* d : drones_) {
        if (d->land(now)) {
            airborne.push_back(d);  // its pilot stops its setpoints and sends the landing by unicast too
        }
    }
    if (!airborne.empty()) {
        broadcast(airborne, "landing", [](const cf_drone& d, std::uint8_t mask) {
            return encode(d.high_level_for(high_level_command::land_2, mask));
        });
    }
}

void cf_drone::fleet::emergency_stop(const std::string& why) {
    const std::lock_guard lock(mutex_);
    broadcast(drones_, "emergency stop", [](const cf_drone&, std::uint8_t) { return emergency_stop_request(); });
    for (auto* d : drones_) {
        d->cut_motors(why);
    }
}

cf_drone::~cf_drone() {
    if (fleet_) {
        fleet_->remove(this);
    }
    land();
    if (pilot_.joinable()) {
        pilot_.join();
    }
    // The client's receiver thread runs the log callback, which uses mutex_ and changed_: stop it before
    // they are destroyed (they are declared after the client).
    client_.reset();
}

void cf_drone::init(context& ctx) {
    ctx_ = &ctx;
    log_ = ctx.log_ptr();
    fleet_ = ctx.services().get<fleet>("crazyflie.fleet", [&] {
        auto f = std::make_shared<fleet>(ctx.run_dir(), ctx.log_ptr());
        ctx.services().emergency().listen([w = std::weak_ptr<fleet>(f)](const std::string& why) {
            if (const auto alive = w.lock()) {
                alive->emergency_stop(why);
            }
        });
        return f;
    });
    radios_ = ctx.services().get<radio_pool>("crazyflie.radios", [] { return std::make_shared<radio_pool>(); });
    fleet_->add(this);
    controller_->init(ctx);
    senses_.init(ctx, uri_);
    client_options options;
    options.tocs = ctx.services().get<toc_store>("crazyflie.tocs", [&] {
        return std::make_shared<toc_store>(ctx.run_dir().parent_path().parent_path() / ".toc-cache");
    });
    client_ = std::make_unique<client>(open_link(uri_, *radios_), options);
    // The drones of a run connect at once, each in its pilot's thread: a fleet is up in the time of one drone.
    pilot_ = std::thread([this] { pilot(); });
}

void cf_drone::prepare() {
    client_->connect();
    if (!required_deck_.empty()) {
        if (!deck_present(required_deck_)) {
            throw std::runtime_error(fmt::format(
                "drone {}: {} is not 1, so the deck is missing and the drone cannot know where it is; refusing to "
                "take off (attach the deck, or set required_deck to another deck or to \"\")",
                uri_, required_deck_));
        }
    }
    if (table_.dimensions() == 3 && client_->protocol_version() < first_protocol_with_hover) {
        throw std::runtime_error(fmt::format(
            "drone {}: CFDrone3D flies by velocity-world setpoints, which its firmware (CRTP protocol {}) does not "
            "decode: update it to 2025.02 or later (protocol {}), or fly it as a CFDrone2D",
            uri_, client_->protocol_version(), first_protocol_with_hover));
    }
    flight_.arm_before_take_off(client_->protocol_version() >= first_protocol_with_arming);
    if (group_ > 0) {
        if (!client_->has_param("hlCommander.groupmask")) {
            throw std::runtime_error(fmt::format(
                "drone {}: its firmware has no parameter hlCommander.groupmask (firmware 2024.2 and later): update "
                "it, or leave out group",
                uri_));
        }
        client_->write_param("hlCommander.groupmask", 1U << (group_ - 1));
    }
    client_->write_param("kalman.resetEstimation", 1);
    std::this_thread::sleep_for(100ms);
    client_->write_param("kalman.resetEstimation", 0);
    // The pilot takes off once the estimate has settled (estimate_watch): the variances, and with a Lighthouse
    // deck its status, logged together; with them the supervisor's state, which says when an armed drone can fly.
    std::vector<std::string> variances{"kalman.varPX", "kalman.varPY", "kalman.varPZ"};
    variances_logged_ =
        std::all_of(variances.begin(), variances.end(), [&](const auto& v) { return client_->has_log(v); });
    if (variances_logged_) {
        const bool lighthouse = client_->has_log("lighthouse.status") && deck_present("deck.bcLighthouse4");
        if (lighthouse) {
            variances.emplace_back("lighthouse.status");
        }
        // Where each optional variable sits in the block (0: not logged).
        const auto add = [&](const char* name) {
            if (!client_->has_log(name)) {
                return std::size_t{0};
            }
            variances.emplace_back(name);
            return variances.size() - 1;
        };
        const std::size_t supervised = add("supervisor.info");
        const std::size_t vbat = add("pm.vbat");
        const std::size_t power = add("pm.state");
        estimate_ = estimate_watch(max_position_variance_, lighthouse);
        client_->start_log(variances, variance_period_ms,
                           [this, lighthouse, supervised, vbat, power](std::uint32_t, const std::vector<double>& v) {
                               const std::lock_guard lock(mutex_);
                               estimate_.add({v[0], v[1], v[2]},
                                             lighthouse ? static_cast<std::uint8_t>(v[3]) : lighthouse_to_estimator);
                               if (supervised != 0) {
                                   supervisor_ = static_cast<std::uint16_t>(v[supervised]);
                               }
                               if (vbat != 0) {
                                   battery_v_ = v[vbat];
                               }
                               if (power != 0) {
                                   power_state_ = static_cast<int>(v[power]);
                               }
                           });
    }
    client_->start_log(log_variables_, log_interval_ms_, [this](std::uint32_t, const std::vector<double>& v) {
        const std::lock_guard lock(mutex_);
        x_ = v[x_at_];
        y_ = v[y_at_];
        z_ = has_z_ ? v[z_at_] : z_;
        yaw_deg_ = has_yaw_ ? v[yaw_at_] : yaw_deg_;
        last_log_ = std::chrono::steady_clock::now();
        if (position_logs_++ == 0) {
            first_log_ = last_log_;
            connected_s_ = fleet_->since_start();
        }
        estimated_ = true;
        changed_.notify_all();
    });
    {
        std::unique_lock lock(mutex_);
        if (!changed_.wait_for(lock, 3s, [this] { return estimated_; })) {
            throw link_error(fmt::format("drone {}: no position logged within 3 s of starting the log", uri_));
        }
    }
    log_->info("drone {}: Kalman estimate reset; taking off to {} m once it has settled{}", uri_, default_height_,
               variances_logged_ ? "" : " (no kalman.varP* to log: after a fixed 2 s)");
}

void cf_drone::arm() {
    // A Bolt or a 2.1 Brushless spins its motors only once armed (from firmware 2023.06, through the platform port
    // before protocol 12); a brushed Crazyflie says yes anyway.
    const auto armed = client_->arm(true);
    if (!armed.success || !armed.armed) {
        throw std::runtime_error(fmt::format(
            "drone {}: the supervisor refused to arm the motors (a Bolt or 2.1 Brushless needs it): check the "
            "battery, that the drone is level and not tumbled, and its console; not taking off",
            uri_));
    }
}

high_level cf_drone::high_level_for(std::uint8_t command, std::uint8_t mask) const {
    const double height = command == high_level_command::takeoff_2 ? default_height_ : landing_height;
    return high_level{command, mask, static_cast<float>(height), 0, true, static_cast<float>(high_level_s_)};
}

bool cf_drone::command_high_level(std::uint8_t command) {
    std::string refused;
    try {
        // 1: the broadcast got there first (a take-off under way, a landing planned)
        if (const auto r = client_->command(high_level_for(command, all_groups)); r > 1) {
            refused = fmt::format("it answered {}{}", r, r == 16 ? " (EBUSY: its supervisor blocks it)" : "");
        }
    } catch (const link_error& e) {
        refused = e.what();
    }
    if (refused.empty()) {
        return true;
    }
    const std::lock_guard lock(mutex_);
    flight_.high_level_refused();
    log_->warn("drone {}: the high-level {} did not take ({}): flying it by setpoints", uri_,
               command == high_level_command::takeoff_2 ? "take-off" : "landing", refused);
    return false;
}

bool cf_drone::deck_present(const std::string& deck) {
    return client_->has_param(deck) && client_->read_param(deck) == 1;
}

void cf_drone::pilot() {
    try {
        prepare();
        auto next = std::chrono::steady_clock::now();
        {
            // The estimate settles on the ground (in the pilot's thread, so that a fleet settles at once).
            const std::lock_guard lock(mutex_);
            prepared_ = true;
            flight_.start(next, variances_logged_);
        }
        for (;;) {
            next += pilot_machine::period;
            std::this_thread::sleep_until(next);
            pilot_order order;
            {
                const std::lock_guard lock(mutex_);
                const telemetry now{x_,
                                    y_,
                                    z_,
                                    yaw_deg_,
                                    client_->last_heard(),
                                    variances_logged_ ? estimate_.problem() : std::string{},
                                    supervisor_,
                                    battery_v_,
                                    power_state_,
                                    command_vx_,
                                    command_vy_,
                                    command_vz_};
                order = flight_.tick(std::chrono::steady_clock::now(), now);
                if (landing_s_ < 0 &&
                    (flight_.phase() == flight_phase::landing || order.what == pilot_order::kind::landed)) {
                    landing_s_ = fleet_->since_start();
                }
                if (order.what == pilot_order::kind::landed) {
                    landed_s_ = fleet_->since_start();
                }
            }
            if (!client_->revive_logs().empty() && log_) {
                log_->warn(
                    "drone {}: no log data for over {} ms (the firmware deletes its log blocks after a second "
                    "without a packet): created them again",
                    uri_, client::log_silence.count());
            }
            for (const auto& text : order.safety) {
                ctx_->note(text);  // the log and the run's summary
            }
            for (const auto& [level, text] : order.notes) {
                if (log_) {
                    log_->log(level, "{}", text);
                }
            }
            switch (order.what) {
                case pilot_order::kind::nothing:
                    break;
                case pilot_order::kind::arm:
                    arm();
                    break;
                case pilot_order::kind::ready:
                    client_->send(notify_setpoint_stop(0));  // the high-level commander's priority, for the take-off
                    fleet_->ready();
                    break;
                case pilot_order::kind::take_off:
                    note_airborne();
                    static_cast<void>(command_high_level(high_level_command::takeoff_2));
                    break;
                case pilot_order::kind::land:
                    // The landing first, the priority once it is under way: between them the last setpoint still
                    // holds the drone, where the other way round the idle commander would cut the motors.
                    if (command_high_level(high_level_command::land_2)) {
                        client_->send(notify_setpoint_stop(0));
                    }
                    break;
                case pilot_order::kind::hand_over:
                    client_->send(notify_setpoint_stop(0));
                    break;
                case pilot_order::kind::hover:
                    note_airborne();
                    client_->send(encode(
                        hover_setpoint(client_->protocol_version(), order.vx, order.vy, order.yaw_rate, order.z)));
                    break;
                case pilot_order::kind::velocity:
                    note_airborne();
                    client_->send(
                        encode(setpoint{setpoint_type::velocity_world, order.vx, order.vy, order.vz, order.yaw_rate}));
                    break;
                case pilot_order::kind::motors_off:
                    client_->send(encode(setpoint{}));
                    client_->send(notify_setpoint_stop(0));
                    break;
                case pilot_order::kind::landed:
                    if (client_->protocol_version() >= first_protocol_with_arming) {
                        // disarmed on the ground, no answer awaited
                        client_->send(arming_request(false, client_->protocol_version()));
                    }
                    changed_.notify_all();
                    return;
                case pilot_order::kind::never_flew:
                    return;
            }
        }
    } catch (...) {
        // Carried to the agent's next step, which fails the run; the drone is no longer commanded, so the
        // firmware's watchdog levels it out and then stops it.
        const std::lock_guard lock(mutex_);
        if (!cancelled_) {  // a connect the run's end cut short is no error
            pilot_error_ = std::current_exception();
        }
        flight_.abandon();
        changed_.notify_all();
    }
}

void cf_drone::cancel_connect() {
    if (!prepared_ && client_) {
        cancelled_ = true;  // still connecting: stop at once rather than wait for the requests to time out
        client_->cancel();
    }
}

void cf_drone::note_airborne() {
    const std::lock_guard lock(mutex_);
    if (airborne_s_ < 0) {
        airborne_s_ = fleet_->since_start();
    }
}

bool cf_drone::land(std::optional<std::chrono::steady_clock::time_point> high_level_from) {
    const std::lock_guard lock(mutex_);
    cancel_connect();
    const bool began = flight_.land(high_level_from);
    if (began && log_) {
        log_->info("drone {}: landing", uri_);
    }
    return began;
}

void cf_drone::cut_motors(const std::string& why) {
    {
        const std::lock_guard lock(mutex_);
        cancel_connect();
        flight_.abandon();
    }
    try {
        if (client_) {
            client_->send(emergency_stop_request());
        }
    } catch (const std::exception& e) {
        if (log_) {
            log_->warn("drone {}: the emergency stop by unicast failed ({}); the broadcast went", uri_, e.what());
        }
    }
    ctx_->note(fmt::format("drone {}: emergency stop ({}): motors cut, locked until it is rebooted", uri_, why));
}

void cf_drone::step(context& ctx, const tick& t) {
    double x = 0;
    double y = 0;
    double z = 0;
    bool located = false;
    {
        const std::lock_guard lock(mutex_);
        if (pilot_error_) {
            std::rethrow_exception(pilot_error_);
        }
        located = estimated_;
        if (!geofence_set_ && std::isfinite(senses_.arena().x_min) && std::isfinite(senses_.arena().x_max) &&
            std::isfinite(senses_.arena().y_min) && std::isfinite(senses_.arena().y_max)) {
            flight_.settings().geofence = senses_.arena();  // the environment's walls, as last perceived
        }
        x = x_;
        y = y_;
        z = z_;
    }
    if (t.seconds() >= total_time_s_) {
        land();
    }
    if (!located) {
        return;  // still connecting: not in the swarm yet, nothing to perceive or publish
    }
    try {
        senses_.perceive(ctx, {x, y, z}, published_at_.value_or(swarm::vec3{NAN, NAN, NAN}));
        const auto seen = senses_.observation({x, y, z});
        controller_->observe(seen);
        const auto [v, action, off_table] = swarm::decide(*controller_, seen, motion_, ctx.period_s());
        {
            const std::lock_guard lock(mutex_);
            command_vx_ = v.x;
            command_vy_ = v.y;
            command_vz_ = v.z;
        }
        swarm::drone_state state;
        state.x = x;
        state.y = y;
        state.z = z;
        state.action = action;
        state.velocity = off_table ? std::optional(v) : std::nullopt;
        senses_.publish(ctx, state);
        published_at_ = swarm::vec3{x, y, z};
    } catch (...) {
        land();  // an error in the agent's own code: down first, then report it
        throw;
    }
}

void cf_drone::shutdown(context& ctx) {
    fleet_->land_all();
    if (pilot_.joinable()) {
        pilot_.join();
    }
    std::string row;
    {
        const std::lock_guard lock(mutex_);
        ctx.log().info("drone {}: {}", uri_, pilot_error_ ? "stopped after an error" : "landed, motors off");
        const double logging_s = std::chrono::duration<double>(last_log_ - first_log_).count();
        const auto when = [](double s) { return s < 0 ? std::string() : fmt::format("{:.2f}", s); };
        row = fmt::format("{},{},{},{},{},{:.2f}\n", uri_, when(connected_s_), when(airborne_s_), when(landing_s_),
                          when(landed_s_), logging_s > 0 ? static_cast<double>(position_logs_ - 1) / logging_s : 0.0);
    }
    fleet_->report(row);  // outside mutex_: land_all takes the fleet's lock, then each drone's
}

void register_classes(registry& r) {
    r.add<cf_drone>("CFDrone2D", "a Crazyflie (radio:// or udp://) flown by a field-modulation controller");
    r.add<cf_drone_3d>("CFDrone3D", "a Crazyflie flown in 3D (27 actions, velocity-world setpoints, an altitude band)");
    r.add<virtual_crazyflies>("VirtualCrazyflies", "virtual Crazyflies on UDP ports for the run, with faults");
}

}  // namespace maf::crazyflie
