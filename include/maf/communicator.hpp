#pragma once
// The shared state of an experiment: the latest state each component published, and the stop signal.

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <typeindex>
#include <vector>

#include <nlohmann/json.hpp>

#include "maf/state_reader.hpp"

namespace maf {

using json = nlohmann::json;

/// Raised when the communicator cannot do its job (server unreachable, connection lost for too long,
/// a state read as the wrong type). The message says what failed and how to fix it.
class communicator_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// How one state type crosses a communicator. In-process communicators keep the object itself and only
/// check `type`; cross-process ones store the JSON of `encode` (see docs/state-encoding.md).
struct codec {
    std::type_index type;
    std::string_view type_name;
    json (*encode)(const void* state);
    std::shared_ptr<const void> (*decode)(const json& value);
    /// Optional (`T::reader`, see state_reader.hpp): the state straight from an envelope's bytes, or null when
    /// only `decode` can tell.
    std::shared_ptr<const void> (*decode_envelope)(std::string_view bytes) = nullptr;
};

/// The codec of a state type `T`: `T::type_name` names it, and nlohmann's `to_json`/`from_json`
/// (found by ADL) convert it; a nested `T::reader` (a `state_reader<T>`) reads it faster from bytes.
template <class T>
[[nodiscard]] const codec& codec_of() {
    static const codec instance{
        typeid(T), T::type_name, [](const void* state) { return json(*static_cast<const T*>(state)); },
        [](const json& value) -> std::shared_ptr<const void> { return std::make_shared<const T>(value.get<T>()); },
        [] {
            if constexpr (requires { typename T::reader; }) {
                return &state_reader<T>::template read<typename T::reader>;
            } else {
                return static_cast<std::shared_ptr<const void> (*)(std::string_view)>(nullptr);
            }
        }()};
    return instance;
}

/// One published state, as read back.
template <class T>
struct entry {
    std::string id;
    std::shared_ptr<const T> state;
};

/// A type-erased published state.
struct erased_entry {
    std::string id;
    std::shared_ptr<const void> state;
};

/// A published state seen by the `make` of `communicator::derive`: valid only while `make` runs.
template <class T>
struct entry_view {
    std::string_view id;
    const T* state;
};

/// The buffers of one publisher that publishes a state again and again: `next()` hands back one that no
/// reader holds any more, with its old contents and capacity, so that publishing every tick does not
/// allocate every tick (for 100,000 agents, the allocator was a fifth of the tick). Not thread-safe itself.
template <class T>
class state_buffers {
public:
    /// Makes `n` buffers now (in a component's init, say) rather than in the first ticks.
    void reserve(std::size_t n) {
        while (made_ < std::min(n, max_buffers)) {
            buffers_[made_++] = std::make_shared<T>();
        }
    }

    /// Asks the CPU for the buffer `next()` will most likely hand out, ahead of time (a block of publishers
    /// prefetches its next ones while it steps the current one).
    void prefetch() const noexcept {
        if (made_ > 0) {
            __builtin_prefetch(buffers_[(last_ + 1) % made_].get());
        }
    }

    [[nodiscard]] std::shared_ptr<T> next() {
        // From the one after the last handed out, the oldest: the readers have most likely let it go, so one look
        // at one count usually does (with 100,000 publishers each look is a read from memory).
        for (std::size_t k = 0; k < made_; ++k) {
            const std::size_t i = (last_ + 1 + k) % made_;
            if (buffers_[i].use_count() == 1) {
                // The readers' last reads happened before their release of the count we just saw.
#ifndef __SANITIZE_THREAD__
                std::atomic_thread_fence(std::memory_order_acquire);
#endif
                // (ThreadSanitizer models no fences. There the acquire is the copy below: libstdc++ increments
                // the count with an acq_rel operation, which TSan does model.)
                last_ = i;
                return buffers_[i];
            }
        }
        if (made_ < max_buffers) {
            last_ = made_;
            buffers_[made_] = std::make_shared<T>();
            return buffers_[made_++];
        }
        return std::make_shared<T>();  // every buffer is held: a fresh one, not kept
    }

private:
    static constexpr std::size_t max_buffers = 4;            // the published state, the staged one, a lagging reader
    std::array<std::shared_ptr<T>, max_buffers> buffers_{};  // in the publisher itself: no pointer to follow
    std::size_t made_ = 0;
    std::size_t last_ = 0;
};

/// Holds the processes of a virtual-clock run in lock step: each arrives at a generation (a phase of a tick)
/// and waits until every party has arrived there. Made by `communicator::make_barrier`.
class tick_barrier {
public:
    tick_barrier() = default;
    tick_barrier(const tick_barrier&) = delete;
    tick_barrier& operator=(const tick_barrier&) = delete;
    virtual ~tick_barrier() = default;

    /// Arrives at `generation` (0, 1, 2, ... in every party) and waits for the others, calling
    /// `keep_waiting()` at least every 100 ms while they are missing. False when `keep_waiting()` said no
    /// (the run is stopping); then the other parties are left waiting until they give up in turn.
    [[nodiscard]] virtual bool arrive_and_wait(std::uint64_t generation, const std::function<bool()>& keep_waiting) = 0;

    /// Every party waiting now or later gets false at once: the run ends without this process.
    virtual void abandon() = 0;
};

/// Where the root of a run and the hosts that join it meet (docs/distributed.md, "Several machines"): values
/// that expire, and queues. Made by `communicator::make_rendezvous`, with a connection of its own that is made
/// at its first use. Throws communicator_error when the backend cannot be reached.
class rendezvous {
public:
    rendezvous() = default;
    rendezvous(const rendezvous&) = delete;
    rendezvous& operator=(const rendezvous&) = delete;
    virtual ~rendezvous() = default;

    /// Sets `key` to `value` until `ttl` passes without another `put`.
    virtual void put(std::string_view key, std::string_view value, std::chrono::milliseconds ttl) = 0;
    [[nodiscard]] virtual bool contains(std::string_view key) = 0;
    /// The value of `key`, or none when it is not set (ABI 10).
    [[nodiscard]] virtual std::optional<std::string> get(std::string_view key) = 0;
    virtual void erase(std::string_view key) = 0;
    /// The keys that begin with `prefix`, without it.
    [[nodiscard]] virtual std::vector<std::string> keys_with(std::string_view prefix) = 0;
    /// Appends `value` to the queue `key`, which expires `ttl` after its last push.
    virtual void push(std::string_view key, std::string_view value, std::chrono::milliseconds ttl) = 0;
    /// Up to `most` values from the front of the queue `key`; when it is empty, waits up to `wait` for one.
    [[nodiscard]] virtual std::vector<std::string> pop(std::string_view key, std::size_t most,
                                                       std::chrono::milliseconds wait = {}) = 0;
    /// "localhost:6400": where it meets, for messages.
    [[nodiscard]] virtual std::string describe() const = 0;
};

/// Whose keys a rendezvous holds.
enum class rendezvous_scope {
    run,       ///< this run's (the communicator's run id)
    every_run  ///< shared by every run on the backend: where hosts announce themselves
};

/// The interface every communicator implements (MemoryCommunicator, RedisCommunicator, plugins').
/// A channel ("agents", "environments", ...) maps ids to the latest state published under them.
/// All members are safe to call from several threads at once.
class communicator {
public:
    communicator() = default;
    communicator(const communicator&) = delete;
    communicator& operator=(const communicator&) = delete;
    virtual ~communicator() = default;

    /// Connects. Throws communicator_error with a how-to-fix message when the backend is unreachable.
    virtual void open() {}

    template <class T>
    void publish(std::string_view channel, std::string_view id, std::shared_ptr<const T> state) {
        do_publish(channel, id, std::move(state), codec_of<T>());
    }
    template <class T>
    void publish(std::string_view channel, std::string_view id, T state) {
        publish<T>(channel, id, std::make_shared<const T>(std::move(state)));
    }

    /// Where one publisher publishes again and again: `publish(where, state)` skips the lookup of
    /// (channel, id) that `publish(channel, id, state)` makes each time. Valid while the communicator lives.
    struct place {
        std::string channel;
        std::string id;
        void* slot = nullptr;  ///< the communicator's own handle, if it has one
    };
    [[nodiscard]] place place_of(std::string_view channel, std::string_view id) {
        return {std::string(channel), std::string(id), do_place(channel, id)};
    }
    template <class T>
    void publish(const place& where, std::shared_ptr<const T> state) {
        do_publish_at(where, std::move(state), codec_of<T>());
    }

    /// One state of a batch for `publish_all`: its place (from this communicator's `place_of`), the state
    /// and its type.
    struct staged_state {
        const place* where;
        std::shared_ptr<const void> state;
        const codec* type;
    };
    /// Publishes every state of `batch` at once: MemoryCommunicator makes them visible together under one
    /// lock, RedisCommunicator sends them in one round trip. The states they replace are left in `batch`, for
    /// the caller to drop outside the communicator's locks. The runtime stages every publish of its components
    /// and hands them here: in real time a cohort's at the end of its step, under the virtual clock a tick's
    /// at the end of the tick. So a communicator never stages anything itself; what it is given is published.
    void publish_all(std::vector<staged_state>& batch) { do_publish_all(batch); }

    /// Every state of `channel`, ordered by id.
    template <class T>
    [[nodiscard]] std::vector<entry<T>> read_all(std::string_view channel) {
        return typed<T>(do_read_all(channel, codec_of<T>()));
    }

    /// The state published under `id`, or null.
    template <class T>
    [[nodiscard]] std::shared_ptr<const T> read(std::string_view channel, std::string_view id) {
        return std::static_pointer_cast<const T>(do_read(channel, id, codec_of<T>()));
    }

    /// A value computed from every state of `channel` (in id order) by
    /// `make(const std::vector<entry_view<T>>&)`, which returns a `std::shared_ptr<const D>` (a spatial
    /// index, say). The views are valid only during `make`, which must not call the communicator; they
    /// spare copying ids and counting references, which for 100,000 states is most of the work.
    /// Communicators that know when a channel changes compute the value once per change and hand the same
    /// one to every caller; others compute it per call.
    template <class T, class D, class F>
    [[nodiscard]] std::shared_ptr<const D> derive(std::string_view channel, F&& make) {
        const erased_make erased = [&make](const std::vector<erased_view>& entries) -> std::shared_ptr<const void> {
            std::vector<entry_view<T>> views;
            views.reserve(entries.size());
            for (const auto& e : entries) {
                views.push_back({e.id, static_cast<const T*>(e.state)});
            }
            return std::shared_ptr<const D>(make(views));
        };
        return std::static_pointer_cast<const D>(do_derive(channel, codec_of<T>(), typeid(D), erased));
    }

    /// Asks every component of the experiment, in every process, to stop.
    virtual void request_stop(std::string_view reason) = 0;
    [[nodiscard]] virtual bool stop_requested() = 0;

    /// A barrier named `name` within this run for `parties` processes, or null when this communicator has
    /// none (then Process workers cannot run under the virtual clock). Must not need `open()` to be made.
    /// What a party published before it arrives is visible to every party once they have all passed.
    [[nodiscard]] virtual std::unique_ptr<tick_barrier> make_barrier(std::string_view name, std::size_t parties) {
        static_cast<void>(name);
        static_cast<void>(parties);
        return nullptr;
    }

    /// Where the root and the hosts of runs meet through this backend (`maf host`), or null when they cannot (the
    /// default). Must not connect to be made: the loader asks every communicator whether it has one.
    [[nodiscard]] virtual std::unique_ptr<rendezvous> make_rendezvous(rendezvous_scope scope) {
        static_cast<void>(scope);
        return nullptr;
    }

    /// True when components in other OS processes can share this communicator.
    [[nodiscard]] virtual bool crosses_processes() const noexcept = 0;

    /// Removes what this run stored (called by the root once every component has stopped).
    virtual void clear() {}

    /// "localhost:6400", "memory": where the state lives, for messages.
    [[nodiscard]] virtual std::string describe() const = 0;

private:
    template <class T>
    static std::vector<entry<T>> typed(std::vector<erased_entry> entries) {
        std::vector<entry<T>> out;
        out.reserve(entries.size());
        for (auto& e : entries) {
            out.push_back({std::move(e.id), std::static_pointer_cast<const T>(std::move(e.state))});
        }
        return out;
    }

protected:
    using erased_view = entry_view<void>;
    using erased_make = std::function<std::shared_ptr<const void>(const std::vector<erased_view>&)>;
    /// The views of `entries`, for the default do_derive and communicators that read copies.
    [[nodiscard]] static std::vector<erased_view> views_of(const std::vector<erased_entry>& entries) {
        std::vector<erased_view> out;
        out.reserve(entries.size());
        for (const auto& e : entries) {
            out.push_back({e.id, e.state.get()});
        }
        return out;
    }

    virtual void do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                            const codec& c) = 0;
    virtual std::vector<erased_entry> do_read_all(std::string_view channel, const codec& c) = 0;
    virtual std::shared_ptr<const void> do_read(std::string_view channel, std::string_view id, const codec& c) = 0;
    virtual void* do_place(std::string_view channel, std::string_view id) {
        static_cast<void>(channel);
        static_cast<void>(id);
        return nullptr;
    }
    virtual void do_publish_at(const place& where, std::shared_ptr<const void> state, const codec& c) {
        do_publish(where.channel, where.id, std::move(state), c);
    }
    virtual std::shared_ptr<const void> do_derive(std::string_view channel, const codec& c, std::type_index derived,
                                                  const erased_make& make) {
        static_cast<void>(derived);
        return make(views_of(do_read_all(channel, c)));
    }
    virtual void do_publish_all(std::vector<staged_state>& batch) {
        for (auto& s : batch) {
            do_publish_at(*s.where, std::move(s.state), *s.type);
        }
    }
    /// One channel of `do_read_all_many`.
    struct channel_read {
        std::string_view channel;
        const codec* type;
    };
    /// Several channels at once, each as `do_read_all` reads it; a server's communicator makes it one round
    /// trip (a process reads the drones and the world every period). By default, one after the other.
    virtual std::vector<std::vector<erased_entry>> do_read_all_many(const std::vector<channel_read>& reads) {
        std::vector<std::vector<erased_entry>> out;
        out.reserve(reads.size());
        for (const auto& r : reads) {
            out.push_back(do_read_all(r.channel, *r.type));
        }
        return out;
    }

    /// For communicators that wrap another: its publishes and reads, by type-erased state.
    static void publish_of(communicator& inner, std::string_view channel, std::string_view id,
                           std::shared_ptr<const void> state, const codec& c) {
        inner.do_publish(channel, id, std::move(state), c);
    }
    static void* place_in(communicator& inner, std::string_view channel, std::string_view id) {
        return inner.do_place(channel, id);
    }
    static void publish_at_of(communicator& inner, const place& where, std::shared_ptr<const void> state,
                              const codec& c) {
        inner.do_publish_at(where, std::move(state), c);
    }
    static std::vector<erased_entry> read_all_of(communicator& inner, std::string_view channel, const codec& c) {
        return inner.do_read_all(channel, c);
    }
    static std::vector<std::vector<erased_entry>> read_all_many_of(communicator& inner,
                                                                   const std::vector<channel_read>& reads) {
        return inner.do_read_all_many(reads);
    }
    static std::shared_ptr<const void> read_of(communicator& inner, std::string_view channel, std::string_view id,
                                               const codec& c) {
        return inner.do_read(channel, id, c);
    }
    static std::shared_ptr<const void> derive_of(communicator& inner, std::string_view channel, const codec& c,
                                                 std::type_index derived, const erased_make& make) {
        return inner.do_derive(channel, c, derived, make);
    }
};

}  // namespace maf
