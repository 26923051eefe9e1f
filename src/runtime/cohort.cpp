#include "runtime/cohort.hpp"

#include <iterator>

namespace maf {

communicator::place& member_communicator::inner_place(std::string_view channel, std::string_view id) {
    // A member publishes under one or two keys: a scan beats a map.
    for (auto& p : places_) {
        if (p.channel == channel && p.id == id) {
            return p;
        }
    }
    return places_.emplace_back(inner_.place_of(channel, id));
}

void member_communicator::do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                                     const codec& c) {
    const std::lock_guard lock(mutex_);
    pending_.push_back({&inner_place(channel, id), std::move(state), &c});
}

void* member_communicator::do_place(std::string_view channel, std::string_view id) {
    const std::lock_guard lock(mutex_);
    return &inner_place(channel, id);
}

void member_communicator::do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) {
    const std::lock_guard lock(mutex_);
    pending_.push_back({static_cast<const place*>(where.slot), std::move(state), &c});
}

void member_communicator::take(std::vector<staged_state>& batch) {
    const std::lock_guard lock(mutex_);
    std::move(pending_.begin(), pending_.end(), std::back_inserter(batch));
    pending_.clear();
}

void cohort_publisher::commit() {
    for (auto& m : members_) {
        m.take(batch_);
    }
    if (batch_.empty()) {
        return;
    }
    // Cleared even when the publish throws: the states of a failed commit are not sent twice.
    struct clear_on_exit {
        std::vector<communicator::staged_state>& batch;
        ~clear_on_exit() { batch.clear(); }  // drops the replaced states, outside the communicator's locks
    } const clear{batch_};
    inner_.publish_all(batch_);
}

}  // namespace maf
