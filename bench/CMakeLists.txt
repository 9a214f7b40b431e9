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

if(GDEM_BUILD_TESTS)
  # A time step past the stepper's bound is refused before anything runs (parse only: the
  # state is never read).
  add_test(NAME bench_refuses_an_unstable_dt
           COMMAND gdem-bench --state never-read.json --dt-factor 5)
  set_tests_properties(bench_refuses_an_unstable_dt PROPERTIES PASS_REGULAR_EXPRESSION
                       "dt-factor 5 is past velocity_verlet's stability bound 0.273")
  # ab_inprocess.py's control on a small sheared state (it compiles its own binary, ~25 s).
  add_test(NAME bench_ab_inprocess_smoke
           COMMAND python3 ${PROJECT_SOURCE_DIR}/tests/cli/ab_inprocess_smoke.py
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/ab-inprocess-smoke)
  set_tests_properties(bench_ab_inprocess_smoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
