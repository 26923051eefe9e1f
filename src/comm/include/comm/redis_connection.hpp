#pragma once
// A connection to a Redis server, as RedisCommunicator, `maf host` and the root's host supervision make it.

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <hiredis/hiredis.h>

namespace maf {

/// Where a Redis server is and how to log in to it.
struct redis_address {
    std::string host = "localhost";
    int port = 6400;
    int db = 0;
    std::string password_env;  ///< the environment variable holding the password; empty: no AUTH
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

/// A plain blocking connection for the small protocols of hosts: each `run` is one pipeline; a broken
/// connection is made again once per call. Errors throw communicator_error naming the server.
class redis_connection {
public:
    explicit redis_connection(redis_address address);  ///< connects, or throws saying how to fix it
    redis_connection(const redis_connection&) = delete;
    redis_connection& operator=(const redis_connection&) = delete;
    ~redis_connection();

    std::vector<redis_reply> run(const std::vector<std::vector<std::string>>& commands);
    [[nodiscard]] const redis_address& address() const noexcept { return address_; }

private:
    redis_address address_;
    redisContext* context_ = nullptr;
};

}  // namespace maf
