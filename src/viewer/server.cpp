#include "viewer/server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>
#include <httplib.h>

namespace maf::viewer {

namespace {

using namespace std::chrono_literals;

constexpr std::size_t max_body_bytes = 4096;  // a key command is some 40 bytes
constexpr auto keepalive = 2s;                // a comment line on idle streams, to notice closed ones

void answer_error(httplib::Response& res, int status, std::string_view message) {
    res.status = status;
    res.set_content(json{{"error", message}}.dump(), "application/json");
}

bool send_event(httplib::DataSink& sink, std::string_view event, const std::string& data) {
    std::string text;
    text.reserve(data.size() + 32);
    if (!event.empty()) {
        text += fmt::format("event: {}\n", event);
    }
    text += "data: ";
    text += data;
    text += "\n\n";
    return sink.write(text.data(), text.size());
}

/// httplib's task queue, a thread per connection: its own pool of fixed size has one thread per open
/// connection too, so that 48 idle connections (a browser's spares, a port scan, a hostile client) left no
/// thread for the page. Past `most` connections the rest wait their turn, as in httplib's pool.
class connection_threads final : public httplib::TaskQueue {
public:
    explicit connection_threads(std::size_t most) : most_(most) {}
    connection_threads(const connection_threads&) = delete;
    connection_threads& operator=(const connection_threads&) = delete;
    ~connection_threads() override { shutdown(); }

    void enqueue(std::function<void()> fn) override {
        const std::lock_guard lock(mutex_);
        if (running_ >= most_) {
            waiting_.push_back(std::move(fn));
            return;
        }
        start(std::move(fn));
    }

    /// Returns once every connection's thread has ended.
    void shutdown() override {
        std::unique_lock lock(mutex_);
        done_.wait(lock, [&] { return running_ == 0; });
    }

private:
    void start(std::function<void()> fn) {  // under mutex_
        ++running_;
        std::thread([this, fn = std::move(fn)]() mutable {
            for (;;) {
                fn();
                const std::lock_guard lock(mutex_);
                if (waiting_.empty()) {
                    --running_;
                    done_.notify_all();  // under the lock: after it, this thread touches nothing of *this
                    return;
                }
                fn = std::move(waiting_.front());
                waiting_.pop_front();
            }
        }).detach();
    }

    std::size_t most_;
    std::mutex mutex_;
    std::condition_variable done_;
    std::size_t running_ = 0;
    std::deque<std::function<void()>> waiting_;
};

/// Connections served at once: idle ones, streams and pages together.
constexpr std::size_t max_connections = 1024;
/// Connections one client address may hold, so that one client (a slowloris) cannot take every thread.
constexpr std::size_t max_connections_per_address = 256;
/// How long a request may take to arrive whole, head and body: a client sending a byte every 2 s kept its
/// thread for ever (each read came within the read timeout).
constexpr auto request_deadline = 10s;
constexpr auto read_timeout = 5s;
constexpr auto write_timeout = 5s;
constexpr auto idle_timeout = 5s;  // between requests on a kept-alive connection

using steady = std::chrono::steady_clock;

/// "a.b.c.d" or an IPv6 address, and the port, of `sock`'s peer (or its own end).
std::pair<std::string, int> address_of(socket_t sock, bool peer) {
    sockaddr_storage a{};
    socklen_t length = sizeof a;
    auto* at = reinterpret_cast<sockaddr*>(&a);
    if ((peer ? ::getpeername(sock, at, &length) : ::getsockname(sock, at, &length)) != 0) {
        return {"", 0};
    }
    std::array<char, INET6_ADDRSTRLEN> text{};
    if (a.ss_family == AF_INET6) {
        const auto& v6 = reinterpret_cast<const sockaddr_in6&>(a);
        ::inet_ntop(AF_INET6, &v6.sin6_addr, text.data(), text.size());
        return {text.data(), ntohs(v6.sin6_port)};
    }
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(a);
    ::inet_ntop(AF_INET, &v4.sin_addr, text.data(), text.size());
    return {text.data(), ntohs(v4.sin_port)};
}

}  // namespace

// Not in the anonymous namespace: server::impl holds a guarded_http.
namespace guard {

/// A connection as httplib reads and writes it, with a deadline for each request to arrive whole (httplib's
/// own stream only times each read out).
class deadline_stream final : public httplib::Stream {
public:
    explicit deadline_stream(socket_t sock) : sock_(sock) {}

    /// Waits for a request to begin; false after `wait` without one (an idle connection).
    [[nodiscard]] bool wait_for_request(std::chrono::milliseconds wait) const {
        return begin_ < end_ || ready(POLLIN, wait);
    }
    /// The request that begins now must have arrived by `deadline`.
    void start_request(steady::time_point deadline) noexcept { deadline_ = deadline; }

    bool is_readable() const override {
        if (begin_ < end_) {
            return true;
        }
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline_ - steady::now());
        return left.count() > 0 && ready(POLLIN, std::min<std::chrono::milliseconds>(left, read_timeout));
    }
    bool is_writable() const override { return ready(POLLOUT, write_timeout); }

    ssize_t read(char* ptr, size_t size) override {
        if (begin_ == end_) {  // httplib reads a request's head a byte at a time: buffer it
            if (!is_readable()) {
                return -1;
            }
            ssize_t n = 0;
            do {
                n = ::recv(sock_, buffer_.data(), buffer_.size(), 0);
            } while (n < 0 && errno == EINTR);
            if (n <= 0) {
                return n;
            }
            begin_ = 0;
            end_ = static_cast<std::size_t>(n);
        }
        const std::size_t n = std::min(size, end_ - begin_);
        std::copy_n(buffer_.begin() + static_cast<std::ptrdiff_t>(begin_), n, ptr);
        begin_ += n;
        return static_cast<ssize_t>(n);
    }
    ssize_t write(const char* ptr, size_t size) override {
        if (!is_writable()) {
            return -1;
        }
        return ::send(sock_, ptr, size, MSG_NOSIGNAL);
    }
    void get_remote_ip_and_port(std::string& ip, int& port) const override {
        std::tie(ip, port) = address_of(sock_, true);
    }
    void get_local_ip_and_port(std::string& ip, int& port) const override {
        std::tie(ip, port) = address_of(sock_, false);
    }
    socket_t socket() const override { return sock_; }

private:
    [[nodiscard]] bool ready(short events, std::chrono::milliseconds wait) const {
        pollfd p{sock_, events, 0};
        int n = 0;
        do {
            n = ::poll(&p, 1, static_cast<int>(wait.count()));
        } while (n < 0 && errno == EINTR);
        return n > 0;
    }

    socket_t sock_;
    steady::time_point deadline_{};
    std::array<char, 4096> buffer_{};
    std::size_t begin_ = 0;
    std::size_t end_ = 0;
};

/// httplib's server, serving each connection through a deadline_stream, and at most
/// max_connections_per_address connections of one client address at once (503 beyond).
class guarded_http final : public httplib::Server {
private:
    bool process_and_close_socket(socket_t sock) override {
        bool ok = false;
        const std::string address = address_of(sock, true).first;
        if (admit(address)) {
            deadline_stream stream(sock);
            for (std::size_t left = keep_alive_max_count_; left > 0 && svr_sock_ != INVALID_SOCKET; --left) {
                if (!stream.wait_for_request(idle_timeout)) {
                    break;
                }
                stream.start_request(steady::now() + request_deadline);
                bool closed = false;
                ok = process_request(stream, left == 1, closed, {});
                if (!ok || closed) {
                    break;
                }
            }
            leave(address);
        } else {
            constexpr std::string_view busy =
                "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nContent-Length: 52\r\n"
                "Connection: close\r\n\r\n{\"error\": \"too many connections from this address\"}";
            static_cast<void>(::send(sock, busy.data(), busy.size(), MSG_NOSIGNAL));
        }
        ::shutdown(sock, SHUT_RDWR);
        ::close(sock);
        return ok;
    }

    bool admit(const std::string& address) {
        const std::lock_guard lock(mutex_);
        auto& n = per_address_[address];
        if (n >= max_connections_per_address) {
            return false;
        }
        ++n;
        return true;
    }
    void leave(const std::string& address) {
        const std::lock_guard lock(mutex_);
        if (--per_address_[address] == 0) {
            per_address_.erase(address);
        }
    }

    std::mutex mutex_;
    std::map<std::string, std::size_t> per_address_;
};

}  // namespace guard

namespace {
/// Replays sent at once: each holds a connection thread while a slow client reads hundreds of megabytes.
constexpr std::size_t max_replays = 4;
constexpr std::size_t replay_chunk = std::size_t{1} << 16U;

}  // namespace

struct server::impl {
    server_options options;
    routes r;
    guard::guarded_http http;
    std::thread thread;
    int port = 0;
    socket_t listening = INVALID_SOCKET;
    socket_t reserved = INVALID_SOCKET;  ///< the port on the other loopback family, held

    mutable std::mutex mutex;
    std::condition_variable changed;
    bool stopping = false;
    std::size_t streams = 0;
    std::size_t replays = 0;
    std::string frame = "{}";
    std::uint64_t frame_seq = 0;
    std::string ids = "[]";
    std::uint64_t ids_rev = 0;
    struct field_slot {
        std::string data;
        std::uint64_t seq = 0;
        std::size_t watchers = 0;
    };
    std::map<std::string, field_slot, std::less<>> fields;

    /// Holds the port on the loopback address of the other family (::1 beside 127.0.0.1, and the reverse), bound
    /// without SO_REUSEADDR and not listening: a second run could otherwise serve the same port there, and
    /// `localhost:PORT` reach either. Throws when another socket has it; a machine without IPv6 has nothing to hold.
    void reserve_other_loopback() {
        sockaddr_storage bound{};
        socklen_t length = sizeof bound;
        ::getsockname(listening, reinterpret_cast<sockaddr*>(&bound), &length);
        const bool v6 = bound.ss_family == AF_INET6;
        sockaddr_storage other{};
        if (v6) {
            auto& a = reinterpret_cast<sockaddr_in&>(other);
            a.sin_family = AF_INET;
            a.sin_port = htons(static_cast<std::uint16_t>(port));
            a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        } else {
            auto& a = reinterpret_cast<sockaddr_in6&>(other);
            a.sin6_family = AF_INET6;
            a.sin6_port = htons(static_cast<std::uint16_t>(port));
            a.sin6_addr = in6addr_loopback;
        }
        reserved = ::socket(other.ss_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (reserved == INVALID_SOCKET) {
            return;  // no IPv6 here
        }
        const socklen_t size = v6 ? sizeof(sockaddr_in) : sizeof(sockaddr_in6);
        if (::bind(reserved, reinterpret_cast<const sockaddr*>(&other), size) != 0) {
            const int error = errno;
            ::close(reserved);
            reserved = INVALID_SOCKET;
            if (error == EADDRINUSE) {
                ::close(listening);  // bound, not listening: httplib would not close it
                throw std::runtime_error(
                    fmt::format("cannot listen on {}:{}: the port is taken on {} (by another run's viewer, say), so "
                                "localhost:{} would reach either; choose another port in the viewer's config or with "
                                "--viewer-port",
                                options.host, port, v6 ? "127.0.0.1" : "::1", port));
            }
        }
    }

    /// Takes a stream slot, or answers 503; the slot is given back when the stream ends.
    bool open_stream(httplib::Response& res) {
        const std::lock_guard lock(mutex);
        if (stopping || streams >= options.max_streams) {
            answer_error(res, 503, fmt::format("at most {} viewer streams at once", options.max_streams));
            return false;
        }
        ++streams;
        return true;
    }
    void close_stream() {
        {
            const std::lock_guard lock(mutex);
            --streams;
        }
        changed.notify_all();
    }

    void frames(httplib::Response& res) {
        if (!open_stream(res)) {
            return;
        }
        res.set_header("Cache-Control", "no-store");
        struct progress {
            std::uint64_t frame = 0;
            std::uint64_t ids = ~std::uint64_t{0};  // no revision yet: the first frame brings the list
            bool greeted = false;
        };
        auto seen = std::make_shared<progress>();
        res.set_chunked_content_provider(
            "text/event-stream",
            [this, seen](std::size_t, httplib::DataSink& sink) {
                if (!seen->greeted) {
                    seen->greeted = true;
                    static constexpr std::string_view retry = "retry: 1000\n\n";  // reconnect after 1 s
                    return sink.write(retry.data(), retry.size());
                }
                std::unique_lock lock(mutex);
                if (!changed.wait_for(lock, keepalive, [&] { return stopping || frame_seq != seen->frame; })) {
                    lock.unlock();
                    return sink.write(": idle\n\n", 9);
                }
                if (frame_seq == seen->frame) {
                    return false;  // stopping, and the last frame (running: false) went out already
                }
                std::string id_list;
                if (seen->ids != ids_rev) {
                    id_list = ids;
                    seen->ids = ids_rev;
                }
                const std::string data = frame;  // sent without the lock: a slow browser holds up no one
                seen->frame = frame_seq;
                lock.unlock();
                return (id_list.empty() || send_event(sink, "ids", id_list)) && send_event(sink, "", data);
            },
            [this](bool) { close_stream(); });
    }

    void field(const httplib::Request& req, httplib::Response& res) {
        const std::string agent = req.get_param_value("agent");
        if (agent.empty() || agent.size() > 256) {
            answer_error(res, 400, "expected ?agent=ID");
            return;
        }
        if (!open_stream(res)) {
            return;
        }
        {
            const std::lock_guard lock(mutex);
            ++fields[agent].watchers;
        }
        res.set_header("Cache-Control", "no-store");
        auto seen = std::make_shared<std::uint64_t>(0);
        res.set_chunked_content_provider(
            "text/event-stream",
            [this, agent, seen](std::size_t, httplib::DataSink& sink) {
                std::unique_lock lock(mutex);
                auto& slot = fields[agent];
                if (!changed.wait_for(lock, keepalive, [&] { return stopping || slot.seq != *seen; })) {
                    lock.unlock();
                    return sink.write(": idle\n\n", 9);
                }
                if (stopping) {
                    return false;
                }
                const std::string data = slot.data;
                *seen = slot.seq;
                lock.unlock();
                return send_event(sink, "", data);
            },
            [this, agent](bool) {
                {
                    const std::lock_guard lock(mutex);
                    --fields[agent].watchers;
                }
                close_stream();
            });
    }

    void key(const httplib::Request& req, httplib::Response& res) const {
        const json body = json::parse(req.body, nullptr, false);
        if (body.is_discarded() || !body.is_object()) {
            answer_error(res, 400, "expected a JSON object {\"agent\": ID, \"action\": ACTION}");
            return;
        }
        for (const auto& [k, v] : body.items()) {
            if (k != "agent" && k != "action") {
                answer_error(res, 400, fmt::format("unknown key \"{}\": expected agent and action", k));
                return;
            }
            if (!v.is_string()) {
                answer_error(res, 400, fmt::format("\"{}\" must be a string", k));
                return;
            }
        }
        if (!body.contains("agent") || !body.contains("action")) {
            answer_error(res, 400, "expected both \"agent\" and \"action\"");
            return;
        }
        if (const auto refused = r.key(body["agent"].get<std::string>(), body["action"].get<std::string>())) {
            answer_error(res, refused->status, refused->message);
            return;
        }
        res.status = 204;
    }

    /// Why a request is refused before routing, if it is. A web page the user opens elsewhere must not drive
    /// the drones: a POST must be JSON (a cross-site form or a text/plain fetch is not) from the viewer's own
    /// origin. On loopback, the Host header must name loopback too, so that a DNS name rebound to 127.0.0.1
    /// does not make a foreign page same-origin. Bound to another address, the names that reach the machine
    /// are unknown, and the Host is not checked.
    [[nodiscard]] std::optional<refusal> refused_before_routing(const httplib::Request& req) const {
        const std::string host = req.get_header_value("Host");
        if (is_loopback(options.host)) {
            const std::string p = std::to_string(port);
            bool known = false;
            for (const std::string& name :
                 {std::string("127.0.0.1"), std::string("localhost"), std::string("[::1]"), url_host(options.host)}) {
                known = known || host == fmt::format("{}:{}", name, p) || (port == 80 && host == name);
            }
            if (!known) {
                return refusal{421, "this viewer answers requests for 127.0.0.1:" + p + " or localhost:" + p +
                                        " only (Host header: \"" + host.substr(0, 64) + "\")"};
            }
        }
        if (req.method == "POST") {
            const std::string origin = req.get_header_value("Origin");
            if (!origin.empty() && origin != "http://" + host) {
                return refusal{
                    403, "cross-origin request refused: only the viewer's own page may send keys or stop the run"};
            }
            if (req.get_header_value("Content-Type").rfind("application/json", 0) != 0) {
                return refusal{415, "expected Content-Type: application/json"};
            }
        }
        return std::nullopt;
    }

    void install() {
        http.new_task_queue = [] { return new connection_threads(max_connections); };
        http.set_payload_max_length(max_body_bytes);
        http.set_read_timeout(read_timeout);
        http.set_write_timeout(write_timeout);
        http.set_keep_alive_max_count(100);
        http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
            if (req.path.find("..") != std::string::npos || req.path.size() > 256) {
                answer_error(res, 400, "bad path");
                return httplib::Server::HandlerResponse::Handled;
            }
            if (req.ranges.size() > 1) {  // httplib answers each range as a part: 2,000 of them made 32 KB into 64 MB
                answer_error(res, 416, "one byte range per request at most");
                return httplib::Server::HandlerResponse::Handled;
            }
            if (const auto refused = refused_before_routing(req)) {
                answer_error(res, refused->status, refused->message);
                return httplib::Server::HandlerResponse::Handled;
            }
            return httplib::Server::HandlerResponse::Unhandled;
        });
        http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
            std::string what = "internal error";
            try {
                std::rethrow_exception(std::move(ep));
            } catch (const std::exception& e) {
                what = e.what();
            } catch (...) {
                what = "internal error (not a std::exception)";  // answered 500 all the same, never a crash
            }
            answer_error(res, 500, what);
        });
        http.set_error_handler([](const httplib::Request&, httplib::Response& res) {
            if (res.body.empty()) {
                answer_error(res, res.status, res.status == 404 ? "not found" : "refused");
            }
        });
        http.Get("/", [](const httplib::Request&, httplib::Response& res) {
            res.set_header("Cache-Control", "no-store");
            res.set_content(page(), "text/html; charset=utf-8");
        });
        // The page's scripts change only with maf: a browser may keep them for a day.
        for (const auto& script :
             {std::pair{"/three.min.js", &three_js}, std::pair{"/orbit-controls.js", &orbit_controls_js}}) {
            http.Get(script.first, [text = script.second](const httplib::Request&, httplib::Response& res) {
                res.set_header("Cache-Control", "max-age=86400");
                res.set_content(text(), "text/javascript; charset=utf-8");
            });
        }
        http.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) {
            res.set_content((r.info ? r.info() : json::object()).dump(), "application/json");
        });
        http.Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
            if (r.replay) {  // nothing is live: it answered {}
                answer_error(res, 404, "a replay has no live state: its frames are in /api/replay");
                return;
            }
            res.set_content(owner_frame(), "application/json");
        });
        http.Get("/api/stream", [this](const httplib::Request&, httplib::Response& res) { frames(res); });
        http.Get("/api/field", [this](const httplib::Request& req, httplib::Response& res) { field(req, res); });
        if (r.key) {
            http.Post("/api/key", [this](const httplib::Request& req, httplib::Response& res) { key(req, res); });
        }
        if (r.stop) {
            http.Post("/api/stop", [this](const httplib::Request& req, httplib::Response& res) {
                const json body = json::parse(req.body, nullptr, false);
                if (body.is_discarded() || !body.is_object() || !body.empty()) {
                    answer_error(res, 400, "expected an empty JSON object, {}");
                    return;
                }
                r.stop();
                res.status = 204;
            });
        }
        if (r.replay) {
            http.Get("/api/replay", [this](const httplib::Request&, httplib::Response& res) { send_replay(res); });
        }
        if (r.replay_field) {
            http.Get("/api/replay/field", [this](const httplib::Request& req, httplib::Response& res) {
                const std::string agent = req.get_param_value("agent");
                const std::string frame_text = req.get_param_value("frame");
                std::uint64_t frame_index = 0;
                try {
                    std::size_t used = 0;
                    frame_index = std::stoull(frame_text, &used);
                    if (used != frame_text.size()) {
                        throw std::invalid_argument(frame_text);
                    }
                } catch (const std::exception&) {
                    answer_error(res, 400, "expected ?agent=ID&frame=N");
                    return;
                }
                if (const auto data = r.replay_field(agent, frame_index)) {
                    res.set_content(*data, "application/json");
                } else {
                    answer_error(res, 404, "no such recorded field");
                }
            });
        }
    }

    /// The replay from its one buffer, in chunks as the client reads them (httplib cuts a range out of it).
    void send_replay(httplib::Response& res) {
        {
            const std::lock_guard lock(mutex);
            if (replays >= max_replays) {
                answer_error(res, 503, fmt::format("at most {} replays are sent at once; try again", max_replays));
                return;
            }
            ++replays;
        }
        res.set_header("Cache-Control", "no-store");
        res.set_content_provider(
            r.replay->size(), "application/json",
            [body = r.replay](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                return sink.write(body->data() + offset, std::min(length, replay_chunk));
            },
            [this](bool) {
                const std::lock_guard lock(mutex);
                --replays;
            });
    }

    [[nodiscard]] std::string owner_frame() const {
        const std::lock_guard lock(mutex);
        return frame;
    }
};

server::server(server_options options, routes r) : impl_(std::make_unique<impl>()) {
    impl_->options = std::move(options);
    impl_->r = std::move(r);
    impl_->install();
    auto& http = impl_->http;
    const auto& o = impl_->options;
    // httplib's default sets SO_REUSEPORT, with which a second run could listen on the same port and take
    // half the pages and key commands of the first: SO_REUSEADDR only (a restart may still reuse the port).
    http.set_socket_options([this](socket_t sock) {
        const int yes = 1;
        setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
        impl_->listening = sock;
    });
    impl_->port = o.port == 0 ? http.bind_to_any_port(o.host) : (http.bind_to_port(o.host, o.port) ? o.port : -1);
    if (impl_->port < 0) {
        throw std::runtime_error(
            fmt::format("cannot listen on {}:{} (is the port taken, by another run's viewer say?); choose another port "
                        "in the viewer's config or with --viewer-port",
                        o.host, o.port));
    }
    if (is_loopback(o.host)) {
        impl_->reserve_other_loopback();
    }
    // httplib listens with a backlog of 5: a burst of connections (a browser opening its spares, many
    // viewers) overflowed it, and each connection dropped waited a second for its SYN to be resent. Listening
    // again on the bound socket sets a longer backlog.
    static_cast<void>(::listen(impl_->listening, SOMAXCONN));
    impl_->thread = std::thread([this] { impl_->http.listen_after_bind(); });
    // httplib's stop() does nothing before its listen loop runs, and the loop would then never end: a server
    // stopped right after it was made hung in stop(). Return once the loop runs.
    for (int i = 0; i < 2000 && !http.is_running(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
}

server::~server() {
    stop();
    if (impl_->reserved != INVALID_SOCKET) {
        ::close(impl_->reserved);
    }
}

void server::stop() {
    {
        std::unique_lock lock(impl_->mutex);
        impl_->stopping = true;
        impl_->changed.notify_all();
        // The streams send their last frame and end; a browser that does not take it is not waited for long.
        impl_->changed.wait_for(lock, std::chrono::seconds(1), [this] { return impl_->streams == 0; });
    }
    impl_->http.stop();
    if (impl_->thread.joinable()) {
        impl_->thread.join();
    }
}

int server::port() const noexcept {
    return impl_->port;
}

bool is_loopback(const std::string& host) {
    in_addr v4{};
    return host == "localhost" || host == "::1" ||
           (inet_pton(AF_INET, host.c_str(), &v4) == 1 && (ntohl(v4.s_addr) >> 24U) == 127);  // all of 127/8
}

std::string url_host(const std::string& host) {
    return host.find(':') != std::string::npos ? "[" + host + "]" : host;  // an IPv6 address, bracketed
}

std::string server::url() const {
    const std::string& host = impl_->options.host;
    const bool any = host == "0.0.0.0" || host == "::";
    return fmt::format("http://{}:{}/", any ? "127.0.0.1" : url_host(host), impl_->port);
}

void server::publish_frame(std::string frame, std::string ids, std::uint64_t ids_revision) {
    {
        const std::lock_guard lock(impl_->mutex);
        impl_->frame = std::move(frame);
        ++impl_->frame_seq;
        if (ids_revision != impl_->ids_rev) {
            impl_->ids = std::move(ids);
            impl_->ids_rev = ids_revision;
        }
    }
    impl_->changed.notify_all();
}

void server::publish_field(const std::string& agent, std::string field) {
    {
        const std::lock_guard lock(impl_->mutex);
        auto& slot = impl_->fields[agent];
        slot.data = std::move(field);
        ++slot.seq;
    }
    impl_->changed.notify_all();
}

std::set<std::string> server::watched_fields() const {
    const std::lock_guard lock(impl_->mutex);
    std::set<std::string> out;
    for (const auto& [agent, slot] : impl_->fields) {
        if (slot.watchers > 0) {
            out.insert(agent);
        }
    }
    return out;
}

std::string server::latest_frame() const {
    return impl_->owner_frame();
}

}  // namespace maf::viewer
