#include "comm/memory_communicator.hpp"

#include <fmt/format.h>

#include <iterator>
#include <thread>

namespace maf {

memory_communicator::memory_communicator(config_reader& config, const communicator_options& options)
    : staged_(options.staged) {
    static_cast<void>(config);  // no settings; finish() still rejects unknown keys
}

void memory_communicator::request_stop(std::string_view) { stopped_.store(true, std::memory_order_release); }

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
        ch = channels_.emplace(std::string(channel), channel_store{}).first;
    }
    auto [node, inserted] = ch->second.ordered.try_emplace(std::string(id));
    if (inserted) {
        ch->second.index.emplace(node->first, &node->second);
    }
    return {&ch->second, &node->second};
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

std::vector<erased_entry> memory_communicator::do_read_all(std::string_view channel, const codec& c) {
    const std::shared_lock lock(mutex_);
    std::vector<erased_entry> out;
    const auto ch = channels_.find(channel);
    if (ch == channels_.end()) {
        return out;
    }
    out.reserve(ch->second.ordered.size());
    for (const auto& [id, s] : ch->second.ordered) {
        if (s.state) {  // a slot made by a publish that is not committed yet
            check_type(channel, id, s, c);
            out.push_back({id, s.state});
        }
    }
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
        for (auto& [id, s] : ch.ordered) {
            s = {};
        }
        ++ch.version;
    }
    epoch_.fetch_add(1, std::memory_order_release);
}

std::shared_ptr<const void> memory_communicator::do_derive(
    std::string_view channel, const codec& c, std::type_index derived,
    const std::function<std::shared_ptr<const void>(std::vector<erased_entry>)>& make) {
    // Fast path: this thread's shard already holds the value for the current epoch.
    const std::uint64_t epoch = epoch_.load(std::memory_order_acquire);
    shard& mine = my_shard();
    const std::lock_guard mine_lock(mine.mutex);
    auto& local = mine.derived[{std::string(channel), derived}];
    if (local.second && local.first == epoch) {
        return local.second;
    }
    // Else the first caller after a change of the channel builds it; the others share it.
    const std::lock_guard lock(derived_mutex_);
    std::uint64_t version = 0;
    {
        const std::shared_lock read(mutex_);
        const auto ch = channels_.find(channel);
        version = ch == channels_.end() ? 0 : ch->second.version;
    }
    auto& cached = derived_[{std::string(channel), derived}];
    if (!cached.value || cached.version != version) {
        cached = {version, make(do_read_all(channel, c))};
    }
    // This shard's copy gets a control block of its own, so that the threads taking copies of it do not
    // all count references on one shared cache line.
    auto holder = std::make_shared<const std::shared_ptr<const void>>(cached.value);
    local = {epoch, std::shared_ptr<const void>(holder, holder->get())};
    return local.second;
}

}  // namespace maf
