#pragma once
// How the members of a real-time cohort publish: each member's publishes wait until the cohort's step
// ends, then all of them become visible together, in one batch.

#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "maf/communicator.hpp"

namespace maf {

/// The communicator one member of a cohort sees. Reads go straight to the run's communicator (`inner`);
/// publishes wait in this member's own buffer (so the members do not contend on one lock) until the cohort
/// commits. Publishes from the member's own threads, outside its steps, wait the same way.
class member_communicator final : public communicator {
public:
    explicit member_communicator(communicator& inner) : inner_(inner) {}

    void request_stop(std::string_view reason) override { inner_.request_stop(reason); }
    [[nodiscard]] bool stop_requested() override { return inner_.stop_requested(); }
    [[nodiscard]] bool crosses_processes() const noexcept override { return inner_.crosses_processes(); }
    [[nodiscard]] std::string describe() const override { return inner_.describe(); }

    /// Moves what this member published since the last call to the end of `batch`.
    void take(std::vector<staged_state>& batch);

protected:
    void do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                    const codec& c) override;
    void* do_place(std::string_view channel, std::string_view id) override;
    void do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) override;
    std::vector<erased_entry> do_read_all(std::string_view channel, const codec& c) override {
        return read_all_of(inner_, channel, c);
    }
    std::shared_ptr<const void> do_read(std::string_view channel, std::string_view id, const codec& c) override {
        return read_of(inner_, channel, id, c);
    }
    std::shared_ptr<const void> do_derive(std::string_view channel, const codec& c, std::type_index derived,
                                          const erased_make& make) override {
        return derive_of(inner_, channel, c, derived, make);
    }

private:
    place& inner_place(std::string_view channel, std::string_view id);  // the caller holds mutex_

    communicator& inner_;
    std::mutex mutex_;
    std::deque<place> places_;  // places of `inner_`, which never move
    std::vector<staged_state> pending_;
};

/// The members of one cohort (one period, one communicator) and the commit that ends each of its steps.
class cohort_publisher {
public:
    explicit cohort_publisher(communicator& inner) : inner_(inner) {}
    cohort_publisher(const cohort_publisher&) = delete;
    cohort_publisher& operator=(const cohort_publisher&) = delete;
    ~cohort_publisher() = default;

    /// A new member's communicator; it lives as long as this publisher.
    [[nodiscard]] member_communicator& add_member() { return members_.emplace_back(inner_); }

    /// Publishes what every member published since the last commit, in one batch (one lock, one round trip).
    void commit();

private:
    communicator& inner_;
    std::deque<member_communicator> members_;
    std::vector<communicator::staged_state> batch_;
};

}  // namespace maf
