#pragma once
// A client's position log as the link tests read it: the packets counted and the last x.

#include <atomic>
#include <memory>

#include "crazyflie/client.hpp"

namespace maf::crazyflie {

/// Starts a log of stateEstimate.x/y/z/yaw every 20 ms on `c`. The client's receiving thread may outlive
/// this object: what the callback writes is shared with it.
class position_log {
public:
    explicit position_log(client& c) {
        c.start_log({"stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.yaw"}, 20,
                    [seen = seen_](std::uint32_t, const std::vector<double>& v) {
                        seen->x = v[0];
                        ++seen->frames;
                    });
    }
    [[nodiscard]] int frames() const { return seen_->frames; }
    [[nodiscard]] double x() const { return seen_->x; }

private:
    struct seen {
        std::atomic<int> frames{0};
        std::atomic<double> x{0};
    };
    std::shared_ptr<seen> seen_ = std::make_shared<seen>();
};

}  // namespace maf::crazyflie
