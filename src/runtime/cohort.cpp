#include "runtime/cohort.hpp"

#include <algorithm>
#include <iterator>

namespace maf {

read_cache::channel_copy* read_cache::copy_of(std::string_view channel, bool make, std::unique_lock<std::mutex>& lock) {
    channel_copy* copy = nullptr;
    {
        const std::lock_guard guard(mutex_);
        auto at = channels_.find(channel);
        if (at == channels_.end() && make) {
            at = channels_.try_emplace(std::string(channel)).first;
        }
        if (at == channels_.end()) {
            return nullptr;
        }
        copy = &at->second;
    }
    lock = std::unique_lock(copy->mutex);
    return copy;
}

read_cache::channel_copy* read_cache::fresh_copy(std::string_view channel, const codec& c,
                                                 std::unique_lock<std::mutex>& lock) {
    channel_copy* copy = copy_of(channel, true, lock);
    const auto now = epoch_.load(std::memory_order_acquire);
    if (copy->epoch == now) {
        // Read as two types in one step is a mistake, which the inner communicator names.
        return copy->type->type == c.type ? copy : nullptr;
    }
    // The other channels read last step are fetched along, in the same round trip: a drone reads the drones
    // and the world every period. Those another thread is fetching are left to it.
    std::vector<channel_read> reads{{channel, &c}};
    std::vector<channel_copy*> copies{copy};
    std::vector<std::unique_lock<std::mutex>> held;
    {
        const std::lock_guard guard(mutex_);
        for (auto& [name, other] : channels_) {
            if (&other == copy) {
                continue;  // locked by this thread already
            }
            std::unique_lock other_lock(other.mutex, std::try_to_lock);
            if (other_lock.owns_lock() && other.type != nullptr && other.epoch != now) {
                reads.push_back({name, other.type});
                copies.push_back(&other);
                held.push_back(std::move(other_lock));
            }
        }
    }
    auto fetched = read_all_many_of(inner_, reads);
    for (std::size_t i = 0; i < copies.size(); ++i) {
        auto& to = *copies[i];
        // The derived values (a drone's spatial index) stay while the channel holds the same states: the
        // communicator hands back the state it decoded before for a value that did not change.
        const auto same = [](const erased_entry& a, const erased_entry& b) {
            return a.state == b.state && a.id == b.id;
        };
        if (to.type != reads[i].type ||
            !std::equal(to.entries.begin(), to.entries.end(), fetched[i].begin(), fetched[i].end(), same)) {
            to.derived.clear();
        }
        to.entries = std::move(fetched[i]);
        to.type = reads[i].type;
        to.epoch = now;
    }
    return copy;
}

std::vector<erased_entry> read_cache::do_read_all(std::string_view channel, const codec& c) {
    std::unique_lock<std::mutex> lock;
    if (auto* copy = fresh_copy(channel, c, lock)) {
        return copy->entries;
    }
    return read_all_of(inner_, channel, c);
}

std::shared_ptr<const void> read_cache::do_read(std::string_view channel, std::string_view id, const codec& c) {
    {
        // One state of a channel already fetched this step comes from the copy; otherwise it is one small read.
        std::unique_lock<std::mutex> lock;
        const channel_copy* copy = copy_of(channel, false, lock);
        if (copy != nullptr && copy->epoch == epoch_.load(std::memory_order_acquire) && copy->type->type == c.type) {
            const auto it = std::lower_bound(copy->entries.begin(), copy->entries.end(), id,
                                             [](const erased_entry& e, std::string_view key) { return e.id < key; });
            return it != copy->entries.end() && it->id == id ? it->state : nullptr;
        }
    }
    return read_of(inner_, channel, id, c);
}

std::shared_ptr<const void> read_cache::do_derive(std::string_view channel, const codec& c, std::type_index derived,
                                                  const erased_make& make) {
    std::unique_lock<std::mutex> lock;
    auto* copy = fresh_copy(channel, c, lock);
    if (copy == nullptr) {
        return derive_of(inner_, channel, c, derived, make);
    }
    auto& value = copy->derived[derived];
    if (!value) {
        value = make(views_of(copy->entries));
    }
    return value;
}

communicator::place& member_communicator::inner_place(std::string_view channel, std::string_view id) {
    const std::lock_guard lock(places_.mutex);
    // A member publishes under one or two keys: a scan beats a map.
    for (auto* p : mine_) {
        if (p->channel == channel && p->id == id) {
            return *p;
        }
    }
    return *mine_.emplace_back(&places_.places.emplace_back(inner_.place_of(channel, id)));
}

void member_communicator::stage(const place& inner, std::shared_ptr<const void> state, const codec& c) {
    auto& mine = staged_.mine();
    const std::lock_guard lock(mine.mutex);
    mine.value.released.clear();
    mine.value.pending.push_back({&inner, std::move(state), &c});
}

void member_communicator::do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                                     const codec& c) {
    stage(inner_place(channel, id), std::move(state), c);
}

void* member_communicator::do_place(std::string_view channel, std::string_view id) {
    return &inner_place(channel, id);
}

void member_communicator::do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) {
    stage(*static_cast<const place*>(where.slot), std::move(state), c);
}

void member_communicator::do_publish_all(std::vector<staged_state>& batch) {
    for (auto& s : batch) {  // a place of this communicator has its inner place; any other is looked up
        s.where = s.where->slot != nullptr ? static_cast<const place*>(s.where->slot)
                                           : &inner_place(s.where->channel, s.where->id);
    }
    auto& mine = staged_.mine();
    const std::lock_guard lock(mine.mutex);
    mine.value.released.clear();
    std::move(batch.begin(), batch.end(), std::back_inserter(mine.value.pending));
    batch.clear();  // nothing is replaced until the commit
}

void cohort_publisher::commit() {
    auto& shards = staged_.all();
    std::array<std::size_t, staged_publishes::size> ends{};
    for (std::size_t k = 0; k < shards.size(); ++k) {
        const std::lock_guard lock(shards[k].mutex);
        auto& pending = shards[k].value.pending;
        std::move(pending.begin(), pending.end(), std::back_inserter(batch_));
        pending.clear();
        ends[k] = batch_.size();
    }
    if (batch_.empty()) {
        return;
    }
    // Given back even when the publish throws: the states of a failed commit are not sent twice.
    struct give_back {
        std::vector<communicator::staged_state>& batch;
        decltype(shards)& to;
        const decltype(ends)& at;
        ~give_back() {
            std::size_t from = 0;
            for (std::size_t k = 0; k < to.size(); ++k) {
                const std::lock_guard lock(to[k].mutex);
                const auto first = batch.begin() + static_cast<std::ptrdiff_t>(from);
                const auto last = batch.begin() + static_cast<std::ptrdiff_t>(at[k]);
                to[k].value.released.assign(std::make_move_iterator(first), std::make_move_iterator(last));
                from = at[k];
            }
            batch.clear();
        }
    } const back{batch_, shards, ends};
    inner_.publish_all(batch_);
    begin();  // what the members read next includes what they just published
}

}  // namespace maf
