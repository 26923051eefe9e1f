// RedisCommunicator's rendezvous: the keys of `maf host` and the root's supervision of hosts (docs/distributed.md).

#include <fmt/format.h>

#include "comm/redis_communicator.hpp"
#include "comm/redis_connection.hpp"

namespace maf {

namespace {

std::string text_of(const redisReply* r) {
    return r != nullptr && (r->type == REDIS_REPLY_STRING || r->type == REDIS_REPLY_STATUS)
               ? std::string(r->str, r->len)
               : std::string();
}

/// `text` with Redis's glob characters escaped, for a MATCH pattern.
std::string glob_escaped(std::string_view text) {
    std::string out;
    for (const char c : text) {
        if (c == '*' || c == '?' || c == '[' || c == ']' || c == '\\') {
            out += '\\';
        }
        out += c;
    }
    return out;
}

/// Keys under `scope` ("maf:" or "maf:<run id>:"), on a connection of its own.
class redis_rendezvous final : public rendezvous {
public:
    redis_rendezvous(redis_address address, std::string scope) : conn_(std::move(address)), scope_(std::move(scope)) {}

    void put(std::string_view key, std::string_view value, std::chrono::milliseconds ttl) override {
        static_cast<void>(run({{"SET", at(key), std::string(value), "PX", std::to_string(ttl.count())}}));
    }
    bool contains(std::string_view key) override { return run({{"EXISTS", at(key)}})[0]->integer > 0; }
    std::optional<std::string> get(std::string_view key) override {
        auto r = run({{"GET", at(key)}});
        if (r[0]->type != REDIS_REPLY_STRING) {
            return std::nullopt;
        }
        return text_of(r[0].get());
    }
    void erase(std::string_view key) override { static_cast<void>(run({{"DEL", at(key)}})); }
    std::vector<std::string> keys_with(std::string_view prefix) override {
        std::vector<std::string> out;
        const std::string pattern = glob_escaped(at(prefix)) + "*";
        std::string cursor = "0";
        do {
            auto r = run({{"SCAN", cursor, "MATCH", pattern, "COUNT", "1000"}});
            cursor = text_of(r[0]->element[0]);
            for (std::size_t i = 0; i < r[0]->element[1]->elements; ++i) {
                out.push_back(text_of(r[0]->element[1]->element[i]).substr(scope_.size() + prefix.size()));
            }
        } while (cursor != "0");
        return out;
    }
    void push(std::string_view key, std::string_view value, std::chrono::milliseconds ttl) override {
        static_cast<void>(
            run({{"RPUSH", at(key), std::string(value)}, {"PEXPIRE", at(key), std::to_string(ttl.count())}}));
    }
    std::vector<std::string> pop(std::string_view key, std::size_t most, std::chrono::milliseconds wait) override {
        std::vector<std::string> out;
        auto r = run({{"LPOP", at(key), std::to_string(most)}});
        if (r[0]->type == REDIS_REPLY_ARRAY) {
            for (std::size_t i = 0; i < r[0]->elements; ++i) {
                out.push_back(text_of(r[0]->element[i]));
            }
        } else if (wait.count() > 0) {
            r = run({{"BLPOP", at(key), fmt::format("{:.3f}", static_cast<double>(wait.count()) / 1000)}});
            if (r[0]->type == REDIS_REPLY_ARRAY && r[0]->elements == 2) {
                out.push_back(text_of(r[0]->element[1]));
            }
        }
        return out;
    }
    std::string describe() const override { return conn_.address().describe(); }

private:
    [[nodiscard]] std::string at(std::string_view key) const { return scope_ + std::string(key); }
    std::vector<redis_reply> run(const std::vector<std::vector<std::string>>& commands) { return conn_.run(commands); }

    redis_connection conn_;  ///< one reconnection per call: the host's loop tries again a second later
    std::string scope_;
};

}  // namespace

std::unique_ptr<rendezvous> redis_communicator::make_rendezvous(rendezvous_scope scope) {
    return std::make_unique<redis_rendezvous>(address(), (scope == rendezvous_scope::run ? prefix_ : namespace_) + ":");
}

}  // namespace maf
