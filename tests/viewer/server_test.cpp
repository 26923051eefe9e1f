// The viewer's HTTP server: what it refuses.

#include "viewer/server.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace maf::viewer
