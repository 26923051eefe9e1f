#include "comm/redis_connection.hpp"

#include <cstdlib>

#include <fmt/format.h>

#include "maf/communicator.hpp"

namespace maf {

namespace {

timeval to_timeval(std::chrono::milliseconds ms) {
    timeval tv{};
    tv.tv_sec = static_cast<decltype(tv.tv_sec)>(ms.count() / 1000);
    tv.tv_usec = static_cast<decltype(tv.tv_usec)>((ms.count() % 1000) * 1000);
    return tv;
}

/// The error of one command, or empty.
std::string command(redisContext* context, const std::vector<std::string>& args) {
    redis_append(context, args);
    void* raw = nullptr;
    if (redisGetReply(context, &raw) != REDIS_OK) {
        return context->errstr;
    }
    const redis_reply r(static_cast<redisReply*>(raw));
    return r->type == REDIS_REPLY_ERROR ? std::string(r->str, r->len) : std::string();
}

}  // namespace

void redis_append(redisContext* context, const std::vector<std::string>& args) {
    std::vector<const char*> ptrs;
    std::vector<std::size_t> lens;
    for (const auto& a : args) {
        ptrs.push_back(a.data());
        lens.push_back(a.size());
    }
    redisAppendCommandArgv(context, static_cast<int>(args.size()), ptrs.data(), lens.data());
}

std::string redis_address::describe() const {
    return fmt::format("{}:{}", host, port);
}

redisContext* connect_redis(const redis_address& address, std::string& why) {
    redisContext* context = redisConnectWithTimeout(address.host.c_str(), address.port, to_timeval(address.timeout));
    if (context == nullptr) {
        why = "out of memory";
        return nullptr;
    }
    if (context->err != 0) {
        why = context->errstr;
        redisFree(context);
        return nullptr;
    }
    redisSetTimeout(context, to_timeval(address.timeout));
    why.clear();
    if (!address.password_env.empty()) {
        const char* password = std::getenv(address.password_env.c_str());
        if (password == nullptr) {
            why = fmt::format("environment variable {} (password_env) is not set", address.password_env);
        } else if (why = command(context, {"AUTH", password}); !why.empty()) {
            why = "authentication failed: " + why;
        }
    }
    if (why.empty() && address.db != 0) {
        why = command(context, {"SELECT", std::to_string(address.db)});
    }
    if (why.empty()) {
        why = command(context, {"PING"});
    }
    if (!why.empty()) {
        redisFree(context);
        return nullptr;
    }
    return context;
}

redis_connection::redis_connection(redis_address address) : address_(std::move(address)) {
    std::string why;
    context_ = connect_redis(address_, why);
    if (context_ == nullptr) {
        throw communicator_error(
            fmt::format("cannot use the Redis server at {}: {}. Is redis-server running there, "
                        "and reachable from this machine?",
                        address_.describe(), why));
    }
}

redis_connection::~redis_connection() {
    if (context_ != nullptr) {
        redisFree(context_);
    }
}

std::vector<redis_reply> redis_connection::run(const std::vector<std::vector<std::string>>& commands) {
    std::string why;
    for (int attempt = 0; attempt < 2; ++attempt) {
        if (context_ == nullptr && (context_ = connect_redis(address_, why)) == nullptr) {
            continue;
        }
        for (const auto& c : commands) {
            redis_append(context_, c);
        }
        std::vector<redis_reply> replies;
        for (std::size_t i = 0; i < commands.size(); ++i) {
            void* raw = nullptr;
            if (redisGetReply(context_, &raw) != REDIS_OK) {
                break;
            }
            replies.emplace_back(static_cast<redisReply*>(raw));
            if (replies.back()->type == REDIS_REPLY_ERROR) {
                throw communicator_error(fmt::format("Redis at {} refused {}: {}", address_.describe(),
                                                     commands[i].front(),
                                                     std::string_view(replies.back()->str, replies.back()->len)));
            }
        }
        if (replies.size() == commands.size()) {
            return replies;
        }
        why = context_->errstr;
        redisFree(context_);
        context_ = nullptr;
    }
    throw communicator_error(fmt::format("lost the Redis server at {}: {}", address_.describe(), why));
}

}  // namespace maf
