// RedisCommunicator's tick barrier: the processes of a virtual-clock run in lock step (docs/state-encoding.md).

#include <unistd.h>

#include <fmt/format.h>

#include "comm/redis_communicator.hpp"

namespace maf {

/// Parties add their name to the set of a generation (idempotent, so a command resent after a reconnect counts
/// once); the one that completes it pushes a token for each waiter, who block on the list. A waiter whose token
/// went missing finds the set complete when it looks again, every 100 ms.
class redis_communicator::barrier final : public tick_barrier {
public:
    barrier(redis_communicator& publisher, std::string_view name, std::size_t parties)
        : publisher_(publisher),
          conn_(publisher),
          key_(fmt::format("{}:barrier:{}", publisher.prefix_, name)),
          parties_(parties),
          party_(fmt::format("{}", getpid())) {}

    bool arrive_and_wait(std::uint64_t generation, const std::function<bool()>& keep_waiting) override {
        publisher_.flush();
        const std::string set = fmt::format("{}:{}", key_, generation);
        const std::string go = set + ":go";
        const std::string ttl = std::to_string(conn_.key_ttl_.count());
        std::vector<argv> arrive{{"MULTI"}, {"SADD", set, party_}, {"SCARD", set},
                                 {"EXEC"},  {"PEXPIRE", set, ttl}, {"EXISTS", abandoned()}};
        if (generation >= 2) {  // everyone has passed generation - 2 to reach generation - 1
            const std::string old = fmt::format("{}:{}", key_, generation - 2);
            arrive.push_back({"DEL", old, old + ":go"});
        }
        const std::lock_guard lock(conn_.mutex_);
        auto replies = conn_.run(arrive, false);
        if (replies[5]->integer > 0) {
            return false;
        }
        const redisReply* exec = replies[3].get();
        if (exec->type == REDIS_REPLY_ARRAY && exec->elements == 2 &&
            static_cast<std::size_t>(exec->element[1]->integer) >= parties_) {
            if (parties_ > 1) {
                argv push{"RPUSH", go};
                push.insert(push.end(), parties_ - 1, "1");
                static_cast<void>(conn_.run({push, {"PEXPIRE", go, ttl}}, false));
            }
            return true;
        }
        for (;;) {
            // The token, or after 100 ms a look at the set and at whether the run was abandoned.
            replies = conn_.run({{"BLPOP", go, "0.1"}}, false);
            if (replies[0]->type == REDIS_REPLY_ARRAY) {
                return true;
            }
            replies = conn_.run({{"SCARD", set}, {"EXISTS", abandoned()}}, false);
            if (static_cast<std::size_t>(replies[0]->integer) >= parties_) {
                return true;
            }
            if (replies[1]->integer > 0 || !keep_waiting()) {
                return false;
            }
        }
    }

    void abandon() override {
        const std::lock_guard lock(conn_.mutex_);
        static_cast<void>(conn_.run({{"SET", abandoned(), "1", "PX", std::to_string(conn_.key_ttl_.count())}}, false));
    }

private:
    [[nodiscard]] std::string abandoned() const { return key_ + ":abandoned"; }

    redis_communicator& publisher_;
    redis_communicator conn_;
    std::string key_;
    std::size_t parties_;
    std::string party_;
};

std::unique_ptr<tick_barrier> redis_communicator::make_barrier(std::string_view name, std::size_t parties) {
    return std::make_unique<barrier>(*this, name, parties);
}

}  // namespace maf
