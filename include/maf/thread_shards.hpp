#pragma once
// Per-thread slots without thread_local: what the threads of one tick fill or read without contending on one
// lock (the runtime stages publishes in them, MemoryCommunicator keeps per-thread copies of derived values).

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>

namespace maf {

/// `N` slots of `T` that threads claim one each, starting at a hash of their id; with more threads than slots, the
/// later ones share one. Each slot has its own mutex for that case (uncontended otherwise), and sits on cache lines
/// of its own.
template <class T, std::size_t N = 16>
class thread_shards {
public:
    static constexpr std::size_t size = N;
    struct alignas(64) shard {
        std::atomic<std::thread::id> owner{};
        std::mutex mutex;
        T value{};
    };

    /// The calling thread's slot.
    [[nodiscard]] shard& mine() {
        const auto me = std::this_thread::get_id();
        std::uint64_t h = std::hash<std::thread::id>{}(me);
        // Thread ids are aligned addresses: their bits are mixed first.
        h ^= h >> 33U;
        h *= 0xff51afd7ed558ccdULL;
        h ^= h >> 33U;
        const std::size_t first = h % N;
        for (std::size_t k = 0; k < N; ++k) {
            shard& s = shards_[(first + k) % N];
            auto owner = s.owner.load(std::memory_order_acquire);
            if (owner == me || (owner == std::thread::id{} && s.owner.compare_exchange_strong(owner, me))) {
                return s;
            }
        }
        return shards_[first];
    }

    [[nodiscard]] std::array<shard, N>& all() noexcept { return shards_; }

private:
    std::array<shard, N> shards_;
};

}  // namespace maf
