// Perception speed: the scene of the issue (4 neighbours and 5 points of interest in view, walls in view).
#include <benchmark/benchmark.h>

#include <vector>

#include "swarm/field.hpp"

namespace {

using namespace maf::field;

struct fixture {
    std::vector<vec2> neighbours{{-2.2, 0.9}, {-1.9, 1.2}, {-2.4, 0.6}, {-2.0, 0.75}};
    std::vector<vec2> points{{-2.1, 1.0}, {-2.3, 0.8}, {-1.8, 0.7}, {-2.05, 1.1}, {-2.25, 0.95}};
    scene s{{-2.1, 0.9}, neighbours, points, limits{}};
};

void reference_step(benchmark::State& state) {
    fixture f;
    params p;
    for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): Google Benchmark's loop
        const auto field = reference_field(f.s, p);
        benchmark::DoNotOptimize(decide(pool<double>(field, p.size, p.pooling)));
    }
}
BENCHMARK(reference_step);

void full_step(benchmark::State& state) {
    fixture f;
    perception fast{params{}};
    std::vector<float> field(std::size_t{84} * 84);
    for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): Google Benchmark's loop
        benchmark::DoNotOptimize(decide(fast.field(f.s, field)));
        benchmark::ClobberMemory();
    }
}
BENCHMARK(full_step);

void decision_step(benchmark::State& state) {
    fixture f;
    perception fast{params{}};
    for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): Google Benchmark's loop
        benchmark::DoNotOptimize(decide(fast.pool_only(f.s)));
    }
}
BENCHMARK(decision_step);

}  // namespace

BENCHMARK_MAIN();
