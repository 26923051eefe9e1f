#pragma once
// The embedded communicator: threads of one process share states by pointer, never copied.

#include <atomic>
#include <map>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <typeindex>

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
    std::shared_ptr<const void> do_derive(
        std::string_view channel, const codec& c, std::type_index derived,
        const std::function<std::shared_ptr<const void>(std::vector<erased_entry>)>& make) override;

private:
    struct slot {
        std::shared_ptr<const void> state;
        const codec* type;
    };
    using channel_map = std::map<std::string, slot, std::less<>>;
    using store = std::map<std::string, channel_map, std::less<>>;
    struct derived_value {
        std::uint64_t version;
        std::shared_ptr<const void> value;
    };

    static void check_type(std::string_view channel, std::string_view id, const slot& s, const codec& c);

    bool staged_;
    std::shared_mutex mutex_;
    store visible_;
    store pending_;
    std::mutex pending_mutex_;
    std::atomic<bool> stopped_{false};
    std::map<std::string, std::uint64_t, std::less<>> versions_;  // per channel, bumped by every visible change
    std::mutex derived_mutex_;
    std::map<std::pair<std::string, std::type_index>, derived_value> derived_;
};

}  // namespace maf
