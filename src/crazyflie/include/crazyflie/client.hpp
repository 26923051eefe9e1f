#pragma once
// A Crazyflie client over any link: the connect sequence, tables of contents (cached on disk by CRC),
// parameters, log blocks and setpoints, with a timeout on every request.

#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "crazyflie/crtp.hpp"
#include "crazyflie/link.hpp"

namespace maf::crazyflie {

struct client_options {
    std::chrono::milliseconds timeout{250};  ///< per try of a request
    int tries = 8;                           ///< UDP resends nothing itself
    std::filesystem::path toc_cache;         ///< where TOCs are kept by CRC; empty: no cache
};

class client {
public:
    using log_callback = std::function<void(std::uint32_t timestamp_ms, const std::vector<double>& values)>;

    client(std::unique_ptr<link> l, client_options options);
    client(const client&) = delete;
    client& operator=(const client&) = delete;
    ~client();

    /// Spec section 8: protocol version, log reset, both TOCs, memory count. Throws link_error when the
    /// drone does not answer.
    void connect();
    [[nodiscard]] std::uint8_t protocol_version() const noexcept { return version_; }
    [[nodiscard]] bool has_param(const std::string& name) const { return params_.contains(name); }
    [[nodiscard]] bool has_log(const std::string& name) const { return logs_.contains(name); }
    /// Asks the supervisor to arm (or disarm) the motors and returns its answer; link_error without one.
    [[nodiscard]] arming_reply arm(bool on);
    [[nodiscard]] double read_param(const std::string& name);
    void write_param(const std::string& name, double value);
    /// Creates and starts a log block of `variables` (group.name), the next block number; `on_data` runs on the
    /// receive thread.
    void start_log(const std::vector<std::string>& variables, std::uint16_t period_ms, log_callback on_data);
    /// Creates and starts again, without waiting for answers, every log block whose data stopped for longer than
    /// `log_silence` or three of its periods (at most once per `log_silence`): after 1 s without a packet the
    /// firmware deletes every log block (log.c). Returns the blocks it sent again. Throws as send does.
    std::vector<std::uint8_t> revive_logs();
    static constexpr std::chrono::milliseconds log_silence{1000};
    /// Sends without waiting for an answer (setpoints). Throws what the link's thread raised, if anything.
    void send(const packet& p);
    /// When the last packet of any kind arrived.
    [[nodiscard]] std::chrono::steady_clock::time_point last_heard() const;
    [[nodiscard]] const std::string& uri() const noexcept { return link_->uri(); }

private:
    using toc = std::map<std::string, toc_item>;
    /// Sends `p` until a packet `accept` takes arrives; throws link_error naming `what` after all tries.
    packet request(const packet& p, const std::function<bool(const packet&)>& accept, const std::string& what);
    toc fetch_toc(std::uint8_t port);
    void receive_loop();
    [[nodiscard]] const toc_item& param(const std::string& name) const;

    std::unique_ptr<link> link_;
    client_options options_;
    std::uint8_t version_ = 0;
    toc logs_;
    toc params_;
    mutable std::mutex mutex_;
    std::condition_variable arrived_;
    std::deque<packet> inbox_;
    struct log_block {
        std::vector<log_entry> entries;
        std::uint16_t period_ms;
        log_callback on_data;
        std::chrono::steady_clock::time_point heard;  ///< its last data, or when it was started
        std::chrono::steady_clock::time_point revived{};
        bool reviving = false;  ///< sent again, no data since: the answers are nobody's to wait for
    };
    std::map<std::uint8_t, log_block> blocks_;
    std::chrono::steady_clock::time_point last_heard_;
    std::exception_ptr error_;  ///< raised by the link while receiving; rethrown to the caller
    bool quit_ = false;
    std::thread receiver_;
};

}  // namespace maf::crazyflie
