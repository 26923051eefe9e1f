#include "comm/redis_connection.hpp"

#include <algorithm>
#include <cstdlib>
#include <thread>
#include <utility>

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
        } else if (why = address.user.empty() ? command(context, {"AUTH", password})
                                              : command(context, {"AUTH", address.user, password});
                   !why.empty()) {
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

redis_connection::redis_connection(redis_address address, std::chrono::milliseconds reconnect_for,
                                   std::shared_ptr<spdlog::logger> log)
    : address_(std::move(address)), reconnect_for_(reconnect_for), log_(std::move(log)) {}

redis_connection::~redis_connection() {
    for (std::size_t i = 0; context_ != nullptr && i < unread_.size(); ++i) {
        void* raw = nullptr;
        if (redisGetReply(context_, &raw) != REDIS_OK) {
            break;
        }
        freeReplyObject(raw);
    }
    disconnect();
}

void redis_connection::disconnect() {
    if (context_ != nullptr) {
        redisFree(context_);
        context_ = nullptr;
    }
}

std::string redis_connection::connect() {
    disconnect();
    std::string why;
    context_ = connect_redis(address_, why);
    connections_ += context_ != nullptr ? 1 : 0;
    return why;
}

std::vector<redis_reply> redis_connection::attempt(const std::vector<argv>& commands, std::span<flat_reply> flats,
                                                   const std::vector<argv>& trailing) {
    for (const auto* list : {&commands, &trailing}) {
        for (const auto& args : *list) {
            redis_append(context_, args);
        }
    }
    const std::size_t expected = unread_.size() + commands.size() + trailing.size();
    std::vector<redis_reply> replies;
    replies.reserve(expected);
    for (std::size_t i = 0; i < expected; ++i) {
        const std::size_t own = i - unread_.size();  // the index in `commands`, once past what `send` sent
        if (i >= unread_.size() && own < flats.size()) {
            if (flats[own].read(context_) != REDIS_OK) {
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
    return replies;
}

std::vector<redis_reply> redis_connection::run(const std::vector<argv>& commands, std::span<flat_reply> flats,
                                               const std::vector<argv>& trailing) {
    const sigpipe_guard no_sigpipe;
    const auto give_up = std::chrono::steady_clock::now() + reconnect_for_;
    auto backoff = std::chrono::milliseconds(50);
    std::string failure;
    for (int attempt_no = 0;; ++attempt_no) {
        if (context_ == nullptr) {
            failure = connect();
            for (std::size_t i = 0; context_ != nullptr && i < unread_.size(); ++i) {
                redis_append(context_, unread_[i]);  // a new connection has none of them
            }
        }
        if (context_ != nullptr) {
            auto replies = attempt(commands, flats, trailing);
            if (replies.size() == unread_.size() + commands.size() + trailing.size()) {
                // Answered, even when refused below, where sending them again would not help.
                const std::vector<argv> answered = std::exchange(unread_, {});
                for (std::size_t i = 0; i < replies.size(); ++i) {
                    const std::size_t own = i - answered.size();
                    const bool flat = !replies[i];
                    if (flat ? flats[own].type() != REDIS_REPLY_ERROR : replies[i]->type != REDIS_REPLY_ERROR) {
                        continue;
                    }
                    const argv& args = i < answered.size()     ? answered[i]
                                       : own < commands.size() ? commands[own]
                                                               : trailing[own - commands.size()];
                    throw communicator_error(
                        fmt::format("Redis at {} refused {} {}: {}", address_.describe(), args.front(),
                                    args.size() > 1 ? args[1] : "",
                                    flat ? flats[own].text() : std::string_view(replies[i]->str, replies[i]->len)));
                }
                if (attempt_no > 0 && log_) {
                    log_->info("reconnected to Redis at {}", address_.describe());
                }
                replies.erase(replies.begin(), replies.begin() + static_cast<std::ptrdiff_t>(answered.size()));
                return replies;
            }
            failure = context_->errstr;
            disconnect();
        }
        if (attempt_no > 0 && std::chrono::steady_clock::now() >= give_up) {
            if (connections_ == 0) {
                throw redis_unreachable(fmt::format(
                    "cannot use the Redis server at {}: {}. Is redis-server running there, and reachable from this "
                    "machine?",
                    address_.describe(), failure));
            }
            throw redis_unreachable(
                fmt::format("lost the Redis server at {} ({}) and could not reconnect within {} s; "
                            "is redis-server still running?",
                            address_.describe(), failure, std::chrono::duration<double>(reconnect_for_).count()));
        }
        if (attempt_no == 0 && log_) {
            log_->warn("Redis at {} unreachable ({}); reconnecting for up to {} s", address_.describe(), failure,
                       std::chrono::duration<double>(reconnect_for_).count());
        }
        std::this_thread::sleep_for(backoff);
        backoff = std::min(backoff * 2, std::chrono::milliseconds(1000));
    }
}

void redis_connection::send(std::vector<argv> commands) {
    // Past a few periods' worth, the replies are read: a component that only publishes must not pile them up.
    constexpr std::size_t most_unread = 256;
    if (context_ == nullptr || unread_.size() + commands.size() > most_unread) {
        static_cast<void>(run(commands));  // reconnects, or throws saying the server is lost
        return;
    }
    const sigpipe_guard no_sigpipe;
    for (auto& args : commands) {
        redis_append(context_, args);
        unread_.push_back(std::move(args));
    }
    int done = 0;
    while (done == 0) {
        if (redisBufferWrite(context_, &done) != REDIS_OK) {
            disconnect();  // the next call reconnects and sends unread_ again
            return;
        }
    }
}

void redis_connection::flush() {
    if (!unread_.empty()) {
        static_cast<void>(run({}));
    }
}

}  // namespace maf
