#include "comm/redis_states.hpp"

#include <algorithm>
#include <unordered_map>

#include <fmt/format.h>

#include "maf/state_reader.hpp"

namespace maf {

std::shared_ptr<const void> decoded_states::decode_or_skip(std::string_view key, std::string_view channel,
                                                           std::string_view id, std::string_view text, const codec& c) {
    if (c.decode_envelope != nullptr) {
        if (auto state = c.decode_envelope(text)) {
            return state;
        }
    }
    const bool packed = is_msgpack_envelope(text);
    const json envelope = packed ? json::from_msgpack(text, true, false) : json::parse(text, nullptr, false);
    std::string reason;
    if (envelope.is_discarded()) {
        reason = fmt::format("its {} bytes are not {}", text.size(), packed ? "MessagePack" : "JSON");
    } else if (!envelope.is_object() || !envelope.contains("state") || !envelope.contains("type") ||
               !envelope["type"].is_string()) {
        reason = "it is not maf's {\"type\", \"state\"} envelope";
    } else {
        const auto& type = envelope["type"].get_ref<const std::string&>();
        if (type != c.type_name) {  // a mistake in the experiment, an error in every communicator
            throw communicator_error(
                fmt::format("state \"{}\" on channel \"{}\" is a {}, read as a {}", id, channel, type, c.type_name));
        }
        try {
            return c.decode(envelope["state"]);
        } catch (const std::exception& e) {
            reason = fmt::format("it is not a valid {}: {}", c.type_name, e.what());
        }
    }
    const std::lock_guard lock(skipped_mutex_);
    if (skipped_.insert(fmt::format("{}\n{}", channel, id)).second && log_) {
        log_->warn(
            "skipping the state of \"{}\" in {} at {}: {}. maf never writes such a value: another program "
            "wrote it. Later bad values of this id are skipped without a word",
            id, key, server_, reason);
    }
    return nullptr;
}

std::vector<erased_entry> decoded_states::entries_of(const std::string& key, std::string_view channel,
                                                     flat_reply& reply, const codec& c) {
    if (reply.type() != REDIS_REPLY_ARRAY) {
        return {};
    }
    const std::size_t n = reply.size() / 2;
    auto& known = channels_[key];
    // Redis returns a hash's fields in the same order while none is added or removed, so the states of the last
    // read are matched by position; only a change of ids rebuilds the list sorted by id.
    const flat_reply& last = known.last;
    bool rebuild = known.slot.size() != n || last.size() != reply.size();
    for (std::size_t i = 0; i < n && !rebuild; ++i) {
        rebuild = last[2 * i] != reply[2 * i];
    }
    constexpr std::size_t none = -1;
    std::vector<std::size_t> was;  // when the ids changed: where each state was in `last`
    if (rebuild) {
        known.slot.clear();
        std::unordered_map<std::string_view, std::size_t> before;
        for (std::size_t i = 0; i < known.states.size(); ++i) {
            before.emplace(last[2 * i], i);
        }
        std::vector<decoded_state> states;
        states.reserve(n);
        was.reserve(n);
        for (std::size_t i = 0; i < n; ++i) {
            const auto at = before.find(reply[2 * i]);
            was.push_back(at == before.end() ? none : at->second);
            states.push_back(at == before.end() ? decoded_state{nullptr, typeid(void)} : known.states[at->second]);
        }
        known.states = std::move(states);
    }
    try {
        for (std::size_t i = 0; i < n; ++i) {
            auto& s = known.states[i];
            const std::size_t from = was.empty() ? i : was[i];
            const std::string_view bytes = reply[2 * i + 1];
            if (s.type == c.type && from != none && last[2 * from + 1] == bytes) {
                continue;
            }
            auto state = decode_or_skip(key, channel, reply[2 * i], bytes, c);
            if (!rebuild) {
                if ((state == nullptr) != (s.state == nullptr)) {
                    rebuild = true;
                    known.slot.clear();
                } else if (state != nullptr) {
                    known.by_id[known.slot[i]].state = state;
                }
            }
            s.state = std::move(state);
            s.type = c.type;
        }
    } catch (const std::exception&) {
        known = {};  // `states` may no longer match `last`: the next read starts afresh
        throw;
    }
    std::swap(known.last, reply);
    if (rebuild) {
        std::vector<std::size_t> valid;
        for (std::size_t i = 0; i < n; ++i) {
            if (known.states[i].state) {
                valid.push_back(i);
            }
        }
        std::sort(valid.begin(), valid.end(),
                  [&](std::size_t a, std::size_t b) { return known.last[2 * a] < known.last[2 * b]; });
        known.by_id.clear();
        known.slot.assign(n, 0);
        for (const std::size_t i : valid) {
            known.slot[i] = known.by_id.size();
            known.by_id.push_back({std::string(known.last[2 * i]), known.states[i].state});
        }
    }
    return known.by_id;
}

void decoded_states::forget() {
    channels_.clear();
}

}  // namespace maf
