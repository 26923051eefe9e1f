#pragma once
// Shares states through a Redis server, across processes and machines.

#include <chrono>
#include <functional>
#include <mutex>
#include <span>
#include <string>
#include <typeindex>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "comm/redis_connection.hpp"
#include "comm/redis_states.hpp"
#include "maf/communicator.hpp"
#include "maf/registry.hpp"

namespace maf {

/// Config: host ("localhost"), port (6400), db (0), password_env (name of the environment variable
/// holding the password; the password itself is never in a config or record), namespace ("maf"),
/// reconnect_timeout_s (10), command_timeout_ms (2000), key_ttl_s (60: the run's keys expire this long after
/// the last process of the run touched them, so a killed run leaves nothing behind for long), encoding
/// ("json", or "msgpack": the same envelope in MessagePack, smaller and faster to decode; either is read
/// whatever the setting). A value that is not a valid state (a foreign HSET) is skipped with a warning naming
/// its key and id, once per id. Its tick barrier holds the processes of a virtual-clock run in lock step.
/// Keys and encodings: docs/state-encoding.md.
class redis_communicator final : public communicator {
public:
    redis_communicator(config_reader& config, const communicator_options& options);
    [[nodiscard]] static maf::config_keys config_keys();
    ~redis_communicator() override;

    void open() override;
    void request_stop(std::string_view reason) override;
    [[nodiscard]] bool stop_requested() override;
    [[nodiscard]] bool crosses_processes() const noexcept override { return true; }
    void clear() override;
    [[nodiscard]] std::string describe() const override;
    [[nodiscard]] std::unique_ptr<tick_barrier> make_barrier(std::string_view name, std::size_t parties) override;
    /// Keys under "<namespace>:<run id>:" for the run, "<namespace>:" for every run (redis_rendezvous.cpp).
    [[nodiscard]] std::unique_ptr<rendezvous> make_rendezvous(rendezvous_scope scope) override;

    /// The prefix of every key this communicator uses ("maf:<run id>").
    [[nodiscard]] const std::string& prefix() const noexcept { return prefix_; }
    /// The server and how to log in to it, for other connections of the run.
    [[nodiscard]] const redis_address& address() const noexcept { return address_; }

protected:
    void do_publish_all(std::vector<staged_state>& batch) override;
    void do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                    const codec& c) override;
    std::vector<erased_entry> do_read_all(std::string_view channel, const codec& c) override;
    std::vector<std::vector<erased_entry>> do_read_all_many(const std::vector<channel_read>& reads) override;
    std::shared_ptr<const void> do_read(std::string_view channel, std::string_view id, const codec& c) override;

private:
    class barrier;
    /// A second connection with the settings of `other` (a barrier blocks on its own).
    explicit redis_communicator(const redis_communicator& other);

    using reply_ptr = redis_reply;
    using argv = std::vector<std::string>;

    /// `call` on the connection, under mutex_; once the server is lost (reconnect_timeout_s passed), every
    /// later call throws at once with the same message.
    template <class Call>
    decltype(auto) guarded(Call&& call);
    /// redis_connection::run; with `refresh`, the keys it names get their PEXPIRE (see `expiries`).
    std::vector<reply_ptr> run(const std::vector<argv>& commands, bool refresh = true,
                               std::span<flat_reply> flats = {});
    /// redis_connection::send, with the PEXPIREs the keys are due.
    void send(std::vector<argv> commands);
    /// Reads the replies of what `send` sent: once it returns, the server has applied every publish so far. A
    /// barrier needs it before it arrives, since its own connection is not ordered with this one (a shard's
    /// large publishes were still arriving when the others read, and the records differed from run to run).
    void flush();
    /// The HSETs of `commands` (in order) as one HSET per key, with every field and value of that key.
    [[nodiscard]] static std::vector<argv> merged(std::vector<argv> commands);
    /// PEXPIRE for the keys of `commands` not refreshed in the last third of key_ttl_s (under mutex_).
    [[nodiscard]] std::vector<argv> expiries(const std::vector<argv>& commands);
    [[nodiscard]] std::string channel_key(std::string_view channel) const;
    [[nodiscard]] std::string encode(const void* state, const codec& c) const;

    redis_address address_;
    std::string namespace_;
    std::string prefix_;
    std::chrono::milliseconds reconnect_timeout_;
    std::chrono::milliseconds key_ttl_;
    bool msgpack_;
    std::shared_ptr<spdlog::logger> log_;

    std::mutex mutex_;
    redis_connection conn_;
    std::string lost_;  ///< why the server was given up on; empty while it is usable
    std::unordered_map<std::string, std::chrono::steady_clock::time_point> refreshed_;  ///< key: its last PEXPIRE
    std::uint64_t refreshed_at_ = 0;   ///< conn_.connections() when refreshed_ was last valid
    std::mutex read_mutex_;            ///< held by reads of whole channels: for replies_ and decoded_'s channels
    std::vector<flat_reply> replies_;  ///< the last HGETALLs' replies, their buffers kept from read to read
    decoded_states decoded_;
};

}  // namespace maf
