#pragma once
// A Crazyflie client over any link: the connect sequence, tables of contents (shared by CRC, cached on disk),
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
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "crazyflie/crtp.hpp"
#include "crazyflie/link.hpp"

namespace maf::crazyflie {

/// The tables of contents a run's clients have read, by kind and CRC, so that drones of one firmware share one
/// download: the first client to need a TOC fetches it while the others wait for it, and each TOC is kept on
/// disk too when `dir` is set (read back by the next run).
class toc_store {
public:
    using toc = std::map<std::string, toc_item>;
    explicit toc_store(std::filesystem::path dir = {}) : dir_(std::move(dir)) {}
    /// The TOC `kind` ("log" or "param") with `crc` and `count` items: known, on disk, or fetched by `download`
    /// (outside the lock; when it throws, the next client to ask fetches it).
    [[nodiscard]] toc get(const std::string& kind, std::uint32_t crc, std::uint16_t count,
                          const std::function<toc()>& download);
    /// How many TOCs were fetched from a drone rather than from memory or disk.
    [[nodiscard]] std::size_t downloads() const;

private:
    using key = std::pair<std::string, std::uint32_t>;
    [[nodiscard]] std::filesystem::path file_of(const key& k) const;  ///< its file on disk: log_0123abcd.json
    [[nodiscard]] std::optional<toc> read(const key& k, std::uint16_t count) const;
    void write(const key& k, const toc& t) const;

    std::filesystem::path dir_;
    mutable std::mutex mutex_;
    std::condition_variable changed_;
    std::map<key, toc> known_;
    std::set<key> fetching_;
    std::size_t downloads_ = 0;
};

struct client_options {
    std::chrono::milliseconds timeout{250};  ///< per try of a request
    int tries = 8;                           ///< UDP resends nothing itself
    std::filesystem::path toc_cache;         ///< where TOCs are kept by CRC; empty: no cache
    std::shared_ptr<toc_store> tocs{};       ///< shared by the clients of a run; null: one of its own on toc_cache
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
    /// A take-off, landing or stop of the high-level commander; its answer (0 done, 1 refused by the planner, EBUSY
    /// blocked by the supervisor), tried `command_tries` times `command_timeout` apart, as the drone waits meanwhile
    /// on its last setpoint; link_error without one.
    [[nodiscard]] std::uint8_t command(const high_level& h);
    static constexpr int command_tries = 4;
    static constexpr std::chrono::milliseconds command_timeout{100};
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
    /// What one broadcast of its link reaches (link::broadcast_domain); empty when it cannot broadcast.
    [[nodiscard]] std::string broadcast_domain() const { return link_->broadcast_domain(); }
    /// Sends `p` to every Crazyflie of broadcast_domain() (link::broadcast).
    void broadcast(const packet& p) { link_->broadcast(p); }
    /// Every request from now on, and one waiting, fails at once (link_error): a run that stops does not wait
    /// for a connect to time out.
    void cancel();
    /// When the last packet of any kind arrived.
    [[nodiscard]] std::chrono::steady_clock::time_point last_heard() const;
    [[nodiscard]] const std::string& uri() const noexcept { return link_->uri(); }

private:
    using toc = std::map<std::string, toc_item>;
    /// Sends `p` until a packet `accept` takes arrives; throws link_error naming `what` after all tries (the
    /// options' tries and timeout where these are 0).
    packet request(const packet& p, const std::function<bool(const packet&)>& accept, const std::string& what,
                   int tries = 0, std::chrono::milliseconds timeout = {});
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
        std::uint16_t period_ms = 0;
        log_callback on_data;
        std::chrono::steady_clock::time_point heard;  ///< its last data, or when it was started
        std::chrono::steady_clock::time_point revived{};
        bool reviving = false;  ///< sent again, no data since: the answers are nobody's to wait for
    };
    std::map<std::uint8_t, log_block> blocks_;
    std::chrono::steady_clock::time_point last_heard_;
    std::exception_ptr error_;  ///< raised by the link while receiving; rethrown to the caller
    bool cancelled_ = false;
    bool quit_ = false;
    std::thread receiver_;
};

}  // namespace maf::crazyflie
