#include "comm/memory_communicator.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace maf {

memory_communicator::memory_communicator(config_reader& config, const communicator_options& options) {
    static_cast<void>(config);  // no settings; finish() still rejects unknown keys
    static_cast<void>(options);
}

void memory_communicator::request_stop(std::string_view) {
    stopped_.store(true, std::memory_order_release);
}

void memory_communicator::check_type(std::string_view channel, std::string_view id, const slot& s, const codec& c) {
    // The same codec first: comparing the types compares their names where they come from different libraries.
    if (s.type != &c && s.type->type != c.type) {
        throw communicator_error(fmt::format("state \"{}\" on channel \"{}\" is a {}, read as a {}", id, channel,
                                             s.type->type_name, c.type_name));
    }
}

memory_communicator::slot* memory_communicator::slot_of(std::string_view channel, std::string_view id) {
    {
        const std::shared_lock lock(mutex_);
        const auto ch = channels_.find(channel);
        if (ch != channels_.end()) {
            const auto s = ch->second.index.find(id);
            if (s != ch->second.index.end()) {
                return s->second;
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
        return found->second;
    }
    auto& made = store.slots.emplace_back(named_slot{std::string(id), {nullptr, nullptr, &store}});
    store.index.emplace(made.id, &made.value);
    return &made.value;
}

void memory_communicator::do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                                     const codec& c) {
    publish_to(slot_of(channel, id), std::move(state), c);
}

void* memory_communicator::do_place(std::string_view channel, std::string_view id) {
    return slot_of(channel, id);
}

void memory_communicator::do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) {
    publish_to(static_cast<slot*>(where.slot), std::move(state), c);
}

void memory_communicator::publish_to(slot* target, std::shared_ptr<const void> state, const codec& c) {
    const std::unique_lock lock(mutex_);
    target->state = std::move(state);
    target->type = &c;
    ++target->channel->version;
    epoch_.fetch_add(1, std::memory_order_release);
}

void memory_communicator::do_publish_all(std::vector<staged_state>& batch) {
    const std::unique_lock lock(mutex_);
    for (auto& s : batch) {
        auto* target = static_cast<slot*>(s.where->slot);
        std::swap(target->state, s.state);  // the replaced state is dropped by the caller
        target->type = s.type;
        ++target->channel->version;
    }
    epoch_.fetch_add(1, std::memory_order_release);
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
        if (s.value.state) {  // a slot made by place_of, not published yet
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
    const std::unique_lock lock(mutex_);
    for (auto& [name, ch] : channels_) {
        for (auto& s : ch.slots) {
            s.value.state.reset();
            s.value.type = nullptr;
        }
        ++ch.version;
    }
    epoch_.fetch_add(1, std::memory_order_release);
}

std::shared_ptr<const void> memory_communicator::do_derive(std::string_view channel, const codec& c,
                                                           std::type_index derived, const erased_make& make) {
    // Fast path: this thread's shard already holds the value for the current epoch. The shard's lock is not
    // held while the channel's are taken below.
    const std::uint64_t epoch = epoch_.load(std::memory_order_acquire);
    auto& mine = shards_.mine();
    const std::pair<std::string, std::type_index> key{std::string(channel), derived};
    {
        const std::lock_guard mine_lock(mine.mutex);
        const auto& local = mine.value[key];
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
    mine.value[key] = {epoch, copy};
    return copy;
}

}  // namespace maf
