#include "crazyflie/virtual_crazyflie.hpp"

#include "maf/errors.hpp"
#include "maf/timing.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace maf::crazyflie {

namespace {

// The minimum TOC of docs/crazyflie-protocol.md (four log variables, two parameters), and the Kalman filter's
// position variances and the Lighthouse system's status, which clients wait on before take-off.
struct toc_entry {
    std::uint8_t type;
    const char* group;
    const char* name;
};
constexpr toc_entry log_toc[] = {{7, "stateEstimate", "x"},   {7, "stateEstimate", "y"},   {7, "stateEstimate", "z"},
                                 {7, "stateEstimate", "yaw"}, {7, "kalman", "varPX"},      {7, "kalman", "varPY"},
                                 {7, "kalman", "varPZ"},      {1, "lighthouse", "status"}, {2, "supervisor", "info"},
                                 {7, "pm", "vbat"},           {4, "pm", "state"}};
constexpr std::uint16_t lighthouse_status_id = 7;
constexpr std::uint16_t supervisor_info_id = 8;
constexpr std::uint16_t vbat_id = 9;
constexpr std::uint16_t power_state_id = 10;
constexpr double charged_v = 4.1;           // a charged battery at rest
constexpr double low_v = 3.2;               // pm.c's low-power state, under load
constexpr double spin_up_s = 0.5;           // the motors of an armed Bolt spin up (ARMING_SPINUP_TIMEOUT_MS: 2 s)
constexpr double preflight_timeout_s = 30;  // PREFLIGHT_TIMEOUT_MS: armed, not flown by then, disarmed
constexpr std::uint8_t first_protocol_with_preflight_timeout = 9;  // firmware 2025.02
constexpr double settle_tau_s = 0.05;  // the position variances fall by e this fast after a reset
constexpr double settled_variance = 1e-5;
constexpr toc_entry param_toc[] = {{0x08 | param_read_only, "deck", "bcLighthouse4"},
                                   {0x08, "kalman", "resetEstimation"},
                                   {0x08, "hlCommander", "groupmask"}};
constexpr std::uint16_t kalman_reset_id = 1;
constexpr std::uint16_t group_mask_id = 2;
constexpr double tau_s = 0.15;       // the first-order response of velocity and height
constexpr double level_out_s = 0.5;  // the firmware's setpoint watchdog
constexpr double lock_s = 2.0;
constexpr double link_timeout_s = 1.0;   // RADIO_ACTIVITY_TIMEOUT_MS: silent this long, the drone is not connected
constexpr double peer_quiet_s = lock_s;  // by then a Crazyflie left alone has locked: the link is free
constexpr std::uint8_t enoent = 2;
constexpr std::uint8_t eexist = 17;
constexpr std::uint8_t enomem = 12;
constexpr std::uint8_t e2big = 7;
constexpr std::uint8_t ebusy = 16;

std::size_t block_bytes(const std::vector<log_entry>& entries) {
    std::size_t bytes = 0;
    for (const auto& e : entries) {
        bytes += log_type_size(e.type);
    }
    return bytes;
}

template <std::size_t N>
std::uint32_t crc_of(const toc_entry (&toc)[N]) {
    std::uint32_t h = 2166136261U;  // FNV-1a over the entries: stable, and changes with the TOC
    for (const auto& e : toc) {
        for (const char* s : {e.group, e.name}) {
            for (; *s != 0; ++s) {
                h = (h ^ static_cast<std::uint8_t>(*s)) * 16777619U;
            }
        }
        h = (h ^ e.type) * 16777619U;
    }
    return h;
}

template <std::size_t N>
std::vector<packet> toc_reply(std::uint8_t port, const toc_entry (&toc)[N], const packet& p) {
    reader r(p.payload, "TOC request");
    const auto command = r.u8();
    if (command == toc_info_v2) {
        return {encode(port, toc_info{static_cast<std::uint16_t>(N), crc_of(toc), 16, 128})};
    }
    if (command == toc_item_v2) {
        const auto id = r.u16();
        if (id >= N) {
            return {writer().u8(toc_item_v2).to(port, 0)};
        }
        return {encode(port, toc_item{id, toc[id].type, toc[id].group, toc[id].name})};
    }
    return {};
}

/// The setpoint types the firmware of `protocol` decodes (of those the model flies): types 8 and 10 came
/// with protocol 9; the legacy hover, 5, stays.
bool knows_setpoint_type(std::uint8_t type, std::uint8_t protocol) {
    switch (type) {
        case setpoint_type::stop:
        case setpoint_type::hover_legacy:
            return true;
        case setpoint_type::velocity_world:
        case setpoint_type::hover:
            return protocol >= first_protocol_with_hover;
        default:
            return false;
    }
}

/// A finite value within +-limit.
bool sane(float v, float limit) {
    return std::isfinite(v) && std::abs(v) <= limit;
}

}  // namespace

crazyflie_model::crazyflie_model(true_state start, bool lighthouse_deck, std::uint8_t protocol, bool settles,
                                 bool needs_arming)
    : state_(start), deck_(lighthouse_deck), protocol_(protocol), settles_(settles), needs_arming_(needs_arming) {}

void crazyflie_model::low_battery_from(double at_s) noexcept {
    low_battery_at_s_ = at_s;
}

double crazyflie_model::log_value(std::uint16_t id) const {
    switch (id) {
        case 0:
            return state_.x;
        case 1:
            return state_.y;
        case 2:
            return state_.z;
        case 3:
            return state_.yaw_deg;
        case lighthouse_status_id:  // sweeps to the estimator (2), or no base station received (0)
            return deck_ && settles_ ? lighthouse_to_estimator : 0;
        case vbat_id:
            return now_s_ >= low_battery_at_s_ ? low_v : charged_v;
        case power_state_id:  // pm.h: 0 battery, 3 low power
            return now_s_ >= low_battery_at_s_ ? 3 : 0;
        case supervisor_info_id: {
            namespace bit = supervisor_info;
            const bool self_armed = !needs_arming_ || protocol_ < first_protocol_with_arming;
            const auto when = [](bool on, std::uint16_t b) { return on ? b : 0U; };
            return when(!armed_ && !state_.flying && !state_.locked, bit::can_arm) |
                   when(armed_ || self_armed, bit::is_armed) | when(self_armed, bit::auto_arm) |
                   when(can_fly(), bit::can_fly) | when(state_.flying, bit::is_flying) |
                   when(state_.locked, bit::is_locked);
        }
        default: {  // kalman.varPX/Y/Z: at the ceiling after a reset, then falling with the measurements; or flat at
                    // the ceiling without any, as kalman_core.c clamps them (MAX_COVARIANCE)
            const double since = now_s_ - reset_s_;
            return settles_ ? settled_variance +
                                  (kalman_variance_ceiling - settled_variance) * std::exp(-since / settle_tau_s)
                            : kalman_variance_ceiling;
        }
    }
}

link_figures crazyflie_model::figures() const {
    link_figures f{flying_s_, setpoints_flying_, 0, 0, log_packets_, streamed_s_};
    std::uint64_t total = 0;
    for (const auto n : setpoint_ages_ms_) {
        total += n;
    }
    std::uint64_t seen = 0;
    for (std::size_t ms = 0; ms < setpoint_ages_ms_.size() && total > 0; ++ms) {
        const auto before = seen;
        seen += setpoint_ages_ms_[ms];
        if (before < total / 2 && seen >= total / 2) {
            f.setpoint_age_p50_ms = static_cast<double>(ms);
        }
        if (before < total * 99 / 100 && seen >= total * 99 / 100) {
            f.setpoint_age_p99_ms = static_cast<double>(ms);
        }
    }
    return f;
}

bool crazyflie_model::request_arming(bool arm, double now_s) {
    // supervisor.c supervisorRequestArming: arming is taken only in the pre-flight-checks-passed state, on the
    // ground and not locked.
    if (arm == armed_) {
        return true;
    }
    if (arm && (state_.flying || state_.locked)) {
        return false;
    }
    armed_ = arm;
    armed_s_ = now_s;
    flown_since_armed_ = false;
    return true;
}

bool crazyflie_model::can_fly() const {
    if (!needs_arming_ || protocol_ < first_protocol_with_arming) {
        return !state_.locked;  // armed by itself
    }
    return armed_ && now_s_ - armed_s_ >= spin_up_s && !state_.locked;
}

std::vector<packet> crazyflie_model::handle_log_settings(const packet& p) {
    const log_request r = decode_log_request(p);
    std::uint8_t error = 0;
    switch (r.command) {
        case log_command::reset:
            blocks_.clear();
            break;
        case log_command::create_v2:
            if (blocks_.contains(r.block)) {
                error = eexist;
            } else if (blocks_.size() >= 16) {
                error = enomem;
            } else {
                for (const auto& e : r.entries) {
                    if (e.id >= std::size(log_toc)) {
                        error = enoent;
                    }
                }
                if (error == 0) {
                    blocks_[r.block].entries = r.entries;
                }
            }
            break;
        case log_command::append_v2:
            if (auto b = blocks_.find(r.block);
                b == blocks_.end() || std::any_of(r.entries.begin(), r.entries.end(),
                                                  [](const log_entry& e) { return e.id >= std::size(log_toc); })) {
                error = enoent;  // no such block, or no such variable
            } else if (block_bytes(b->second.entries) + block_bytes(r.entries) > 26) {
                error = e2big;
            } else {
                b->second.entries.insert(b->second.entries.end(), r.entries.begin(), r.entries.end());
            }
            break;
        case log_command::start:  // cflib's, in 10 ms units
        case log_command::start_v2:
            if (auto b = blocks_.find(r.block); b != blocks_.end() && r.period_ms > 0) {
                b->second.period_s = r.period_ms / 1000.0;
                b->second.next_s = now_s_;
            } else {
                error = enoent;
            }
            break;
        case log_command::stop:
            if (auto b = blocks_.find(r.block); b != blocks_.end()) {
                b->second.period_s = 0;
            } else {
                error = enoent;
            }
            break;
        default:  // remove
            error = blocks_.erase(r.block) == 1 ? 0 : enoent;
    }
    return {encode(log_reply{r.command, r.block, error})};
}

std::vector<packet> crazyflie_model::handle_param(const packet& p) {
    if (p.channel == 0) {
        return toc_reply(ports::param, param_toc, p);
    }
    if (p.channel == 1) {
        const auto id = decode_param_read_request(p);
        if (id >= std::size(param_toc)) {
            return {encode_param_read_reply({id, enoent, {}})};
        }
        const std::uint8_t value = id == 0                 ? (deck_ ? 1 : 0)
                                   : id == kalman_reset_id ? kalman_reset_param_
                                                           : group_mask_;
        return {encode_param_read_reply({id, 0, {value}})};
    }
    if (p.channel == 2) {
        const auto w = decode_param_write(p);
        if (w.id >= std::size(param_toc)) {
            return {writer().u16(w.id).u8(enoent).to(ports::param, 2)};
        }
        if ((param_toc[w.id].type & param_read_only) != 0 || w.value.size() != 1) {
            return {};  // the firmware does not answer writes to read-only parameters
        }
        if (w.id == group_mask_id) {
            group_mask_ = w.value[0];
        } else {
            if (kalman_reset_param_ == 0 && w.value[0] == 1) {
                ++kalman_resets_;
                reset_s_ = now_s_;
            }
            kalman_reset_param_ = w.value[0];
        }
        return {param_write_request(w.id, w.value)};
    }
    return {};
}

std::vector<packet> crazyflie_model::handle(const packet& p, double now_s) {
    heard(now_s);  // any packet, as radiolink.c's lastPacketTick
    try {
        if (p.is_null()) {
            return {packet{ports::link, 3, {}}};
        }
        switch (p.port) {
            case ports::link:
                if (p.channel == 1 && !p.payload.empty() && p.payload[0] == 0) {
                    return {name_reply("Bitcraze Crazyflie")};
                }
                return p.channel == 0 ? std::vector<packet>{p} : std::vector<packet>{};  // ping: echo
            case ports::platform:
                if (p.channel == 1 && !p.payload.empty() && p.payload[0] == 0) {
                    return {protocol_version_reply(protocol_)};
                }
                if (p.channel == 0 && p.payload.size() == 2 && p.payload[0] == 1 &&
                    protocol_ >= first_protocol_with_arming) {  // armSystem, deprecated but still served
                    const bool ok = request_arming(p.payload[1] != 0, now_s);
                    return {writer().u8(1).u8(ok ? 1 : 0).u8(armed_ ? 1 : 0).to(ports::platform, 0)};
                }
                // platformCommandProcess answers every command with the packet as it leaves it: before
                // protocol 6, an arming request comes back unchanged.
                return p.channel == 0 ? std::vector<packet>{p} : std::vector<packet>{};
            case ports::memory:
                if (p.channel == 0 && !p.payload.empty() && p.payload[0] == 1) {
                    return {writer().u8(1).u8(0).to(ports::memory, 0)};
                }
                return {};
            case ports::log:
                if (p.channel == 0) {
                    return toc_reply(ports::log, log_toc, p);
                }
                return p.channel == 1 ? handle_log_settings(p) : std::vector<packet>{};
            case ports::param:
                return handle_param(p);
            case ports::setpoint:
                if (p.channel == 1 && !p.payload.empty() && p.payload[0] == 0) {
                    low_level_ = false;  // notify_setpoint_stop: the high-level commander has the priority again
                    return {};
                }
                if (p.channel == 0 && !p.payload.empty() && !knows_setpoint_type(p.payload[0], protocol_)) {
                    setpoint_ = {};  // crtp_commander_generic.c: an unknown type is a zero setpoint
                } else if (p.channel == 0) {
                    const auto sp = decode_setpoint(p);
                    if (!sane(sp.a, 10) || !sane(sp.b, 10) || !sane(sp.c, 1000) || !sane(sp.d, 10)) {
                        return {};  // NaN, infinity or beyond what a Crazyflie flies: dropped (found by fuzzing)
                    }
                    setpoint_ = sp;
                    setpoints_flying_ += state_.flying ? 1 : 0;
                } else {
                    return {};
                }
                setpoint_s_ = now_s;
                // commander.c: a low-level setpoint outranks the high-level commander, whose planner stops.
                low_level_ = true;
                plan_.what = plan::phase::idle;
                return {};
            case ports::high_level: {
                const auto h = decode_high_level(p);
                if (!sane(h.height, 10) || !sane(h.duration_s, 3600) || !sane(h.yaw, 1000)) {
                    return {};
                }
                // The commander's task answers every command, broadcasts too: the command, then its result.
                return {writer()
                            .u8(h.command)
                            .u8(h.group_mask)
                            .u8(0)
                            .u8(command_high_level(h, now_s))
                            .to(ports::high_level, 0)};
            }
            case ports::localization:
                if (p.channel == 1 && !p.payload.empty() && p.payload[0] == 3) {
                    state_.locked = true;  // the emergency stop: motors off, locked until reboot
                }
                return {};
            case ports::supervisor:
                if (protocol_ >= first_protocol_with_supervisor && p.channel == 1 && p.payload.size() == 2 &&
                    p.payload[0] == 1) {
                    const bool ok = request_arming(p.payload[1] != 0, now_s);
                    return {writer().u8(0x81).u8(ok ? 1 : 0).u8(armed_ ? 1 : 0).to(ports::supervisor, 1)};
                }
                return {};
            default:
                return {};  // commander (RPYT), console: accepted
        }
    } catch (const crtp_error&) {
        return {};  // the firmware drops what it cannot decode
    }
}

std::uint8_t crazyflie_model::command_high_level(const high_level& h, double now_s) {
    // crtpCommanderBlock: the supervisor blocks take-offs and landings of a drone that may not fly.
    const bool blocked = state_.locked || !can_fly();
    const bool takeoff = h.command == high_level_command::takeoff_2;
    if (takeoff || h.command == high_level_command::land_2) {
        if (blocked) {
            return ebusy;
        }
        if (!in_group(h.group_mask, group_mask_)) {
            return 0;
        }
        const auto wanted = takeoff ? plan::phase::flying : plan::phase::landing;
        // planner.c: a take-off only from idle, a landing unless one is under way
        if ((takeoff && plan_.what != plan::phase::idle) || (!takeoff && plan_.what == plan::phase::landing)) {
            return 1;
        }
        plan_ = {wanted, state_.z, h.height, now_s, std::max(0.0F, h.duration_s)};
    } else if (in_group(h.group_mask, group_mask_)) {
        plan_.what = plan::phase::idle;  // stop: the motors go off
    }
    return 0;
}

std::vector<packet> crazyflie_model::advance(double now_s) {
    const double dt = std::max(0.0, now_s - now_s_);
    now_s_ = now_s;
    auto& s = state_;
    if (armed_ && needs_arming_ && protocol_ >= first_protocol_with_preflight_timeout && !flown_since_armed_ &&
        now_s - armed_s_ > preflight_timeout_s) {
        armed_ = false;  // supervisor.c: ready to fly for 30 s without flying, disarmed
    }
    if (!low_level_ && !s.locked && can_fly()) {
        // stabilizer.c: each step, the high-level commander's setpoint, where no low-level one outranks it. Idle, it
        // asks for the motors off; on a take-off or landing, the planner's height at this time.
        if (plan_.what == plan::phase::idle) {
            setpoint_ = {};
        } else {
            const double tau = plan_.duration_s > 0 ? (now_s - plan_.start_s) / plan_.duration_s : 1;
            setpoint_ = {setpoint_type::hover, 0, 0, 0,
                         static_cast<float>(plan_.from_z + (plan_.to_z - plan_.from_z) * planner_progress(tau))};
            if (plan_.what == plan::phase::landing && tau >= 1) {
                plan_.what = plan::phase::idle;  // plan_current_goal: a finished landing goes idle
            }
        }
        setpoint_s_ = now_s;
    }
    const double age = setpoint_s_ < 0 ? INFINITY : now_s - setpoint_s_;
    if (!s.locked && s.flying && age > lock_s) {
        s.locked = true;  // free fall; locked until reboot
    }
    double target_vx = 0;
    double target_vy = 0;
    double yaw_rate = 0;
    bool motors = false;
    if (!s.locked && setpoint_s_ >= 0 && setpoint_.type != setpoint_type::stop && age <= lock_s && can_fly()) {
        motors = true;
        if (age <= level_out_s) {
            if (setpoint_.type == setpoint_type::hover || setpoint_.type == setpoint_type::hover_legacy) {
                const double yaw = s.yaw_deg * std::numbers::pi / 180;  // body frame to world
                target_vx = setpoint_.a * std::cos(yaw) - setpoint_.b * std::sin(yaw);
                target_vy = setpoint_.a * std::sin(yaw) + setpoint_.b * std::cos(yaw);
                yaw_rate = setpoint_.type == setpoint_type::hover ? setpoint_.c : -setpoint_.c;
                target_z_ = setpoint_.d;
            } else {
                target_vx = setpoint_.a;
                target_vy = setpoint_.b;
                yaw_rate = setpoint_.d;
                target_z_ += setpoint_.c * dt;
            }
        }  // else level out: no velocity, hold the height
    }
    const double k = 1 - std::exp(-dt / tau_s);
    if (motors) {
        vx_ += (target_vx - vx_) * k;
        vy_ += (target_vy - vy_) * k;
        s.z += (std::max(0.0, target_z_) - s.z) * k;
        s.yaw_deg = std::remainder(s.yaw_deg + yaw_rate * dt, 360.0);
        s.flying = s.z > 0.02;
        flown_since_armed_ = flown_since_armed_ || s.flying;
    } else {
        vx_ = vy_ = 0;
        s.z = std::max(0.0, s.z - 2.0 * dt);  // motors off: down, fast
        s.flying = false;
    }
    if (s.z > 0) {
        s.x += vx_ * dt;
        s.y += vy_ * dt;
    }
    flying_s_ += s.flying ? dt : 0;
    if (s.flying && low_level_ && plan_.what == plan::phase::idle) {  // not a landing that waits for the priority
        streamed_s_ += dt;
        setpoint_ages_ms_.resize(2001);
        const double age_ms = std::min(2000.0, std::max(0.0, (now_s - setpoint_s_) * 1000));
        ++setpoint_ages_ms_[static_cast<std::size_t>(age_ms)];
    }
    std::vector<packet> out;
    if (std::any_of(blocks_.begin(), blocks_.end(),
                    [&](const auto& b) { return b.second.period_s > 0 && now_s >= b.second.next_s; }) &&
        now_s - heard_s_ >= link_timeout_s) {
        blocks_.clear();  // log.c: a block due while not connected resets the log subsystem
        return out;
    }
    for (auto& [id, b] : blocks_) {
        if (b.period_s > 0 && now_s >= b.next_s) {
            b.next_s += b.period_s * std::max(1.0, std::ceil((now_s - b.next_s) / b.period_s));
            writer values;
            for (const auto& e : b.entries) {
                write_value(values, log_value_kind(e.type), log_value(e.id));
            }
            const auto payload = values.to(0, 0).payload;
            out.push_back(encode(log_data{id, static_cast<std::uint32_t>(now_s * 1000), payload}));
            ++log_packets_;
        }
    }
    return out;
}

// ---- The UDP server ------------------------------------------------------------------------------------

virtual_crazyflie::virtual_crazyflie(int port, true_state start, faults f, std::uint64_t seed, recorder record)
    : port_(port),
      faults_(f),
      record_(std::move(record)),
      rng_(seed),
      model_(start, f.lighthouse_deck, f.protocol, f.estimate_settles, f.needs_arming) {
    model_.low_battery_from(f.low_battery_at_s);
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd_ < 0 || ::bind(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
        const std::string why = errno_text(errno);
        if (fd_ >= 0) {
            ::close(fd_);
        }
        throw std::runtime_error(
            fmt::format("virtual Crazyflie: cannot listen on 127.0.0.1:{} ({}); is another one running?", port, why));
    }
    thread_ = std::thread([this] { run(); });
}

virtual_crazyflie::~virtual_crazyflie() {
    quit_ = true;
    thread_.join();
    ::close(fd_);
}

std::string virtual_crazyflie::uri() const {
    return fmt::format("udp://127.0.0.1:{}", port_);
}

true_state virtual_crazyflie::state() const {
    const std::lock_guard lock(mutex_);
    return model_.state();
}

void virtual_crazyflie::drop_link() {
    dropped_ = true;
}

link_figures virtual_crazyflie::figures() const {
    const std::lock_guard lock(mutex_);
    return model_.figures();
}

int virtual_crazyflie::kalman_resets_for_test() const {
    const std::lock_guard lock(mutex_);
    return model_.kalman_resets();
}

void virtual_crazyflie::run() {
    const auto boot = std::chrono::steady_clock::now();
    const auto now_s = [&] { return seconds_since(boot); };
    std::uniform_real_distribution<double> chance(0, 1);
    sockaddr_in peer{};
    socklen_t peer_len = 0;
    double heard_s = 0;                            // when the peer last sent
    std::deque<std::pair<double, packet>> outbox;  // with their delivery times (latency)
    double next_record = 0;
    const std::string uri_text = uri();
    double t_last = 0;
    while (!quit_) {
        pollfd pfd{fd_, POLLIN, 0};
        ::poll(&pfd, 1, 2);
        std::vector<packet> replies;
        const double t = now_s();
        t_last = t;
        for (;;) {
            std::uint8_t buffer[64];
            sockaddr_in from{};
            socklen_t from_len = sizeof from;
            const auto n =
                ::recvfrom(fd_, buffer, sizeof buffer, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &from_len);
            if (n < 0) {
                break;
            }
            if (dropped_ || n == 0) {
                continue;
            }
            // One radio, one client: the peer keeps the link until it has been quiet for a while; another
            // sender (a second client, stray datagrams) is refused meanwhile, as it would take the link.
            const bool other =
                peer_len != 0 && (from.sin_addr.s_addr != peer.sin_addr.s_addr || from.sin_port != peer.sin_port);
            if (other && t - heard_s < peer_quiet_s) {
                ++refused_;
                continue;
            }
            if (chance(rng_) < faults_.loss) {
                continue;
            }
            peer = from;
            peer_len = from_len;
            heard_s = t;
            packet p;
            try {
                p = packet::parse({buffer, static_cast<std::size_t>(n)});
            } catch (const crtp_error&) {
                continue;
            }
            const std::lock_guard lock(mutex_);
            auto r = model_.handle(p, t);
            replies.insert(replies.end(), r.begin(), r.end());
        }
        {
            const std::lock_guard lock(mutex_);
            auto logs = model_.advance(t);
            replies.insert(replies.end(), logs.begin(), logs.end());
            if (record_ && t >= next_record) {
                next_record = t + 0.05;
                record_(uri_text, t, model_.state());
            }
        }
        for (auto& r : replies) {
            outbox.emplace_back(t + faults_.latency_ms / 1000, std::move(r));
        }
        while (!outbox.empty() && outbox.front().first <= t) {
            const auto bytes = outbox.front().second.bytes();
            outbox.pop_front();
            if (peer_len != 0 && !dropped_ && chance(rng_) >= faults_.loss) {
                static_cast<void>(
                    ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&peer), peer_len));
            }
        }
    }
    if (record_) {  // the state it ended in
        const std::lock_guard lock(mutex_);
        record_(uri_text, t_last, model_.state());
    }
}

}  // namespace maf::crazyflie
