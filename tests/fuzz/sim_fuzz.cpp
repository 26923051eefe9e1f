// libFuzzer target: the virtual Crazyflie's packet handler fed a stream of packets (each prefixed by
// its length), with the flight model advanced between them. It must never crash or misbehave.

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "crazyflie/virtual_crazyflie.hpp"

using namespace maf::crazyflie;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    crazyflie_model model({0, 0, 0, 0}, (size & 1U) != 0);
    double t = 0;
    for (std::size_t at = 0; at < size;) {
        const std::size_t n = data[at++];
        if (n > size - at) {
            break;
        }
        try {
            const packet p = packet::parse({data + at, n});
            for (const auto& reply : model.handle(p, t)) {
                if (reply.payload.size() > max_payload) {
                    __builtin_trap();
                }
            }
        } catch (const crtp_error&) {
            // not a packet at all: a link would have dropped it
        }
        at += n;
        t += 0.01;
        static_cast<void>(model.advance(t));
        const auto& s = model.state();
        if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.z) || s.z < 0) {
            __builtin_trap();
        }
    }
    return 0;
}
