#include "crazyflie/client.hpp"

#include <bit>
#include <cstring>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace maf::crazyflie {

namespace {

using nlohmann::json;

/// The value of a log variable (`param` false) or parameter of `type`, from its bytes.
double decode_value(std::uint8_t type, std::span<const std::uint8_t> bytes, bool param) {
    const auto kind = param ? param_value_kind(type) : log_value_kind(type);
    if (!value_supported(kind)) {
        throw crtp_error(param ? fmt::format("parameter type {:#04x} is not supported", type)
                               : fmt::format("log type {} is not supported", type));
    }
    reader r(bytes, "value");
    return read_value(r, kind);
}

/// `v` as the bytes of a parameter of `type`.
std::vector<std::uint8_t> encode_param(std::uint8_t type, double v) {
    const auto kind = param_value_kind(type);
    if (!value_supported(kind)) {
        throw crtp_error(fmt::format("parameter type {:#04x} is not supported", type));
    }
    writer w;
    write_value(w, kind, v);
    return w.to(0, 0).payload;
}

}  // namespace

toc_store::toc toc_store::get(const std::string& kind, std::uint32_t crc, std::uint16_t count,
                              const std::function<toc()>& download) {
    const key k{kind, crc};
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return known_.contains(k) || !fetching_.contains(k); });
    if (const auto it = known_.find(k); it != known_.end()) {
        return it->second;
    }
    fetching_.insert(k);
    lock.unlock();
    toc t;
    try {
        if (auto stored = read(k, count)) {
            t = std::move(*stored);
        } else {
            t = download();
            write(k, t);
            const std::lock_guard counted(mutex_);
            ++downloads_;
        }
    } catch (...) {
        lock.lock();
        fetching_.erase(k);
        changed_.notify_all();  // another client may try
        throw;
    }
    lock.lock();
    fetching_.erase(k);
    known_[k] = t;
    changed_.notify_all();
    return t;
}

std::size_t toc_store::downloads() const {
    const std::lock_guard lock(mutex_);
    return downloads_;
}

std::filesystem::path toc_store::file_of(const key& k) const {
    return dir_ / fmt::format("{}_{:08x}.json", k.first, k.second);
}

std::optional<toc_store::toc> toc_store::read(const key& k, std::uint16_t count) const {
    const auto file = file_of(k);
    if (dir_.empty() || !std::filesystem::exists(file)) {
        return std::nullopt;
    }
    const json j = json::parse(std::ifstream(file), nullptr, false);
    if (!j.is_array() || j.size() != count) {
        return std::nullopt;  // damaged or another TOC: fetched again
    }
    toc out;
    for (const auto& e : j) {
        const auto is = [&](const char* name, auto check) {
            return e.is_object() && e.contains(name) && check(e[name]);
        };
        const auto id = [](const json& v) { return v.is_number_unsigned() && v.get<unsigned>() <= 0xFFFF; };
        const auto type = [](const json& v) { return v.is_number_unsigned() && v.get<unsigned>() <= 0xFF; };
        const auto text = [](const json& v) { return v.is_string(); };
        if (!is("id", id) || !is("type", type) || !is("group", text) || !is("name", text)) {
            return std::nullopt;  // an item damaged: the whole TOC is fetched again
        }
        toc_item item{e["id"].get<std::uint16_t>(), e["type"].get<std::uint8_t>(), e["group"], e["name"]};
        out.emplace(item.full_name(), item);
    }
    return out;
}

void toc_store::write(const key& k, const toc& t) const {
    if (dir_.empty()) {
        return;
    }
    json saved = json::array();
    for (const auto& [name, item] : t) {
        saved.push_back({{"id", item.id}, {"type", item.type}, {"group", item.group}, {"name", item.name}});
    }
    std::filesystem::create_directories(dir_);
    std::ofstream(file_of(k)) << saved.dump() << '\n';
}

client::client(std::unique_ptr<link> l, client_options options)
    : link_(std::move(l)), options_(std::move(options)), last_heard_(std::chrono::steady_clock::now()) {
    if (!options_.tocs) {
        options_.tocs = std::make_shared<toc_store>(options_.toc_cache);
    }
    receiver_ = std::thread([this] { receive_loop(); });
}

void client::cancel() {
    const std::lock_guard lock(mutex_);
    cancelled_ = true;
    arrived_.notify_all();
}

client::~client() {
    {
        const std::lock_guard lock(mutex_);
        quit_ = true;
    }
    receiver_.join();
}

void client::receive_loop() {
    for (;;) {
        {
            const std::lock_guard lock(mutex_);
            if (quit_) {
                return;
            }
        }
        std::optional<packet> p;
        try {
            p = link_->receive(std::chrono::milliseconds(20));
        } catch (const std::exception&) {
            // A lost link: every later request and send rethrows it, so that it reaches the agent.
            const std::lock_guard lock(mutex_);
            error_ = std::current_exception();
            arrived_.notify_all();
            return;
        }
        if (!p) {
            continue;
        }
        std::unique_lock lock(mutex_);
        last_heard_ = std::chrono::steady_clock::now();
        if (p->is(ports::log, 1) && p->payload.size() >= 2) {
            if (const auto b = blocks_.find(p->payload[1]); b != blocks_.end() && b->second.reviving) {
                continue;  // the answer to revive_logs, which waits for data instead
            }
        }
        if (p->is(ports::log, 2)) {
            try {
                const auto d = decode_log_data(*p);
                const auto b = blocks_.find(d.block);
                if (b == blocks_.end()) {
                    continue;
                }
                std::vector<double> values;
                std::size_t at = 0;
                for (const auto& e : b->second.entries) {
                    const auto size = log_type_size(e.type);
                    if (at + size > d.values.size()) {
                        throw crtp_error("log data: shorter than its block");
                    }
                    values.push_back(decode_value(e.type, std::span(d.values).subspan(at, size), false));
                    at += size;
                }
                b->second.heard = last_heard_;
                b->second.reviving = false;
                const auto callback = b->second.on_data;
                lock.unlock();
                callback(d.timestamp_ms, values);
            } catch (const crtp_error&) {
                // a garbled log packet is dropped; the next one comes a period later
            }
            continue;
        }
        if (!p->is_null()) {
            inbox_.push_back(std::move(*p));
            if (inbox_.size() > 64) {
                inbox_.pop_front();
            }
            arrived_.notify_all();
        }
    }
}

packet client::request(const packet& p, const std::function<bool(const packet&)>& accept, const std::string& what,
                       int tries, std::chrono::milliseconds timeout) {
    tries = tries > 0 ? tries : options_.tries;
    timeout = timeout.count() > 0 ? timeout : options_.timeout;
    for (int attempt = 0; attempt < tries; ++attempt) {
        send(p);
        std::unique_lock lock(mutex_);
        const auto until = std::chrono::steady_clock::now() + timeout;
        for (;;) {
            for (auto it = inbox_.begin(); it != inbox_.end(); ++it) {
                bool taken = false;
                try {
                    taken = accept(*it);
                } catch (const crtp_error&) {
                    taken = false;  // a malformed answer is not the answer
                }
                if (taken) {
                    packet out = std::move(*it);
                    inbox_.erase(it);
                    return out;
                }
            }
            if (error_) {
                std::rethrow_exception(error_);
            }
            if (cancelled_) {
                throw link_error(fmt::format("{}: {} cancelled: the run is stopping", link_->uri(), what));
            }
            if (arrived_.wait_until(lock, until) == std::cv_status::timeout) {
                break;
            }
        }
    }
    // A udp:// drone is a simulated one: most often, nothing simulates it yet.
    const bool simulated = link_->uri().starts_with("udp://");
    throw link_error(fmt::format("{}: no answer to {} after {} tries of {} ms; {}", link_->uri(), what, tries,
                                 timeout.count(),
                                 simulated ? "is a simulator listening there? `maf crazyflie-sim --port PORT` runs one"
                                           : "is the drone on and in range?"));
}

client::toc client::fetch_toc(std::uint8_t port) {
    const char* kind = port == ports::log ? "log" : "param";
    const auto info = decode_toc_info(request(
        toc_info_request(port),
        [port](const packet& r) { return r.is(port, 0) && !r.payload.empty() && r.payload[0] == toc_info_v2; },
        fmt::format("the {} TOC info", kind)));
    return options_.tocs->get(kind, info.crc, info.count, [&] {
        toc out;
        for (std::uint16_t id = 0; id < info.count; ++id) {
            const auto item = decode_toc_item(request(
                toc_item_request(port, id),
                [port, id](const packet& r) {
                    return r.is(port, 0) && r.payload.size() >= 3 && r.payload[0] == toc_item_v2 &&
                           (r.payload[1] | r.payload[2] << 8U) == id;
                },
                fmt::format("{} TOC item {}", kind, id)));
            if (item) {
                out.emplace(item->full_name(), *item);
            }
        }
        return out;
    });
}

void client::connect() {
    version_ = decode_protocol_version(request(
        protocol_version_request(), [](const packet& r) { return r.is(ports::platform, 1); }, "the protocol version"));
    if (version_ < 4) {
        throw link_error(
            fmt::format("{}: protocol version {}; maf needs 4 or later (update the firmware)", uri(), version_));
    }
    static_cast<void>(request(
        encode(log_request{log_command::reset, 0, {}, 0}),
        [](const packet& r) { return r.is(ports::log, 1) && !r.payload.empty() && r.payload[0] == log_command::reset; },
        "the log reset"));
    logs_ = fetch_toc(ports::log);
    static_cast<void>(request(
        memory_count_request(), [](const packet& r) { return r.is(ports::memory, 0); }, "the memory count"));
    params_ = fetch_toc(ports::param);
}

const toc_item& client::param(const std::string& name) const {
    const auto p = params_.find(name);
    if (p == params_.end()) {
        throw link_error(fmt::format("{}: the drone has no parameter {}", uri(), name));
    }
    return p->second;
}

double client::read_param(const std::string& name) {
    const auto& item = param(name);
    const auto reply = decode_param_read_reply(request(
        param_read_request(item.id),
        [&](const packet& r) {
            return r.is(ports::param, 1) && r.payload.size() >= 2 && (r.payload[0] | r.payload[1] << 8U) == item.id;
        },
        "reading " + name));
    if (reply.status != 0) {
        throw link_error(fmt::format("{}: reading {} failed with error {}", uri(), name, reply.status));
    }
    return decode_value(item.type, reply.value, true);
}

void client::write_param(const std::string& name, double value) {
    const auto& item = param(name);
    if ((item.type & param_read_only) != 0) {
        throw link_error(fmt::format("{}: parameter {} is read-only", uri(), name));
    }
    const auto bytes = encode_param(item.type, value);
    static_cast<void>(request(
        param_write_request(item.id, bytes),
        [&](const packet& r) {
            return r.is(ports::param, 2) && r.payload.size() >= 2 && (r.payload[0] | r.payload[1] << 8U) == item.id;
        },
        "writing " + name));
}

void client::start_log(const std::vector<std::string>& variables, std::uint16_t period_ms, log_callback on_data) {
    log_request create{log_command::create_v2, 1, {}, 0};
    {
        const std::lock_guard lock(mutex_);
        create.block = blocks_.empty() ? 1 : static_cast<std::uint8_t>(blocks_.rbegin()->first + 1);
    }
    for (const auto& v : variables) {
        const auto it = logs_.find(v);
        if (it == logs_.end()) {
            throw link_error(fmt::format("{}: the drone has no log variable {}", uri(), v));
        }
        create.entries.push_back({it->second.type, it->second.id});
    }
    {
        const std::lock_guard lock(mutex_);
        blocks_[create.block] = {create.entries, period_ms, std::move(on_data), std::chrono::steady_clock::now()};
    }
    const auto reply_to = [](std::uint8_t command) {
        return
            [command](const packet& r) { return r.is(ports::log, 1) && !r.payload.empty() && r.payload[0] == command; };
    };
    const auto created =
        decode_log_reply(request(encode(create), reply_to(log_command::create_v2), "creating the log block"));
    if (created.error != 0 && created.error != 17) {  // EEXIST: a resend that was applied
        throw link_error(fmt::format("{}: creating the log block failed with error {}", uri(), created.error));
    }
    const auto started =
        decode_log_reply(request(encode(log_request{log_command::start_v2, create.block, {}, period_ms}),
                                 reply_to(log_command::start_v2), "starting the log block"));
    if (started.error != 0) {
        throw link_error(fmt::format("{}: starting the log block failed with error {}", uri(), started.error));
    }
}

std::uint8_t client::command(const high_level& h) {
    // The commander answers every command with its first bytes and the result (crtp_commander_high_level.c); the
    // answer to a broadcast of the same command counts as well.
    const packet answer = request(
        encode(h),
        [&](const packet& r) {
            return r.is(ports::high_level, 0) && r.payload.size() == 4 && r.payload[0] == h.command;
        },
        "high-level command", command_tries, command_timeout);
    return answer.payload[3];
}

arming_reply client::arm(bool on) {
    return *decode_arming_reply(request(
        arming_request(on, protocol_version()), [](const packet& r) { return decode_arming_reply(r).has_value(); },
        on ? "arming" : "disarming"));
}

std::vector<std::uint8_t> client::revive_logs() {
    std::vector<packet> again;
    std::vector<std::uint8_t> ids;
    {
        const std::lock_guard lock(mutex_);
        const auto now = std::chrono::steady_clock::now();
        for (auto& [id, b] : blocks_) {
            const auto silence =
                std::max<std::chrono::steady_clock::duration>(log_silence, 3 * std::chrono::milliseconds(b.period_ms));
            if (now - b.heard > silence && now - b.revived > log_silence) {
                b.revived = now;
                b.reviving = true;
                // A create for a block that still exists is refused (EEXIST) and the start restarts it.
                again.push_back(encode(log_request{log_command::create_v2, id, b.entries, 0}));
                again.push_back(encode(log_request{log_command::start_v2, id, {}, b.period_ms}));
                ids.push_back(id);
            }
        }
    }
    for (const auto& p : again) {
        send(p);
    }
    return ids;
}

void client::send(const packet& p) {
    {
        const std::lock_guard lock(mutex_);
        if (error_) {
            std::rethrow_exception(error_);
        }
    }
    link_->send(p);
}

std::chrono::steady_clock::time_point client::last_heard() const {
    const std::lock_guard lock(mutex_);
    return last_heard_;
}

}  // namespace maf::crazyflie
