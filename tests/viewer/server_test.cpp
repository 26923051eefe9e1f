// The viewer's HTTP server: what it refuses.

#include "viewer/server.hpp"

#include <gtest/gtest.h>
#include <httplib.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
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

TEST(viewer_server, a_second_server_on_a_taken_port_is_refused) {
    const server first({"127.0.0.1", 0, 32}, {});
    try {
        const server second({"127.0.0.1", first.port(), 32}, {});
        ADD_FAILURE() << "two servers listen on port " << first.port();
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("is the port taken"), std::string::npos) << e.what();
    }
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
        return r;
    }
    std::atomic<int> keys{0};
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
    raw_connection(int port, const std::string& request) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<std::uint16_t>(port));
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0 &&
                     ::send(fd_, request.data(), request.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(request.size());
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
            const auto left =
                std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
            pollfd p{fd_, POLLIN, 0};
            if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) {
                return false;
            }
            std::array<char, 512> buffer{};
            const auto n = ::recv(fd_, buffer.data(), buffer.size(), 0);
            if (n <= 0) {
                return false;
            }
            got.append(buffer.data(), static_cast<std::size_t>(n));
        }
        return true;
    }

private:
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
