#pragma once
// The embedded communicator: threads of one process share states by pointer, never copied.

#include <atomic>
#include <map>
#include <mutex>
#include <shared_mutex>
#include <string>

#include "maf/communicator.hpp"
#include "maf/registry.hpp"

namespace maf {

class memory_communicator final : public communicator {
public:
    memory_communicator(config_reader& config, const communicator_options& options);

    void request_stop(std::string_view reason) override;
    [[nodiscard]] bool stop_requested() override { return stopped_.load(std::memory_order_acquire); }
    void commit() override;
    [[nodiscard]] bool crosses_processes() const noexcept override { return false; }
    void clear() override;
    [[nodiscard]] std::string describe() const override { return "memory"; }

protected:
    void do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                    const codec& c) override;
    std::vector<erased_entry> do_read_all(std::string_view channel, const codec& c) override;
    std::shared_ptr<const void> do_read(std::string_view channel, std::string_view id, const codec& c) override;

private:
    struct slot {
        std::shared_ptr<const void> state;
        const codec* type;
    };
    using channel_map = std::map<std::string, slot, std::less<>>;
    using store = std::map<std::string, channel_map, std::less<>>;

    static void check_type(std::string_view channel, std::string_view id, const slot& s, const codec& c);

    bool staged_;
    std::shared_mutex mutex_;
    store visible_;
    store pending_;
    std::mutex pending_mutex_;
    std::atomic<bool> stopped_{false};
};

}  // namespace maf
