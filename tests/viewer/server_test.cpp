// The viewer's HTTP server: what it refuses.

#include "viewer/server.hpp"

#include <gtest/gtest.h>
#include <httplib.h>

#include <atomic>
#include <stdexcept>
#include <string>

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

}  // namespace
}  // namespace maf::viewer
