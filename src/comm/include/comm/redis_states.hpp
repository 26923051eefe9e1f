#pragma once
// What RedisCommunicator decoded of each channel it read, so that a value read again unchanged is not decoded again.

#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <typeindex>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <spdlog/logger.h>

#include "comm/redis_connection.hpp"
#include "maf/communicator.hpp"

namespace maf {

/// The states last read of each channel, with the reply they came from: a value read again unchanged (a drone
/// that hovers, an environment's points) is not decoded again. The new reply is compared with the last one in
/// place: two buffers read front to back, not a string per state, which with hundreds of processes on two cores
/// is a cache miss each (a step of a process per drone took a third more CPU). A value that is not a valid state
/// (a foreign HSET) is skipped with a warning naming its key and id, once per id.
class decoded_states {
public:
    /// `server`: "host:port", for the warnings.
    decoded_states(std::string server, std::shared_ptr<spdlog::logger> log)
        : server_(std::move(server)), log_(std::move(log)) {}

    /// The states of `reply`, an HGETALL of `key` (the channel `channel`), matched to those of the last read.
    /// The reply becomes the channel's last one, and `reply` holds the buffer of the one before, to be read into
    /// again. The caller serialises `entries_of` and `forget`.
    [[nodiscard]] std::vector<erased_entry> entries_of(const std::string& key, std::string_view channel,
                                                       flat_reply& reply, const codec& c);
    /// The state in `text` (of `id` under `key`), or nullptr (and a warning, once per id) when it is not a valid
    /// one; a state of another type is an error, as in every communicator. Safe from any thread.
    [[nodiscard]] std::shared_ptr<const void> decode_or_skip(std::string_view key, std::string_view channel,
                                                             std::string_view id, std::string_view text,
                                                             const codec& c);
    /// Every channel is decoded afresh at its next read.
    void forget();

private:
    struct decoded_state {
        std::shared_ptr<const void> state;  ///< null when the bytes are not a valid state
        std::type_index type;               ///< of the codec that decoded them
    };
    struct decoded_channel {
        flat_reply last;                    ///< the last HGETALL: the ids and bytes of `states`, by position
        std::vector<decoded_state> states;  ///< in the order of `last`
        std::vector<erased_entry> by_id;    ///< the valid states sorted by id: what a read returns
        std::vector<std::size_t> slot;      ///< where in `by_id` each valid state of `states` is
    };

    std::string server_;
    std::shared_ptr<spdlog::logger> log_;
    std::unordered_map<std::string, decoded_channel> channels_;  ///< by channel key
    std::mutex skipped_mutex_;
    std::unordered_set<std::string> skipped_;  ///< "channel\nid" of the states warned about
};

}  // namespace maf
