#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "maf/communicator.hpp"

namespace maf {
namespace {

struct counter_state {
    std::string text;
};

TEST(StateBuffers, ReusesABufferOnceNoReaderHoldsIt) {
    state_buffers<counter_state> buffers;
    auto first = buffers.next();
    first->text = std::string(100, 'x');  // beyond the short-string buffer: its capacity is kept
    const counter_state* address = first.get();
    first.reset();
    const auto again = buffers.next();
    EXPECT_EQ(again.get(), address);
    EXPECT_EQ(again->text.size(), 100U);  // old contents: the publisher overwrites what it publishes
}

TEST(StateBuffers, NeverHandsOutABufferSomeoneStillReads) {
    state_buffers<counter_state> buffers;
    std::shared_ptr<const counter_state> published = buffers.next();  // as a communicator holds it
    const auto second = buffers.next();
    EXPECT_NE(second.get(), published.get());
    std::shared_ptr<const counter_state> read = second;
    // Beyond the pool's size every buffer is held: the next ones are fresh, none is shared.
    std::vector<std::shared_ptr<const counter_state>> held{published, read};
    for (int i = 0; i < 6; ++i) {
        held.push_back(buffers.next());
        for (std::size_t j = 0; j + 1 < held.size(); ++j) {
            EXPECT_NE(held[j].get(), held.back().get());
        }
    }
}

}  // namespace
}  // namespace maf
