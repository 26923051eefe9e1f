#include "comm/redis_communicator.hpp"

#include <hiredis/hiredis.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <iterator>
#include <thread>

#include <fmt/format.h>

#include "maf/state_reader.hpp"

namespace maf {

redis_communicator::redis_communicator(config_reader& config, const communicator_options& options)
    : host_(config.optional<std::string>("host", "localhost")),
      port_(config.optional<int>("port", 6400)),
      db_(config.optional<int>("db", 0)),
      password_env_(config.optional<std::string>("password_env", "")),
      reconnect_timeout_(static_cast<long>(config.positive("reconnect_timeout_s", 10.0) * 1000)),
      command_timeout_(static_cast<long>(config.positive("command_timeout_ms", 2000.0))),
      key_ttl_(static_cast<long>(config.positive("key_ttl_s", 60.0) * 1000)),
      msgpack_(config.optional<std::string>("encoding", "json") == "msgpack"),
      log_(options.log),
      decoded_(describe(), log_) {
    const auto encoding = config.optional<std::string>("encoding", "json");
    config.check(encoding == "json" || encoding == "msgpack", "encoding",
                 fmt::format("expected \"json\" or \"msgpack\", found \"{}\"", encoding));
    config.check(port_ > 0 && port_ < 65536, "port", fmt::format("must be a TCP port (1-65535), found {}", port_));
    config.check(db_ >= 0, "db", fmt::format("must be >= 0, found {}", db_));
    config.check(key_ttl_ >= std::chrono::seconds(1), "key_ttl_s",
                 "must be at least 1 s: the keys must outlive a step");
    namespace_ = config.optional<std::string>("namespace", "maf");
    const auto& ns = namespace_;
    config.check(!ns.empty() && ns.find_first_of(" *?[]") == std::string::npos, "namespace",
                 "must be a non-empty name without spaces or glob characters");
    prefix_ = options.run_id.empty() ? ns : ns + ":" + options.run_id;
}

redis_communicator::redis_communicator(const redis_communicator& other)
    : host_(other.host_),
      port_(other.port_),
      db_(other.db_),
      password_env_(other.password_env_),
      namespace_(other.namespace_),
      prefix_(other.prefix_),
      reconnect_timeout_(other.reconnect_timeout_),
      command_timeout_(other.command_timeout_),
      key_ttl_(other.key_ttl_),
      msgpack_(other.msgpack_),
      log_(other.log_),
      decoded_(describe(), log_) {}

redis_communicator::~redis_communicator() {
    // Closing a socket with replies unread resets the connection; read them (what was sent stays sent).
    for (std::size_t i = 0; context_ != nullptr && i < unread_.size(); ++i) {
        void* raw = nullptr;
        if (redisGetReply(context_, &raw) != REDIS_OK) {
            break;
        }
        freeReplyObject(raw);
    }
    disconnect();
}

std::string redis_communicator::describe() const {
    return fmt::format("{}:{}", host_, port_);
}

void redis_communicator::disconnect() {
    if (context_ != nullptr) {
        redisFree(context_);
        context_ = nullptr;
    }
}

std::string redis_communicator::connect_once() {
    disconnect();
    std::string why;
    context_ = connect_redis(address(), why);
    return why;
}

void redis_communicator::open() {
    const std::lock_guard lock(mutex_);
    const std::string failure = connect_once();
    if (!failure.empty()) {
        throw communicator_error(fmt::format(
            "cannot use the Redis server at {}:{}: {}. Start one with `redis-server --port {}` (Debian package "
            "redis-server), or set host and port in the RedisCommunicator's config",
            host_, port_, failure, port_));
    }
}

std::vector<redis_communicator::reply_ptr> redis_communicator::run(const std::vector<argv>& commands, bool refresh,
                                                                   std::span<flat_reply> flats) {
    if (!lost_.empty()) {
        throw communicator_error(lost_);  // already waited once; every later call fails at once
    }
    const sigpipe_guard no_sigpipe;
    const auto give_up = std::chrono::steady_clock::now() + reconnect_timeout_;
    auto backoff = std::chrono::milliseconds(50);
    std::string failure;
    for (int attempt = 0;; ++attempt) {
        bool fresh = false;
        if (context_ == nullptr) {
            failure = connect_once();
            fresh = true;
        }
        if (context_ != nullptr) {
            const auto expire = refresh ? expiries(commands) : std::vector<argv>{};
            std::vector<const argv*> sent;  // what the replies answer, in order
            if (!fresh) {
                for (const auto& args : unread_) {
                    sent.push_back(&args);  // already on this connection
                }
            }
            const std::vector<argv>* resend = fresh ? &unread_ : nullptr;  // a new connection has none of them
            for (const auto* list : {resend, &commands, &expire}) {
                for (std::size_t i = 0; list != nullptr && i < list->size(); ++i) {
                    redis_append(context_, (*list)[i]);
                    sent.push_back(&(*list)[i]);
                }
            }
            std::vector<reply_ptr> replies;
            replies.reserve(sent.size());
            const std::size_t first_at = unread_.size();
            for (std::size_t i = 0; i < sent.size(); ++i) {
                if (i >= first_at && i - first_at < flats.size()) {
                    if (flats[i - first_at].read(context_) != REDIS_OK) {
                        break;
                    }
                    replies.emplace_back();  // the reply is in `flats`
                    continue;
                }
                void* raw = nullptr;
                if (redisGetReply(context_, &raw) != REDIS_OK) {
                    break;
                }
                replies.emplace_back(static_cast<redisReply*>(raw));
            }
            if (replies.size() == sent.size()) {
                // Answered, even when refused below, where sending them again would not help. (The moved vector
                // keeps its elements where they are, so `sent` still points at them.)
                const std::vector<argv> answered = std::exchange(unread_, {});
                for (std::size_t i = 0; i < replies.size(); ++i) {
                    const auto& r = replies[i];
                    const flat_reply* flat = r ? nullptr : &flats[i - first_at];
                    const bool refused = r ? r->type == REDIS_REPLY_ERROR : flat->type() == REDIS_REPLY_ERROR;
                    if (refused) {
                        const argv& args = *sent[i];
                        throw communicator_error(fmt::format("Redis at {}:{} refused {} {}: {}", host_, port_,
                                                             args.front(), args.size() > 1 ? args[1] : "",
                                                             r ? std::string_view(r->str, r->len) : flat->text()));
                    }
                }
                if (attempt > 0 && log_) {
                    log_->info("reconnected to Redis at {}:{}", host_, port_);
                }
                replies.erase(replies.begin(), replies.begin() + static_cast<std::ptrdiff_t>(first_at));
                replies.resize(commands.size());
                return replies;
            }
            refreshed_.clear();  // the server may have lost what was sent
            failure = context_->errstr;
            disconnect();
        }
        if (std::chrono::steady_clock::now() >= give_up) {
            lost_ = fmt::format(
                "lost the Redis server at {}:{} ({}) and could not reconnect within {} s; is redis-server still "
                "running? (reconnect_timeout_s sets how long to wait)",
                host_, port_, failure, std::chrono::duration<double>(reconnect_timeout_).count());
            throw communicator_error(lost_);
        }
        if (attempt == 0 && log_) {
            log_->warn("Redis at {}:{} unreachable ({}); reconnecting for up to {} s", host_, port_, failure,
                       std::chrono::duration<double>(reconnect_timeout_).count());
        }
        std::this_thread::sleep_for(backoff);
        backoff = std::min(backoff * 2, std::chrono::milliseconds(1000));
    }
}

void redis_communicator::send(std::vector<argv> commands) {
    // Past a few periods' worth, the replies are read: a component that only publishes must not pile them up.
    constexpr std::size_t most_unread = 256;
    if (!lost_.empty() || context_ == nullptr || unread_.size() + commands.size() > most_unread) {
        static_cast<void>(run(commands));  // reconnects, or throws saying the server is lost
        return;
    }
    const sigpipe_guard no_sigpipe;
    auto expire = expiries(commands);
    for (auto* list : {&commands, &expire}) {
        for (auto& args : *list) {
            redis_append(context_, args);
            unread_.push_back(std::move(args));
        }
    }
    int done = 0;
    while (done == 0) {
        if (redisBufferWrite(context_, &done) != REDIS_OK) {
            refreshed_.clear();
            disconnect();  // the next call reconnects and sends unread_ again
            return;
        }
    }
}

void redis_communicator::flush() {
    const std::lock_guard lock(mutex_);
    if (!unread_.empty()) {
        static_cast<void>(run({}));
    }
}

std::vector<redis_communicator::argv> redis_communicator::expiries(const std::vector<argv>& commands) {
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
