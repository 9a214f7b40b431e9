# Google Benchmark micro-benchmarks (Debian's libbenchmark-dev).
find_package(benchmark REQUIRED)
add_executable(gdem-bench-contact contact_bench.cpp)
target_link_libraries(gdem-bench-contact PRIVATE gdem::gdem benchmark::benchmark)
gdem_warnings(gdem-bench-contact)

# Whole-run timing on a saved state (one JSON line).
add_executable(gdem-bench gdem_bench.cpp)
target_link_libraries(gdem-bench PRIVATE gdem::gdem)
gdem_warnings(gdem-bench)
