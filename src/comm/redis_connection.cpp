#include "comm/redis_connection.hpp"

#include <algorithm>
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
    // Keep the read buffer between replies: hiredis frees one of more than 16 KiB after each, and a channel of
    // hundreds of states is read every period.
    context->reader->maxbuf = 0;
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

sigpipe_guard::sigpipe_guard() {
    sigset_t pending;
    sigpending(&pending);
    pending_before_ = sigismember(&pending, SIGPIPE) == 1;
    sigset_t pipe;
    sigemptyset(&pipe);
    sigaddset(&pipe, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe, &before_);
}

sigpipe_guard::~sigpipe_guard() {
    sigset_t pending;
    sigpending(&pending);
    if (!pending_before_ && sigismember(&pending, SIGPIPE) == 1) {
        sigset_t pipe;
        sigemptyset(&pipe);
        sigaddset(&pipe, SIGPIPE);
        const timespec now{};
        static_cast<void>(sigtimedwait(&pipe, nullptr, &now));
    }
    pthread_sigmask(SIG_SETMASK, &before_, nullptr);
}

int flat_reply::read(redisContext* context) {
    static redisReplyObjectFunctions functions{on_string, on_array, on_integer, on_nil, [](void*) {}};
    type_ = REDIS_REPLY_NIL;
    bytes_.clear();
    spans_.clear();
    redisReader* reader = context->reader;
    redisReplyObjectFunctions* const own = reader->fn;
    void* const own_data = reader->privdata;
    reader->fn = &functions;
    reader->privdata = this;
    void* raw = nullptr;
    const int status = redisGetReply(context, &raw);
    if (status != REDIS_OK) {
        reader->reply = nullptr;  // a reply half read is this one, which hiredis's free must not see
        type_ = REDIS_REPLY_ERROR;
    }
    reader->fn = own;
    reader->privdata = own_data;
    return status;
}

void* flat_reply::element(const redisReadTask* task, std::string_view bytes) {
    auto* self = static_cast<flat_reply*>(task->privdata);
    if (task->parent == nullptr) {
        self->type_ = task->type;
        self->bytes_.assign(bytes);
    } else if (task->parent->parent == nullptr) {
        self->spans_.emplace_back(self->bytes_.size(), bytes.size());
        self->bytes_.append(bytes);
    }
    return self;  // hiredis takes a null object for a lack of memory
}

void* flat_reply::on_string(const redisReadTask* task, char* str, std::size_t len) {
    return element(task, std::string_view(str, len));
}

void* flat_reply::on_array(const redisReadTask* task, int elements) {
    auto* self = static_cast<flat_reply*>(task->privdata);
    if (task->parent == nullptr) {
        self->type_ = REDIS_REPLY_ARRAY;
        self->spans_.reserve(static_cast<std::size_t>(std::max(elements, 0)));
        return self;
    }
    return element(task, {});
}

void* flat_reply::on_integer(const redisReadTask* task, long long value) {
    return element(task, std::to_string(value));
}

void* flat_reply::on_nil(const redisReadTask* task) {
    return element(task, {});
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
    const sigpipe_guard no_sigpipe;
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
