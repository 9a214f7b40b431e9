# Google Benchmark micro-benchmarks (Debian's libbenchmark-dev).
find_package(benchmark REQUIRED)
# ns per contact for each law, per disc for each stepper, per disc for each neighbour rebuild.
add_executable(gdem-bench-micro contact_bench.cpp step_bench.cpp)
target_link_libraries(gdem-bench-micro PRIVATE gdem::gdem benchmark::benchmark)
gdem_warnings(gdem-bench-micro)

# Whole-run timing on a saved state (one JSON line).
add_executable(gdem-bench gdem_bench.cpp)
target_link_libraries(gdem-bench PRIVATE gdem::gdem)
gdem_warnings(gdem-bench)
