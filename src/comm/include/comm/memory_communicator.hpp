#pragma once
// The embedded communicator: threads of one process share states by pointer, never copied.

#include <atomic>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <typeindex>
#include <unordered_map>

#include "maf/communicator.hpp"
#include "maf/registry.hpp"
#include "maf/thread_shards.hpp"

namespace maf {

class memory_communicator final : public communicator {
public:
    memory_communicator(config_reader& config, const communicator_options& options);
    [[nodiscard]] static maf::config_keys config_keys() { return {}; }

    void request_stop(std::string_view reason) override;
    [[nodiscard]] bool stop_requested() override { return stopped_.load(std::memory_order_acquire); }
    [[nodiscard]] bool crosses_processes() const noexcept override { return false; }
    void clear() override;
    [[nodiscard]] std::string describe() const override { return "memory"; }

protected:
    void do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                    const codec& c) override;
    std::vector<erased_entry> do_read_all(std::string_view channel, const codec& c) override;
    std::shared_ptr<const void> do_read(std::string_view channel, std::string_view id, const codec& c) override;
    void* do_place(std::string_view channel, std::string_view id) override;
    void do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) override;
    void do_publish_all(std::vector<staged_state>& batch) override;
    std::shared_ptr<const void> do_derive(std::string_view channel, const codec& c, std::type_index derived,
                                          const erased_make& make) override;

private:
    struct channel_store;
    /// A place's handle is its slot: a batch's publish reads one object per state.
    struct slot {
        std::shared_ptr<const void> state;
        const codec* type = nullptr;
        channel_store* channel = nullptr;
    };
    struct named_slot {
        std::string id;
        slot value;
    };
    /// A channel's slots, contiguous in order of creation (a deque: they never move), with a hash index
    /// (for publish) and an id order (for read_all and derive) rebuilt after new ids. Walking 100,000 map
    /// nodes in id order cost three times as much as walking this.
    struct channel_store {
        std::deque<named_slot> slots;
        std::unordered_map<std::string_view, slot*> index;
        std::uint64_t version = 0;  ///< bumped by every visible change
        /// The slots by id; readers holding mutex_ shared may rebuild it, one at a time.
        [[nodiscard]] const std::vector<const named_slot*>& by_id() const;

    private:
        mutable std::mutex order_mutex_;
        mutable std::vector<const named_slot*> order_;
    };
    /// Per-thread copies of derived values, so that the threads of a tick do not all count references on one
    /// shared cache line.
    using derived_copies =
        std::map<std::pair<std::string, std::type_index>, std::pair<std::uint64_t, std::shared_ptr<const void>>>;
    struct derived_value {
        std::uint64_t version = 0;
        std::shared_ptr<const void> value;
    };

    void publish_to(slot* target, std::shared_ptr<const void> state, const codec& c);
    /// Calls `fn(id, state)` for every committed state of `channel`, in id order; the caller holds mutex_.
    template <class F>
    void visit(std::string_view channel, const codec& c, F&& fn) const;
    [[nodiscard]] std::size_t size_of(std::string_view channel) const;
    static void check_type(std::string_view channel, std::string_view id, const slot& s, const codec& c);
    /// The slot of (channel, id), created empty the first time; it never moves.
    slot* slot_of(std::string_view channel, std::string_view id);

    std::shared_mutex mutex_;  // guards the channels and their slots
    std::map<std::string, channel_store, std::less<>> channels_;
    thread_shards<derived_copies> shards_;
    std::atomic<std::uint64_t> epoch_{0};  ///< bumped by every visible change of any channel
    std::atomic<bool> stopped_{false};
    std::mutex derived_mutex_;
    std::map<std::pair<std::string, std::type_index>, derived_value> derived_;
};

}  // namespace maf
