#include "comm/redis_communicator.hpp"

#include <hiredis/hiredis.h>

#include <algorithm>
#include <iterator>

#include <fmt/format.h>

#include "maf/state_reader.hpp"

namespace maf {

namespace {

redis_address address_from(config_reader& config) {
    return {config.optional<std::string>("host", "localhost"),
            config.optional<int>("port", 6400),
            config.optional<int>("db", 0),
            config.optional<std::string>("password_env", ""),
            config.optional<std::string>("user", ""),
            std::chrono::milliseconds(static_cast<long>(config.positive("command_timeout_ms", 2000.0)))};
}

}  // namespace

maf::config_keys redis_communicator::config_keys() {
    return {
        key_of<std::string>("host", "localhost", "the Redis server every process reaches"),
        key_of<int>("port", 6400, "its port"),
        key_of<int>("db", 0, "the database number"),
        key_of<std::string>("password_env", "", "the environment variable holding the password (empty: none)"),
        key_of<std::string>("user", "", "the ACL user of the password (docs/security.md)"),
        key_of<double>("command_timeout_ms", 2000.0, "a command that takes longer fails (ms)"),
        key_of<double>("reconnect_timeout_s", 10.0, "how long a lost server is retried before the run fails (s)"),
        key_of<double>("key_ttl_s", 60.0, "the run's keys expire this long after their last write (s, >= 1)"),
        key_of<std::string>("encoding", "json", "json, or msgpack (smaller, faster to decode); either is read"),
        key_of<std::string>("namespace", "maf", "prefix of the run's keys"),
    };
}

redis_communicator::redis_communicator(config_reader& config, const communicator_options& options)
    : address_(address_from(config)),
      reconnect_timeout_(static_cast<long>(config.positive("reconnect_timeout_s", 10.0) * 1000)),
      key_ttl_(static_cast<long>(config.positive("key_ttl_s", 60.0) * 1000)),
      msgpack_(config.optional<std::string>("encoding", "json") == "msgpack"),
      log_(options.log),
      conn_(address_, reconnect_timeout_, log_),
      decoded_(describe(), log_) {
    const auto encoding = config.optional<std::string>("encoding", "json");
    config.check(encoding == "json" || encoding == "msgpack", "encoding",
                 fmt::format("expected \"json\" or \"msgpack\", found \"{}\"", encoding));
    config.check(address_.port > 0 && address_.port < 65536, "port",
                 fmt::format("must be a TCP port (1-65535), found {}", address_.port));
    config.check(address_.db >= 0, "db", fmt::format("must be >= 0, found {}", address_.db));
    config.check(key_ttl_ >= std::chrono::seconds(1), "key_ttl_s",
                 "must be at least 1 s: the keys must outlive a step");
    namespace_ = config.optional<std::string>("namespace", "maf");
    const auto& ns = namespace_;
    config.check(!ns.empty() && ns.find_first_of(" *?[]") == std::string::npos, "namespace",
                 "must be a non-empty name without spaces or glob characters");
    prefix_ = options.run_id.empty() ? ns : ns + ":" + options.run_id;
}

redis_communicator::redis_communicator(const redis_communicator& other)
    : address_(other.address_),
      namespace_(other.namespace_),
      prefix_(other.prefix_),
      reconnect_timeout_(other.reconnect_timeout_),
      key_ttl_(other.key_ttl_),
      msgpack_(other.msgpack_),
      log_(other.log_),
      conn_(address_, reconnect_timeout_, log_),
      decoded_(describe(), log_) {}

redis_communicator::~redis_communicator() = default;

std::string redis_communicator::describe() const {
    return address_.describe();
}

void redis_communicator::open() {
    const std::lock_guard lock(mutex_);
    const std::string failure = conn_.connect();
    if (!failure.empty()) {
        throw communicator_error(fmt::format(
            "cannot use the Redis server at {}: {}. Start one with `redis-server --port {}` (Debian package "
            "redis-server), or set host and port in the RedisCommunicator's config",
            describe(), failure, address_.port));
    }
}

template <class Call>
decltype(auto) redis_communicator::guarded(Call&& call) {
    if (!lost_.empty()) {
        throw communicator_error(lost_);  // already waited once; every later call fails at once
    }
    try {
        return call();
    } catch (const redis_unreachable& e) {
        lost_ = fmt::format("{} (reconnect_timeout_s sets how long to wait)", e.what());
        throw communicator_error(lost_);
    }
}

std::vector<redis_communicator::reply_ptr> redis_communicator::run(const std::vector<argv>& commands, bool refresh,
                                                                   std::span<flat_reply> flats) {
    return guarded([&] {
        const std::uint64_t before = conn_.connections();
        const auto expire = refresh ? expiries(commands) : std::vector<argv>{};
        auto replies = conn_.run(commands, flats, expire);
        for (std::size_t i = 0; i < expire.size(); ++i) {
            // A key that does not exist yet (a channel read before its first publish) got no TTL: the first
            // publish must give it one, not wait a third of key_ttl_s.
            if (const auto& r = replies[commands.size() + i]; r->type == REDIS_REPLY_INTEGER && r->integer == 0) {
                refreshed_.erase(expire[i][1]);
            }
        }
        replies.resize(commands.size());
        if (refresh && conn_.connections() != before) {
            conn_.send(expiries(commands));  // the server may have lost the TTLs: every key of these gets one
        }
        return replies;
    });
}

void redis_communicator::send(std::vector<argv> commands) {
    guarded([&] {
        auto expire = expiries(commands);
        std::move(expire.begin(), expire.end(), std::back_inserter(commands));
        conn_.send(std::move(commands));
    });
}

void redis_communicator::flush() {
    const std::lock_guard lock(mutex_);
    guarded([&] { conn_.flush(); });
}

std::vector<redis_communicator::argv> redis_communicator::expiries(const std::vector<argv>& commands) {
    if (refreshed_at_ != conn_.connections()) {
        refreshed_.clear();  // a new connection: the server may have lost what was sent
        refreshed_at_ = conn_.connections();
    }
    std::vector<argv> out;
    const auto now = std::chrono::steady_clock::now();
    for (const auto& args : commands) {
        // Every command of this class but SCAN and DEL names one key of the run second.
        if (args.size() < 2 || args.front() == "SCAN" || args.front() == "DEL" || args.front() == "PEXPIRE") {
            continue;
        }
        auto [it, fresh] = refreshed_.try_emplace(args[1], now);
        if (fresh || now - it->second >= key_ttl_ / 3) {
            it->second = now;
            out.push_back({"PEXPIRE", args[1], std::to_string(key_ttl_.count())});
        }
    }
    return out;
}

std::string redis_communicator::channel_key(std::string_view channel) const {
    return fmt::format("{}:state:{}", prefix_, channel);
}

std::string redis_communicator::encode(const void* state, const codec& c) const {
    const json envelope{{"type", c.type_name}, {"state", c.encode(state)}};
    if (!msgpack_) {
        return envelope.dump();
    }
    std::string out;
    json::to_msgpack(envelope, nlohmann::detail::output_adapter<char>(out));
    return out;
}

std::vector<redis_communicator::argv> redis_communicator::merged(std::vector<argv> commands) {
    std::vector<argv> out;
    std::unordered_map<std::string, std::size_t> at;  // key: its HSET in `out`
    for (auto& c : commands) {
        const auto [it, fresh] = at.try_emplace(c[1], out.size());
        if (fresh) {
            out.push_back(std::move(c));
        } else {
            auto& into = out[it->second];
            std::move(c.begin() + 2, c.end(), std::back_inserter(into));  // a field set twice keeps the last value
        }
    }
    return out;
}

void redis_communicator::do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                                    const codec& c) {
    argv command{"HSET", channel_key(channel), std::string(id), encode(state.get(), c)};
    const std::lock_guard lock(mutex_);
    send({std::move(command)});
}

void redis_communicator::do_publish_all(std::vector<staged_state>& batch) {
    std::vector<argv> commands;
    commands.reserve(batch.size());
    for (const auto& s : batch) {
        commands.push_back({"HSET", channel_key(s.where->channel), s.where->id, encode(s.state.get(), *s.type)});
    }
    const std::lock_guard lock(mutex_);
    send(merged(std::move(commands)));  // one HSET per channel, its reply read with the next round trip
}

std::vector<erased_entry> redis_communicator::do_read_all(std::string_view channel, const codec& c) {
    return std::move(do_read_all_many({{channel, &c}}).front());
}

std::vector<std::vector<erased_entry>> redis_communicator::do_read_all_many(const std::vector<channel_read>& reads) {
    std::vector<argv> commands;
    commands.reserve(reads.size());
    for (const auto& r : reads) {
        commands.push_back({"HGETALL", channel_key(r.channel)});
    }
    const std::lock_guard read_lock(read_mutex_);
    if (replies_.size() < reads.size()) {
        replies_.resize(reads.size());
    }
    {
        const std::lock_guard lock(mutex_);
        static_cast<void>(run(commands, true, std::span(replies_).first(reads.size())));
    }
    std::vector<std::vector<erased_entry>> out;
    out.reserve(reads.size());
    for (std::size_t i = 0; i < reads.size(); ++i) {
        out.push_back(decoded_.entries_of(commands[i][1], reads[i].channel, replies_[i], *reads[i].type));
    }
    return out;
}

std::shared_ptr<const void> redis_communicator::do_read(std::string_view channel, std::string_view id, const codec& c) {
    reply_ptr reply;
    {
        const std::lock_guard lock(mutex_);
        reply = std::move(run({{"HGET", channel_key(channel), std::string(id)}}).front());
    }
    if (reply->type != REDIS_REPLY_STRING) {
        return nullptr;
    }
    return decoded_.decode_or_skip(channel_key(channel), channel, id, std::string_view(reply->str, reply->len), c);
}

void redis_communicator::request_stop(std::string_view reason) {
    const std::lock_guard lock(mutex_);
    static_cast<void>(run({{"SET", prefix_ + ":stop", std::string(reason)}}));
}

bool redis_communicator::stop_requested() {
    const std::lock_guard lock(mutex_);
    const auto replies = run({{"EXISTS", prefix_ + ":stop"}});
    return replies.front()->type == REDIS_REPLY_INTEGER && replies.front()->integer > 0;
}

void redis_communicator::clear() {
    {
        const std::lock_guard lock(read_mutex_);
        decoded_.forget();
    }
    const std::lock_guard lock(mutex_);
    std::string cursor = "0";
    do {
        auto replies = run({{"SCAN", cursor, "MATCH", prefix_ + ":*", "COUNT", "1000"}});
        const redisReply* r = replies.front().get();
        if (r->type != REDIS_REPLY_ARRAY || r->elements != 2) {
            return;
        }
        cursor.assign(r->element[0]->str, r->element[0]->len);
        const redisReply* keys = r->element[1];
        if (keys->elements > 0) {
            argv del{"DEL"};
            for (std::size_t i = 0; i < keys->elements; ++i) {
                del.emplace_back(keys->element[i]->str, keys->element[i]->len);
            }
            static_cast<void>(run({del}));
        }
    } while (cursor != "0");
}

}  // namespace maf
