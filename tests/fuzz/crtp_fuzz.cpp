// libFuzzer target: the CRTP decoder. Every decoder either returns or throws crtp_error; nothing else
// (a crash, a read past the end, another exception) is allowed.

#include <cstddef>
#include <cstdint>

#include "crazyflie/crtp.hpp"

using namespace maf::crazyflie;

template <class F>
void decoding(F&& f) {
    try {
        f();
    } catch (const crtp_error&) {
        // rejected with a reason: what a bad packet must get
    }
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    packet p;
    try {
        p = packet::parse({data, size});
    } catch (const crtp_error&) {
        return 0;
    }
    decoding([&] { static_cast<void>(decode_toc_info(p)); });
    decoding([&] { static_cast<void>(decode_toc_item(p)); });
    decoding([&] { static_cast<void>(decode_log_request(p)); });
    decoding([&] { static_cast<void>(decode_log_reply(p)); });
    decoding([&] { static_cast<void>(decode_log_data(p)); });
    decoding([&] { static_cast<void>(decode_param_read_request(p)); });
    decoding([&] { static_cast<void>(decode_param_read_reply(p)); });
    decoding([&] { static_cast<void>(decode_param_write(p)); });
    decoding([&] { static_cast<void>(decode_setpoint(p)); });
    decoding([&] { static_cast<void>(decode_high_level(p)); });
    decoding([&] { static_cast<void>(decode_protocol_version(p)); });
    // What decodes re-encodes to the same packet.
    decoding([&] {
        const auto s = decode_setpoint(p);
        if (encode(s).payload != p.payload) {
            __builtin_trap();
        }
    });
    return 0;
}
