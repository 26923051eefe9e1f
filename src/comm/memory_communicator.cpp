#include "comm/memory_communicator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <iterator>
#include <thread>

namespace maf {

memory_communicator::memory_communicator(config_reader& config, const communicator_options& options)
    : staged_(options.staged) {
    static_cast<void>(config);  // no settings; finish() still rejects unknown keys
}

void memory_communicator::request_stop(std::string_view) {
    stopped_.store(true, std::memory_order_release);
}

void memory_communicator::check_type(std::string_view channel, std::string_view id, const slot& s, const codec& c) {
    if (s.type->type != c.type) {
        throw communicator_error(fmt::format("state \"{}\" on channel \"{}\" is a {}, read as a {}", id, channel,
                                             s.type->type_name, c.type_name));
    }
}

std::pair<memory_communicator::channel_store*, memory_communicator::slot*> memory_communicator::slot_of(
    std::string_view channel, std::string_view id) {
    {
        const std::shared_lock lock(mutex_);
        const auto ch = channels_.find(channel);
        if (ch != channels_.end()) {
            const auto s = ch->second.index.find(id);
            if (s != ch->second.index.end()) {
                return {&ch->second, s->second};
            }
        }
    }
    const std::unique_lock lock(mutex_);  // a new id: rare
    auto ch = channels_.find(channel);
    if (ch == channels_.end()) {
        ch = channels_.try_emplace(std::string(channel)).first;
    }
    auto& store = ch->second;
    const auto found = store.index.find(id);  // another thread may have made it meanwhile
    if (found != store.index.end()) {
        return {&store, found->second};
    }
    auto& made = store.slots.emplace_back(named_slot{std::string(id), {}});
    store.index.emplace(made.id, &made.value);
    return {&store, &made.value};
}

memory_communicator::shard& memory_communicator::my_shard() {
    // Each thread claims a shard of its own, starting at a hash of its id (ids are aligned addresses, so
    // their bits are mixed first); with more threads than shards, the later ones share.
    const auto me = std::this_thread::get_id();
    std::uint64_t h = std::hash<std::thread::id>{}(me);
    h ^= h >> 33U;
    h *= 0xff51afd7ed558ccdULL;
    h ^= h >> 33U;
    const std::size_t first = h % shard_count;
    for (std::size_t k = 0; k < shard_count; ++k) {
        shard& s = shards_[(first + k) % shard_count];
        auto owner = s.owner.load(std::memory_order_acquire);
        if (owner == me || (owner == std::thread::id{} && s.owner.compare_exchange_strong(owner, me))) {
            return s;
        }
    }
    return shards_[first];
}

void memory_communicator::do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                                     const codec& c) {
    auto [ch, target] = slot_of(channel, id);
    publish_to(ch, target, std::move(state), c);
}

void* memory_communicator::do_place(std::string_view channel, std::string_view id) {
    auto [ch, target] = slot_of(channel, id);
    const std::lock_guard lock(places_mutex_);
    return places_.emplace_back(std::make_unique<place_handle>(place_handle{ch, target})).get();
}

void memory_communicator::do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) {
    const auto* handle = static_cast<const place_handle*>(where.slot);
    publish_to(handle->channel, handle->target, std::move(state), c);
}

void memory_communicator::publish_to(channel_store* ch, slot* target, std::shared_ptr<const void> state,
                                     const codec& c) {
    if (staged_) {
        // The lookups and the freeing of replaced states happen here, on the threads of the tick, so
        // that the commit between ticks is only a swap per publish.
        shard& s = my_shard();
        const std::lock_guard lock(s.mutex);
        s.released.clear();
        s.pending.push_back({ch, target, {std::move(state), &c}});
        return;
    }
    const std::unique_lock lock(mutex_);
    *target = {std::move(state), &c};
    ++ch->version;
    epoch_.fetch_add(1, std::memory_order_release);
}

void memory_communicator::do_publish_all(std::vector<staged_state>& batch) {
    if (staged_) {
        communicator::do_publish_all(batch);
        return;
    }
    const std::unique_lock lock(mutex_);
    for (auto& s : batch) {
        const auto* handle = static_cast<const place_handle*>(s.where->slot);
        std::swap(handle->target->state, s.state);  // the replaced state is dropped by the caller
        handle->target->type = s.type;
        ++handle->channel->version;
    }
    epoch_.fetch_add(1, std::memory_order_release);
}

void memory_communicator::commit() {
    if (!staged_) {
        return;
    }
    bool changed = false;
    const std::unique_lock lock(mutex_);
    for (auto& s : shards_) {
        const std::lock_guard shard_lock(s.mutex);
        for (auto& p : s.pending) {
            std::swap(*p.target, p.value);
            ++p.channel->version;
        }
        changed = changed || !s.pending.empty();
        std::move(s.pending.begin(), s.pending.end(), std::back_inserter(s.released));
        s.pending.clear();
    }
    if (changed) {
        epoch_.fetch_add(1, std::memory_order_release);
    }
}

template <class F>
void memory_communicator::visit(std::string_view channel, const codec& c, F&& fn) const {
    const auto ch = channels_.find(channel);
    if (ch == channels_.end()) {
        return;
    }
    const auto& slots = ch->second.by_id();
    // The states live wherever their publishers allocated them: fetch a few ahead so that reading them
    // does not wait for memory at every entry.
    constexpr std::size_t ahead = 8;
    for (std::size_t k = 0; k < slots.size(); ++k) {
        if (k + ahead < slots.size()) {
            __builtin_prefetch(slots[k + ahead]);
        }
        const named_slot& s = *slots[k];
        if (s.value.state) {  // a slot made by a publish that is not committed yet
            check_type(channel, s.id, s.value, c);
            fn(s.id, s.value.state);
        }
    }
}

const std::vector<const memory_communicator::named_slot*>& memory_communicator::channel_store::by_id() const {
    const std::lock_guard lock(order_mutex_);
    if (order_.size() != slots.size()) {  // slots are only ever added (under mutex_ held exclusively)
        order_.clear();
        for (const auto& s : slots) {
            order_.push_back(&s);
        }
        std::sort(order_.begin(), order_.end(), [](const auto* a, const auto* b) { return a->id < b->id; });
    }
    return order_;
}

std::size_t memory_communicator::size_of(std::string_view channel) const {
    const auto ch = channels_.find(channel);
    return ch == channels_.end() ? 0 : ch->second.slots.size();
}

std::vector<erased_entry> memory_communicator::do_read_all(std::string_view channel, const codec& c) {
    const std::shared_lock lock(mutex_);
    std::vector<erased_entry> out;
    out.reserve(size_of(channel));
    visit(channel, c, [&](const std::string& id, const std::shared_ptr<const void>& state) {
        out.push_back({id, state});
    });
    return out;
}

std::shared_ptr<const void> memory_communicator::do_read(std::string_view channel, std::string_view id,
                                                         const codec& c) {
    const std::shared_lock lock(mutex_);
    const auto ch = channels_.find(channel);
    if (ch == channels_.end()) {
        return nullptr;
    }
    const auto it = ch->second.index.find(id);
    if (it == ch->second.index.end() || !it->second->state) {
        return nullptr;
    }
    check_type(channel, id, *it->second, c);
    return it->second->state;
}

void memory_communicator::clear() {
    for (auto& s : shards_) {
        const std::lock_guard lock(s.mutex);
        s.pending.clear();
        s.released.clear();
    }
    const std::unique_lock lock(mutex_);
    for (auto& [name, ch] : channels_) {
        for (auto& s : ch.slots) {
            s.value = {};
        }
        ++ch.version;
    }
    epoch_.fetch_add(1, std::memory_order_release);
}

std::shared_ptr<const void> memory_communicator::do_derive(std::string_view channel, const codec& c,
                                                           std::type_index derived, const erased_make& make) {
    // Fast path: this thread's shard already holds the value for the current epoch. The shard's lock is not
    // held while the channel's are taken below: commit() takes them in the other order.
    const std::uint64_t epoch = epoch_.load(std::memory_order_acquire);
    shard& mine = my_shard();
    const std::pair<std::string, std::type_index> key{std::string(channel), derived};
    {
        const std::lock_guard mine_lock(mine.mutex);
        const auto& local = mine.derived[key];
        if (local.second && local.first == epoch) {
            return local.second;
        }
    }
    // Else the first caller after a change of the channel builds it; the others share it.
    std::shared_ptr<const void> value;
    {
        const std::lock_guard lock(derived_mutex_);
        const std::shared_lock read(mutex_);  // held while `make` reads the states in place
        const auto ch = channels_.find(channel);
        const std::uint64_t version = ch == channels_.end() ? 0 : ch->second.version;
        auto& cached = derived_[key];
        if (!cached.value || cached.version != version) {
            std::vector<erased_view> views;
            views.reserve(size_of(channel));
            visit(channel, c, [&](const std::string& id, const std::shared_ptr<const void>& state) {
                views.push_back({id, state.get()});
            });
            cached = {version, make(views)};
        }
        value = cached.value;
    }
    // This shard's copy gets a control block of its own, so that the threads taking copies of it do not
    // all count references on one shared cache line.
    auto holder = std::make_shared<const std::shared_ptr<const void>>(std::move(value));
    std::shared_ptr<const void> copy(holder, holder->get());
    const std::lock_guard mine_lock(mine.mutex);
    mine.derived[key] = {epoch, copy};
    return copy;
}

}  // namespace maf
