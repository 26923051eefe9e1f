#include "comm/memory_communicator.hpp"

#include <fmt/format.h>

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

void memory_communicator::do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                                     const codec& c) {
    if (staged_) {
        const std::lock_guard lock(pending_mutex_);
        auto& ch = pending_[std::string(channel)];
        ch.insert_or_assign(std::string(id), slot{std::move(state), &c});
        return;
    }
    const std::unique_lock lock(mutex_);
    auto ch = visible_.find(channel);
    if (ch == visible_.end()) {
        ch = visible_.emplace(std::string(channel), channel_map{}).first;
    }
    ch->second.insert_or_assign(std::string(id), slot{std::move(state), &c});
    ++versions_[std::string(channel)];
}

void memory_communicator::commit() {
    if (!staged_) {
        return;
    }
    const std::lock_guard pending_lock(pending_mutex_);
    const std::unique_lock lock(mutex_);
    for (auto& [name, states] : pending_) {
        auto& target = visible_[name];
        for (auto& [id, s] : states) {
            target.insert_or_assign(id, std::move(s));
        }
        ++versions_[name];
    }
    pending_.clear();
}

std::vector<erased_entry> memory_communicator::do_read_all(std::string_view channel, const codec& c) {
    const std::shared_lock lock(mutex_);
    std::vector<erased_entry> out;
    const auto ch = visible_.find(channel);
    if (ch == visible_.end()) {
        return out;
    }
    out.reserve(ch->second.size());
    for (const auto& [id, s] : ch->second) {
        check_type(channel, id, s, c);
        out.push_back({id, s.state});
    }
    return out;
}

std::shared_ptr<const void> memory_communicator::do_read(std::string_view channel, std::string_view id,
                                                         const codec& c) {
    const std::shared_lock lock(mutex_);
    const auto ch = visible_.find(channel);
    if (ch == visible_.end()) {
        return nullptr;
    }
    const auto it = ch->second.find(id);
    if (it == ch->second.end()) {
        return nullptr;
    }
    check_type(channel, id, it->second, c);
    return it->second.state;
}

void memory_communicator::clear() {
    const std::unique_lock lock(mutex_);
    visible_.clear();
    for (auto& [name, version] : versions_) {
        ++version;
    }
}

std::shared_ptr<const void> memory_communicator::do_derive(
    std::string_view channel, const codec& c, std::type_index derived,
    const std::function<std::shared_ptr<const void>(std::vector<erased_entry>)>& make) {
    // The first caller after a change builds the value; the others wait for it and share it.
    const std::lock_guard lock(derived_mutex_);
    std::uint64_t version = 0;
    {
        const std::shared_lock read(mutex_);
        const auto v = versions_.find(channel);
        version = v == versions_.end() ? 0 : v->second;
    }
    auto& cached = derived_[{std::string(channel), derived}];
    if (!cached.value || cached.version != version) {
        cached = {version, make(do_read_all(channel, c))};
    }
    return cached.value;
}

}  // namespace maf
