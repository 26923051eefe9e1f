find_package(benchmark REQUIRED)
add_executable(perception_bench perception_bench.cpp)
target_link_libraries(perception_bench PRIVATE maf::swarm benchmark::benchmark maf_warnings maf_sanitizers)
