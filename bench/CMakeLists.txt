find_package(benchmark REQUIRED)
add_executable(perception_bench perception_bench.cpp)
target_link_libraries(perception_bench PRIVATE maf::swarm benchmark::benchmark maf_warnings maf_sanitizers)
# Every benchmark program, for builds that name their targets (scripts/test).
add_custom_target(benchmarks DEPENDS perception_bench)
