#include <algorithm>
#include <chrono>
#include <iostream>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "field/field.hpp"

namespace maf::cli {

namespace {

/// Median over `repetitions` batches of the mean time of one call, in microseconds.
template <class F>
double median_us(int repetitions, int batch, F&& f) {
    std::vector<double> means;
    for (int r = 0; r < repetitions; ++r) {
        const auto start = std::chrono::steady_clock::now();
        for (int i = 0; i < batch; ++i) {
            f();
        }
        means.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count() /
                        batch);
    }
    std::nth_element(means.begin(), means.begin() + static_cast<std::ptrdiff_t>(means.size() / 2), means.end());
    return means[means.size() / 2];
}

}  // namespace

int bench_perception(int repetitions) {
    using namespace field;
    // The scene: 4 neighbours and 5 points of interest in view, a wall in view.
    const std::vector<vec2> neighbours{{-2.2, 0.9}, {-1.9, 1.2}, {-2.4, 0.6}, {-2.0, 0.75}};
    const std::vector<vec2> points{{-2.1, 1.0}, {-2.3, 0.8}, {-1.8, 0.7}, {-2.05, 1.1}, {-2.25, 0.95}};
    const scene s{{-2.1, 0.9}, neighbours, points, limits{}};
    const params p;
    perception fast(p);
    std::vector<float> f(static_cast<std::size_t>(p.size) * p.size);
    volatile int sink = 0;
    const double reference = median_us(std::max(3, repetitions / 4), 20, [&] {
        sink = sink + static_cast<int>(decide(pool<double>(reference_field(s, p), p.size, p.pooling)));
    });
    const double full = median_us(repetitions, 2000, [&] { sink = sink + static_cast<int>(decide(fast.field(s, f))); });
    const double decision =
        median_us(repetitions, 20000, [&] { sink = sink + static_cast<int>(decide(fast.pool_only(s))); });
    const nlohmann::json out{{"full_step_us", full},
                             {"decision_step_us", decision},
                             {"reference_step_us", reference},
                             {"speedup_full_vs_reference", reference / full},
                             {"repetitions", repetitions},
                             {"scene", "4 neighbours and 5 points of interest in view, a wall in view, 84x84"}};
    std::cout << out.dump(2) << '\n';
    return 0;
}

}  // namespace maf::cli
