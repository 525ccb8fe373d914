# Google Benchmark of the limiter and its parts (scripts/bench.sh writes docs/benchmarks.md).
find_package(benchmark REQUIRED)
add_executable(kiwi_core_bench core_bench.cpp)
target_link_libraries(kiwi_core_bench kiwi_core kiwi_robot_yaml benchmark::benchmark)
target_compile_definitions(kiwi_core_bench PRIVATE KIWI_ETHON_YAML="${PROJECT_SOURCE_DIR}/config/ethon.yaml")
