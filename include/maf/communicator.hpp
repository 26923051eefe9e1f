#pragma once
// The shared state of an experiment: the latest state each component published, and the stop signal.

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <typeindex>
#include <vector>

#include <nlohmann/json.hpp>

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
};

/// The codec of a state type `T`: `T::type_name` names it, and nlohmann's `to_json`/`from_json`
/// (found by ADL) convert it.
template <class T>
[[nodiscard]] const codec& codec_of() {
    static const codec instance{
        typeid(T), T::type_name,
        [](const void* state) { return json(*static_cast<const T*>(state)); },
        [](const json& value) -> std::shared_ptr<const void> { return std::make_shared<const T>(value.get<T>()); }};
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

    /// A value computed from every state of `channel` by `make(std::vector<entry<T>>)`, which returns a
    /// `std::shared_ptr<const D>` (a spatial index, say). Communicators that know when a channel changes
    /// compute it once per change and hand the same value to every caller; others compute it per call.
    template <class T, class D, class F>
    [[nodiscard]] std::shared_ptr<const D> derive(std::string_view channel, F&& make) {
        const std::function<std::shared_ptr<const void>(std::vector<erased_entry>)> erased =
            [&make](std::vector<erased_entry> entries) -> std::shared_ptr<const void> {
            return std::shared_ptr<const D>(make(typed<T>(std::move(entries))));
        };
        return std::static_pointer_cast<const D>(do_derive(channel, codec_of<T>(), typeid(D), erased));
    }

    /// Asks every component of the experiment, in every process, to stop.
    virtual void request_stop(std::string_view reason) = 0;
    [[nodiscard]] virtual bool stop_requested() = 0;

    /// Under the virtual clock, publishes are staged and become visible together at `commit()`,
    /// so a step at time t sees exactly what was published before t.
    virtual void commit() {}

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
    virtual std::shared_ptr<const void> do_derive(
        std::string_view channel, const codec& c, std::type_index derived,
        const std::function<std::shared_ptr<const void>(std::vector<erased_entry>)>& make) {
        static_cast<void>(derived);
        return make(do_read_all(channel, c));
    }
};

}  // namespace maf
