#pragma once
// The web viewer's HTTP side, shared by the live WebViewer and `maf view`: the page, a push stream of
// frames and one of the selected agent's field (server-sent events, which browsers reconnect by
// themselves), key commands, and a replay's data. Publishing never waits for a browser.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

namespace maf::viewer {

using json = nlohmann::json;

/// A request the viewer refuses: an HTTP status and a message for the client.
struct refusal {
    int status;
    std::string message;
};

/// What the server answers from. Every callback may be empty (the route then answers 404) and runs on a
/// server thread.
struct routes {
    std::function<json()> info;  ///< GET /api/info: {"mode": "live"|"replay", "experiment": ..., ...}
    /// POST /api/key with {"agent", "action"}: nullopt when taken.
    std::function<std::optional<refusal>(const std::string& agent, const std::string& action)> key;
    /// POST /api/stop with {}: the run's emergency stop.
    std::function<void()> stop;
    /// GET /api/replay: the whole recording, as JSON text, made once and sent from this one buffer to every
    /// request (at most 4 at once; more get 503), whole or one byte range of it.
    std::shared_ptr<const std::string> replay;
    /// GET /api/replay/field?agent=ID&frame=K: one recorded field, as JSON text, or nullopt (404).
    std::function<std::optional<std::string>(const std::string& agent, std::uint64_t frame)> replay_field;
};

struct server_options {
    std::string host = "127.0.0.1";
    int port = 8080;               ///< 0: any free port
    std::size_t max_streams = 32;  ///< open push streams at once; more get 503
};

class server {
public:
    /// Binds and starts serving; throws std::runtime_error when the address cannot be bound.
    server(server_options options, routes r);
    server(const server&) = delete;
    server& operator=(const server&) = delete;
    ~server();

    [[nodiscard]] int port() const noexcept;
    [[nodiscard]] std::string url() const;

    /// The latest frame (JSON text) for every /api/stream; `ids` (JSON text) is sent first to a stream
    /// that has not seen this revision of the id list.
    void publish_frame(std::string frame, std::string ids, std::uint64_t ids_revision);
    /// The latest field of `agent` for its /api/field streams.
    void publish_field(const std::string& agent, std::string field);
    /// The agents whose field some browser watches now.
    [[nodiscard]] std::set<std::string> watched_fields() const;
    /// The latest frame published, for GET /api/state.
    [[nodiscard]] std::string latest_frame() const;

    /// Ends every stream and stops serving (also done by the destructor).
    void stop();

private:
    struct impl;
    std::unique_ptr<impl> impl_;
};

/// An address of 127.0.0.0/8, localhost or ::1: one only this machine reaches.
[[nodiscard]] bool is_loopback(const std::string& host);
/// `host` as it stands in a URL: an IPv6 address in brackets ("[::1]"), anything else as it is.
[[nodiscard]] std::string url_host(const std::string& host);

/// The page (HTML with its script and style inline), built into maf.
[[nodiscard]] const std::string& page();
/// three.js (r111, Debian's libjs-three) and its OrbitControls, which the page loads for a 3D run's view.
[[nodiscard]] const std::string& three_js();
[[nodiscard]] const std::string& orbit_controls_js();

}  // namespace maf::viewer
