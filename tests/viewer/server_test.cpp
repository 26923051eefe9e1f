// The viewer's HTTP server: what it refuses.

#include "viewer/server.hpp"

#include <gtest/gtest.h>
#include <httplib.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

namespace maf::viewer {
namespace {

using namespace std::chrono_literals;

TEST(viewer_server, a_second_server_on_a_taken_port_is_refused) {
    const server first({"127.0.0.1", 0, 32}, {});
    try {
        const server second({"127.0.0.1", first.port(), 32}, {});
        ADD_FAILURE() << "two servers listen on port " << first.port();
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("is the port taken"), std::string::npos) << e.what();
    }
}

TEST(viewer_server, a_port_held_on_the_other_loopback_family_is_refused) {
    // localhost:P reached whichever of two runs serving 127.0.0.1:P and [::1]:P the browser tried first.
    for (const auto& [first_host, second_host] :
         {std::pair<std::string, std::string>{"127.0.0.1", "::1"}, {"::1", "127.0.0.1"}}) {
        const server first({first_host, 0, 32}, {});
        try {
            const server second({second_host, first.port(), 32}, {});
            ADD_FAILURE() << "a second server listens on " << second.url() << " beside " << first.url();
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find("taken"), std::string::npos) << e.what();
        }
    }
    const server v6({"::1", 0, 32}, {});
    EXPECT_EQ(v6.url(), fmt::format("http://[::1]:{}/", v6.port()));
    // A socket of another program on ::1 keeps a viewer off 127.0.0.1 at that port.
    const int other = ::socket(AF_INET6, SOCK_STREAM, 0);
    sockaddr_in6 a{};
    a.sin6_family = AF_INET6;
    a.sin6_addr = in6addr_loopback;
    ASSERT_EQ(::bind(other, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
    socklen_t length = sizeof a;
    ::getsockname(other, reinterpret_cast<sockaddr*>(&a), &length);
    const int port = ntohs(a.sin6_port);
    try {
        const server blocked({"127.0.0.1", port, 32}, {});
        ADD_FAILURE() << "a viewer listens on 127.0.0.1:" << port << " while ::1:" << port << " is taken";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("the port is taken on ::1"), std::string::npos) << e.what();
    }
    ::close(other);
}

TEST(viewer_server, a_server_stopped_right_after_it_starts_stops) {
    for (int i = 0; i < 50; ++i) {  // stop() raced the listen loop's start and hung now and then
        server s({"127.0.0.1", 0, 32}, {});
        s.stop();
    }
}

/// A live server whose key route counts the keys it takes.
struct key_server {
    key_server() : s({"127.0.0.1", 0, 32}, make_routes()) {}
    routes make_routes() {
        routes r;
        r.info = [] { return json{{"mode", "live"}}; };
        r.key = [this](const std::string&, const std::string&) -> std::optional<refusal> {
            ++keys;
            return std::nullopt;
        };
        r.stop = [this] { ++stops; };
        return r;
    }
    std::atomic<int> keys{0};
    std::atomic<int> stops{0};
    server s;
};

int post(int port, const httplib::Headers& headers, const std::string& type) {
    httplib::Client c("127.0.0.1", port);
    const auto res = c.Post("/api/key", headers, R"({"agent": "X", "action": "FRONT"})", type);
    return res ? res->status : -1;
}

TEST(viewer_server, keys_come_only_as_json_from_the_viewers_own_page) {
    key_server k;
    const int port = k.s.port();
    const std::string own = "http://127.0.0.1:" + std::to_string(port);
    EXPECT_EQ(post(port, {}, "application/json"), 204) << "a script or the page without an Origin";
    EXPECT_EQ(post(port, {{"Origin", own}}, "application/json"), 204) << "the viewer's own page";
    EXPECT_EQ(post(port, {{"Origin", "http://evil.example"}}, "application/json"), 403) << "another site";
    EXPECT_EQ(post(port, {{"Origin", own}}, "text/plain"), 415) << "a simple request, which needs no preflight";
    EXPECT_EQ(post(port, {}, "application/x-www-form-urlencoded"), 415) << "a cross-site form";
    EXPECT_EQ(k.keys, 2);
}

TEST(viewer_server, the_emergency_stop_comes_only_as_an_empty_json_object_from_the_viewers_own_page) {
    key_server k;
    const int port = k.s.port();
    const auto stop = [&](const httplib::Headers& headers, const std::string& body, const std::string& type) {
        httplib::Client c("127.0.0.1", port);
        const auto res = c.Post("/api/stop", headers, body, type);
        return res ? res->status : -1;
    };
    const std::string own = "http://127.0.0.1:" + std::to_string(port);
    EXPECT_EQ(stop({{"Origin", own}}, "{}", "application/json"), 204);
    EXPECT_EQ(stop({{"Origin", "http://evil.example"}}, "{}", "application/json"), 403) << "another site";
    EXPECT_EQ(stop({}, "{}", "text/plain"), 415) << "a simple request";
    EXPECT_EQ(stop({}, R"({"why": "x"})", "application/json"), 400);
    EXPECT_EQ(stop({}, "[]", "application/json"), 400);
    EXPECT_EQ(k.stops, 1);
    server replay({"127.0.0.1", 0, 32}, routes{});
    httplib::Client c("127.0.0.1", replay.port());
    const auto res = c.Post("/api/stop", "{}", "application/json");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 404) << "nothing to stop";
}

TEST(viewer_server, on_loopback_only_loopback_names_are_served) {
    key_server k;
    const int port = k.s.port();
    httplib::Client c("127.0.0.1", port);
    for (const std::string host : {"127.0.0.1", "localhost"}) {
        const auto res = c.Get("/api/info", {{"Host", host + ":" + std::to_string(port)}});
        ASSERT_TRUE(res);
        EXPECT_EQ(res->status, 200) << host;
    }
    const auto rebound = c.Get("/api/info", {{"Host", "evil.example:" + std::to_string(port)}});
    ASSERT_TRUE(rebound);
    EXPECT_EQ(rebound->status, 421) << "a DNS name rebound to 127.0.0.1";
    EXPECT_NE(rebound->body.find("answers requests for 127.0.0.1"), std::string::npos) << rebound->body;
    EXPECT_EQ(post(port,
                   {{"Host", "evil.example:" + std::to_string(port)},
                    {"Origin", "http://evil.example:" + std::to_string(port)}},
                   "application/json"),
              421);
    EXPECT_EQ(k.keys, 0);
}

/// Polls `ok` every 50 ms for up to 10 s: the server ends a replay whose client went away at its next write.
template <class F>
bool eventually_ok(F&& ok) {
    for (int i = 0; i < 200; ++i) {
        if (ok()) {
            return true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
}

TEST(viewer_server, every_loopback_address_keeps_the_host_check) {
    EXPECT_TRUE(is_loopback("127.0.0.2"));
    EXPECT_TRUE(is_loopback("127.255.0.1"));
    EXPECT_FALSE(is_loopback("128.0.0.1"));
    EXPECT_FALSE(is_loopback("10.0.0.1"));
    EXPECT_EQ(url_host("::1"), "[::1]");
    EXPECT_EQ(url_host("127.0.0.2"), "127.0.0.2");
    // On 127.0.0.2 the Host was not checked: a name rebound to it reached the viewer.
    server s({"127.0.0.2", 0, 32}, {});
    EXPECT_EQ(s.url(), "http://127.0.0.2:" + std::to_string(s.port()) + "/");
    httplib::Client c("127.0.0.2", s.port());
    const auto own = c.Get("/api/info");
    ASSERT_TRUE(own);
    EXPECT_EQ(own->status, 200) << "the address it listens on";
    const auto rebound = c.Get("/api/info", {{"Host", "evil.example:" + std::to_string(s.port())}});
    ASSERT_TRUE(rebound);
    EXPECT_EQ(rebound->status, 421);
}

/// A TCP connection to 127.0.0.1:port that sends `request` (nothing: an idle connection) and reads nothing.
class raw_connection {
public:
    /// Connects to 127.0.0.1:`port` from address `from` and sends `request`.
    raw_connection(int port, const std::string& request, const char* from = "127.0.0.1")
        : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
        sockaddr_in source{};
        source.sin_family = AF_INET;
        ::inet_pton(AF_INET, from, &source.sin_addr);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<std::uint16_t>(port));
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        connected_ = ::bind(fd_, reinterpret_cast<const sockaddr*>(&source), sizeof source) == 0 &&
                     ::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0 && send(request);
    }
    /// Sends `bytes`; false once the server has closed the connection.
    bool send(const std::string& bytes) const {
        return ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(bytes.size());
    }
    /// True once the server has closed the connection (after whatever it sent), within `wait`.
    [[nodiscard]] bool closed_within(std::chrono::milliseconds wait) const {
        const auto until = std::chrono::steady_clock::now() + wait;
        std::string got;
        for (;;) {
            const auto n = read_some(until, got);
            if (n <= 0) {
                return n == 0;
            }
        }
    }
    raw_connection(const raw_connection&) = delete;
    raw_connection& operator=(const raw_connection&) = delete;
    ~raw_connection() { ::close(fd_); }
    [[nodiscard]] bool connected() const noexcept { return connected_; }
    /// True once `text` arrived, within `wait`.
    [[nodiscard]] bool receives(std::string_view text, std::chrono::milliseconds wait) const {
        std::string got;
        const auto until = std::chrono::steady_clock::now() + wait;
        while (got.find(text) == std::string::npos) {
            if (read_some(until, got) <= 0) {
                return false;
            }
        }
        return true;
    }

private:
    /// Waits until `until` for bytes and appends them to `got`: how many came, 0 once the server closed the
    /// connection, -1 at the deadline.
    ssize_t read_some(std::chrono::steady_clock::time_point until, std::string& got) const {
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
        pollfd p{fd_, POLLIN, 0};
        if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) {
            return -1;
        }
        std::array<char, 512> buffer{};
        const auto n = ::recv(fd_, buffer.data(), buffer.size(), 0);
        if (n > 0) {
            got.append(buffer.data(), static_cast<std::size_t>(n));
        }
        return n < 0 ? 0 : n;  // an error (a reset) ends the connection as a close does
    }

    int fd_;
    bool connected_ = false;
};

TEST(viewer_server, idle_connections_and_open_streams_leave_the_page_and_the_api_served) {
    key_server k;
    const int port = k.s.port();
    std::vector<std::unique_ptr<raw_connection>> held;
    const std::string stream = "GET /api/stream HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\n\r\n";
    for (int i = 0; i < 200 + 32; ++i) {
        held.push_back(std::make_unique<raw_connection>(port, i < 200 ? "" : stream));
        ASSERT_TRUE(held.back()->connected()) << i;
    }
    // Each stream holds its slot once its greeting came; a slower server (the sanitizers) had not taken all 32
    // when the 33rd asked, which then streamed instead of being refused.
    for (std::size_t i = 200; i < held.size(); ++i) {
        ASSERT_TRUE(held[i]->receives("retry:", std::chrono::seconds(10))) << "stream " << i - 200;
    }
    // httplib's pool of 40 threads, one per connection, left the page waiting for the idle ones to time out
    // (5 s); a second is a generous bound for a page served at once (the benchmark measures how fast).
    httplib::Client c("127.0.0.1", port);
    c.set_connection_timeout(1);
    c.set_read_timeout(1);
    for (const auto* path : {"/", "/api/info"}) {
        const auto start = std::chrono::steady_clock::now();
        const auto res = c.Get(path);
        ASSERT_TRUE(res) << path << ": " << httplib::to_string(res.error());
        EXPECT_EQ(res->status, 200) << path;
        std::cout << path << " served in "
                  << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()
                  << " ms beside 200 idle connections and 32 streams\n";
    }
    const auto more = c.Get("/api/stream");
    ASSERT_TRUE(more);
    EXPECT_EQ(more->status, 503) << "the 33rd stream is refused, not left waiting";
}

TEST(viewer_server, a_slowloris_from_one_address_is_cut_off_and_other_addresses_are_served) {
    // The probe's attack: 1,030 connections, each sending a byte of its request every 2 s, kept /api/info
    // unanswered for 30 s.
    rlimit files{};
    getrlimit(RLIMIT_NOFILE, &files);
    files.rlim_cur = std::max<rlim_t>(files.rlim_cur, std::min<rlim_t>(files.rlim_max, 4096));
    setrlimit(RLIMIT_NOFILE, &files);
    ASSERT_GE(files.rlim_cur, 2048U) << "this test needs 2,048 open files";
    key_server k;
    const int port = k.s.port();
    const std::string request = "GET /api/info HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\n\r\n";
    std::vector<std::unique_ptr<raw_connection>> slow;
    for (int i = 0; i < 1030; ++i) {
        slow.push_back(std::make_unique<raw_connection>(port, request.substr(0, 1)));
        ASSERT_TRUE(slow.back()->connected()) << i;
    }
    const auto start = std::chrono::steady_clock::now();
    std::atomic<bool> done{false};
    std::thread drip([&] {  // a byte every 2 s on each connection, as long as the server keeps it
        for (std::size_t sent = 1; !done && sent < request.size(); ++sent) {
            for (int i = 0; i < 20 && !done; ++i) {
                std::this_thread::sleep_for(100ms);
            }
            for (auto& c : slow) {
                c->send(request.substr(sent, 1));
            }
        }
    });
    // Another address is answered at once; the connections past 256 of one address are refused at once.
    std::this_thread::sleep_for(500ms);
    raw_connection other(port, request, "127.0.0.2");
    ASSERT_TRUE(other.connected());
    EXPECT_TRUE(other.receives("\"mode\":\"live\"", 2s)) << "/api/info from 127.0.0.2 beside 1,030 slow connections";
    std::size_t refused = 0;
    for (auto& c : slow) {
        refused += c->receives("too many connections from this address", 10ms) ? 1 : 0;
    }
    EXPECT_EQ(refused, 1030U - 256U);
    // The 256 are cut 10 s after their first byte, before their request (of some 40 bytes) has arrived.
    std::size_t cut = 0;
    for (auto& c : slow) {
        cut += c->closed_within(15s) ? 1 : 0;
    }
    done = true;
    drip.join();
    std::cout << "all 1,030 slow connections closed "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
              << " s after their first byte\n";
    EXPECT_EQ(cut, 1030U);
    raw_connection again(port, request);
    EXPECT_TRUE(again.receives("\"mode\":\"live\"", 2s)) << "127.0.0.1 is served again";
}

TEST(viewer_server, a_replay_is_sent_from_one_buffer_to_four_clients_at_once_and_one_range_each) {
    routes r;
    // 64 MB: more than a socket's buffers, so a client that reads nothing holds its replay. Each request
    // copied the replay (12 slow clients of an 848 MB run took 5 GB).
    auto body = std::make_shared<std::string>(std::size_t{64} << 20U, 'x');
    body->replace(0, 10, "0123456789");
    const std::shared_ptr<const std::string> replay = std::move(body);
    r.replay = replay;
    server s({"127.0.0.1", 0, 32}, std::move(r));
    const std::string host = "Host: 127.0.0.1:" + std::to_string(s.port()) + "\r\n";
    std::vector<std::unique_ptr<raw_connection>> slow;
    for (int i = 0; i < 4; ++i) {
        slow.push_back(std::make_unique<raw_connection>(s.port(), "GET /api/replay HTTP/1.1\r\n" + host + "\r\n"));
        ASSERT_TRUE(slow.back()->receives("200 OK", std::chrono::seconds(10))) << "replay " << i;
    }
    EXPECT_LE(replay.use_count(), 1 + 1 + 4) << "the test's, the server's and one per replay under way: no copies";
    httplib::Client c("127.0.0.1", s.port());
    const auto fifth = c.Get("/api/replay");
    ASSERT_TRUE(fifth);
    EXPECT_EQ(fifth->status, 503) << "a fifth replay waits for one of the four";
    EXPECT_NE(fifth->body.find("at most 4 replays"), std::string::npos) << fifth->body;
    const auto state = c.Get("/api/state");
    ASSERT_TRUE(state);
    EXPECT_EQ(state->status, 404) << "a replay has no live state (it answered {}): " << state->body;
    EXPECT_NE(state->body.find("its frames are in /api/replay"), std::string::npos) << state->body;
    slow.clear();  // the four end
    ASSERT_TRUE(eventually_ok([&] {
        const auto one = c.Get("/api/replay", {{"Range", "bytes=2-5"}});
        return one && one->status == 206 && one->body == "2345";
    }));
    std::string ranges = "bytes=0-0";
    for (int k = 1; k < 900; ++k) {  // each range was sent as a part: 2,000 made 32 KB into 64 MB
        ranges += fmt::format(",{}-{}", k, k);
    }
    const auto many = c.Get("/api/replay", {{"Range", ranges}});
    ASSERT_TRUE(many);
    EXPECT_EQ(many->status, 416);
    EXPECT_LT(many->body.size(), 1000U);
}

}  // namespace
}  // namespace maf::viewer
