#pragma once
// A connection to a Redis server, as RedisCommunicator, `maf host` and the root's host supervision make it.

#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <hiredis/hiredis.h>
#include <signal.h>
#include <spdlog/logger.h>

#include "maf/communicator.hpp"

namespace maf {

/// Where a Redis server is and how to log in to it.
struct redis_address {
    std::string host = "localhost";
    int port = 6400;
    int db = 0;
    std::string password_env;  ///< the environment variable holding the password; empty: no AUTH
    std::string user;          ///< the ACL user the password is of (Redis 6 and later); empty: the default user
    std::chrono::milliseconds timeout{2000};

    [[nodiscard]] std::string describe() const;  ///< "host:port"
};

/// Connects to `address`, sends AUTH (when it has a password) and SELECT, and PINGs. Null on failure, with the
/// reason in `why`.
[[nodiscard]] redisContext* connect_redis(const redis_address& address, std::string& why);

/// Appends one command (binary-safe arguments) to `context`'s pipeline.
void redis_append(redisContext* context, const std::vector<std::string>& args);

/// How Redis replies are freed.
struct redis_reply_deleter {
    void operator()(redisReply* r) const { freeReplyObject(r); }
};
using redis_reply = std::unique_ptr<redisReply, redis_reply_deleter>;

/// Blocks SIGPIPE in this thread while it lives, and discards one raised meanwhile: a write to a server that went
/// away must fail (and be retried or reported), not kill the process.
class sigpipe_guard {
public:
    sigpipe_guard();
    sigpipe_guard(const sigpipe_guard&) = delete;
    sigpipe_guard& operator=(const sigpipe_guard&) = delete;
    ~sigpipe_guard();

private:
    sigset_t before_{};
    bool pending_before_ = false;
};

/// A reply read into one buffer instead of an object per element. An HGETALL of a channel of thousands of states
/// then costs one copy of its bytes, where hiredis's own replies allocate twice per element.
class flat_reply {
public:
    /// Reads the next reply of `context` into this one; REDIS_OK, or REDIS_ERR with the reason in
    /// `context->errstr` as redisGetReply. Nested arrays are not kept (no command maf reads this way has them).
    int read(redisContext* context);

    [[nodiscard]] int type() const noexcept { return type_; }  ///< REDIS_REPLY_ARRAY, _STRING, _ERROR, ...
    [[nodiscard]] std::size_t size() const noexcept { return spans_.size(); }  ///< elements of an array
    [[nodiscard]] std::string_view operator[](std::size_t i) const {
        return std::string_view(bytes_).substr(spans_[i].first, spans_[i].second);
    }
    [[nodiscard]] std::string_view text() const noexcept { return bytes_; }  ///< of a string, status or error

private:
    static void* on_string(const redisReadTask* task, char* str, std::size_t len);
    static void* on_array(const redisReadTask* task, int elements);
    static void* on_integer(const redisReadTask* task, long long value);
    static void* on_nil(const redisReadTask* task);
    static void* element(const redisReadTask* task, std::string_view bytes);

    int type_ = REDIS_REPLY_NIL;
    std::string bytes_;                                       ///< every string of the reply, back to back
    std::vector<std::pair<std::size_t, std::size_t>> spans_;  ///< offset and length of each element
};

/// The server could not be reached (or reached again) in time; a refused command is a plain communicator_error.
class redis_unreachable : public communicator_error {
public:
    using communicator_error::communicator_error;
};

/// A blocking, pipelined connection, the one way maf talks to Redis (RedisCommunicator, its barrier, the hosts'
/// rendezvous). It connects at the first use. When the connection fails it connects again with backoff (50 ms
/// doubling to 1 s) for up to `reconnect_for`, at least once, and sends again what the server may not have
/// applied; then it throws redis_unreachable naming the server. A reply that is an error throws
/// communicator_error.
class redis_connection {
public:
    using argv = std::vector<std::string>;

    /// `log`, when given, hears of a lost server and of the reconnection.
    explicit redis_connection(redis_address address, std::chrono::milliseconds reconnect_for = {},
                              std::shared_ptr<spdlog::logger> log = nullptr);
    redis_connection(const redis_connection&) = delete;
    redis_connection& operator=(const redis_connection&) = delete;
    ~redis_connection();  ///< reads the replies still unread first: closing with them unread resets the connection

    /// Connects now; empty on success, else the reason.
    [[nodiscard]] std::string connect();
    /// Sends `commands`, then `trailing`, in one pipeline and returns the replies of `commands`, then those of
    /// `trailing`. The replies of the first commands go to `flats` (their places in the result are empty). The replies
    /// of what `send` sent are read first, and those commands sent again after a reconnect.
    std::vector<redis_reply> run(const std::vector<argv>& commands, std::span<flat_reply> flats = {},
                                 const std::vector<argv>& trailing = {});
    /// Sends `commands` without waiting for their replies: the next `run` reads them, and names one that was
    /// refused. This spares a process a wakeup per publish, which is much of its CPU when it runs one drone.
    void send(std::vector<argv> commands);
    /// Reads the replies of what `send` sent: once it returns, the server has applied all of it.
    void flush();
    /// How many times it has connected: a change means the server may have lost what it held.
    [[nodiscard]] std::uint64_t connections() const noexcept { return connections_; }
    [[nodiscard]] const redis_address& address() const noexcept { return address_; }

private:
    void disconnect();
    /// One attempt at the pipeline; the replies, or fewer than were sent when the connection failed.
    std::vector<redis_reply> attempt(const std::vector<argv>& commands, std::span<flat_reply> flats,
                                     const std::vector<argv>& trailing);

    redis_address address_;
    std::chrono::milliseconds reconnect_for_;
    std::shared_ptr<spdlog::logger> log_;
    redisContext* context_ = nullptr;
    std::uint64_t connections_ = 0;
    std::vector<argv> unread_;  ///< sent by `send`, their replies not read yet
};

}  // namespace maf
