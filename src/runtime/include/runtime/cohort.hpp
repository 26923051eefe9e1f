#pragma once
// Where the runtime stages what its components publish: the members of a cohort publish together when the
// cohort's step ends (in real time, the components of one period; under the virtual clock, every component
// of a process at the end of each tick), in one batch; and on a communicator that crosses processes they read
// each channel once per step, not once each.

#include <atomic>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "maf/communicator.hpp"
#include "maf/thread_shards.hpp"

namespace maf {

/// Reads of a communicator that crosses processes, kept from one `invalidate()` to the next: the first read of
/// a channel fetches and decodes it, and every later read and `derive` until the next `invalidate()` is served
/// from that copy. So a process of 2,500 drones fetches the agents' channel once per step, not 2,500 times.
/// Publishes go straight through.
class read_cache final : public communicator {
public:
    explicit read_cache(communicator& inner) : inner_(inner) {}

    /// The next read of each channel fetches it again.
    void invalidate() noexcept { epoch_.fetch_add(1, std::memory_order_acq_rel); }

    void request_stop(std::string_view reason) override { inner_.request_stop(reason); }
    [[nodiscard]] bool stop_requested() override { return inner_.stop_requested(); }
    [[nodiscard]] bool crosses_processes() const noexcept override { return inner_.crosses_processes(); }
    [[nodiscard]] std::string describe() const override { return inner_.describe(); }

protected:
    void do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                    const codec& c) override {
        publish_of(inner_, channel, id, std::move(state), c);
    }
    void* do_place(std::string_view channel, std::string_view id) override { return place_in(inner_, channel, id); }
    void do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) override {
        publish_at_of(inner_, where, std::move(state), c);
    }
    std::vector<erased_entry> do_read_all(std::string_view channel, const codec& c) override;
    std::shared_ptr<const void> do_read(std::string_view channel, std::string_view id, const codec& c) override;
    std::shared_ptr<const void> do_derive(std::string_view channel, const codec& c, std::type_index derived,
                                          const erased_make& make) override;

private:
    struct channel_copy {
        std::mutex mutex;  // held while it is fetched: the other readers wait for it rather than fetch too
        std::optional<std::uint64_t> epoch;
        const codec* type = nullptr;
        std::vector<erased_entry> entries;  // ordered by id
        std::unordered_map<std::type_index, std::shared_ptr<const void>> derived;
    };
    /// The copy of `channel` (made when `make`, else null if there is none), locked by `lock`.
    channel_copy* copy_of(std::string_view channel, bool make, std::unique_lock<std::mutex>& lock);
    /// The copy of `channel`, fetched again when stale; null when it holds states of another type (then the
    /// caller reads `inner_`, which reports the mistake). The caller holds `lock` on it.
    channel_copy* fresh_copy(std::string_view channel, const codec& c, std::unique_lock<std::mutex>& lock);

    communicator& inner_;
    std::atomic<std::uint64_t> epoch_{0};
    std::mutex mutex_;
    std::map<std::string, channel_copy, std::less<>> channels_;  // nodes never move
};

/// Where the publishes of a cohort's members wait for its commit: a buffer per thread of the step, so that the
/// members neither contend on one lock nor each keep a buffer of their own (with 10,000 members, gathering
/// 10,000 buffers at each commit cost a tenth of a full-field tick). The states a commit replaced go back to
/// the buffer they came from, and its thread drops them at its next publish: in parallel, not one by one in
/// the commit (100,000 of them took 3 ms of each tick there).
struct staged_buffer {
    std::vector<communicator::staged_state> pending;
    std::vector<communicator::staged_state> released;
};
using staged_publishes = thread_shards<staged_buffer>;

/// The communicator one member of a cohort sees. Reads go to `reads` (the cohort's read_cache when the
/// communicator crosses processes, else the run's communicator); publishes wait in `staged` until the cohort
/// commits. Publishes from the member's own threads, outside its steps, wait the same way.
class member_communicator final : public communicator {
public:
    /// `places`: where the places of `inner` are kept, shared by the cohort's members; the members of a cohort
    /// make their places in order (in init), so a commit reads them in order.
    struct shared_places {
        std::mutex mutex;
        std::deque<place> places;  // never move
    };
    member_communicator(communicator& inner, communicator& reads, staged_publishes& staged, shared_places& places)
        : inner_(inner), reads_(reads), staged_(staged), places_(places) {}

    void request_stop(std::string_view reason) override { inner_.request_stop(reason); }
    [[nodiscard]] bool stop_requested() override { return inner_.stop_requested(); }
    [[nodiscard]] bool crosses_processes() const noexcept override { return inner_.crosses_processes(); }
    [[nodiscard]] std::string describe() const override { return inner_.describe(); }

protected:
    void do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                    const codec& c) override;
    void* do_place(std::string_view channel, std::string_view id) override;
    void do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) override;
    /// Stages the whole batch under one lock (a block's range publishes its members' states so).
    void do_publish_all(std::vector<staged_state>& batch) override;
    std::vector<erased_entry> do_read_all(std::string_view channel, const codec& c) override {
        return read_all_of(reads_, channel, c);
    }
    std::shared_ptr<const void> do_read(std::string_view channel, std::string_view id, const codec& c) override {
        return read_of(reads_, channel, id, c);
    }
    std::shared_ptr<const void> do_derive(std::string_view channel, const codec& c, std::type_index derived,
                                          const erased_make& make) override {
        return derive_of(reads_, channel, c, derived, make);
    }

private:
    place& inner_place(std::string_view channel, std::string_view id);
    void stage(const place& inner, std::shared_ptr<const void> state, const codec& c);

    communicator& inner_;
    communicator& reads_;
    staged_publishes& staged_;
    shared_places& places_;
    std::vector<place*> mine_;  // this member's places in `places_` (under its mutex)
};

/// The members of one cohort (one communicator; in real time, one period), the reads they share, and the commit
/// that ends each of its steps (each tick, under the virtual clock).
class cohort_publisher {
public:
    explicit cohort_publisher(communicator& inner) : inner_(inner) {
        if (inner.crosses_processes()) {
            reads_.emplace(inner);
        }
    }
    cohort_publisher(const cohort_publisher&) = delete;
    cohort_publisher& operator=(const cohort_publisher&) = delete;
    ~cohort_publisher() = default;

    /// A new member's communicator; it lives as long as this publisher.
    [[nodiscard]] member_communicator& add_member() {
        return members_.emplace_back(inner_, reads_ ? static_cast<communicator&>(*reads_) : inner_, staged_, places_);
    }

    /// Called as a step begins: its reads fetch what other processes published since the last step.
    void begin() noexcept {
        if (reads_) {
            reads_->invalidate();
        }
    }

    /// Publishes what every member published since the last commit, in one batch (one lock, one round trip);
    /// the next reads fetch again. (A member's own thread reading between steps may so see states up to a
    /// period old.)
    void commit();

private:
    staged_publishes staged_;  // first: its cache lines' alignment would pad the members around it
    member_communicator::shared_places places_;
    communicator& inner_;
    std::optional<read_cache> reads_;
    std::deque<member_communicator> members_;  // after what they refer to
    std::vector<communicator::staged_state> batch_;
};

}  // namespace maf
