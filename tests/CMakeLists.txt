# gdem's test suite: Boost.Test executables run by CTest.
find_package(Boost 1.74 REQUIRED COMPONENTS unit_test_framework)

function(gdem_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE gdem::gdem Boost::unit_test_framework)
  target_compile_definitions(${name} PRIVATE BOOST_TEST_DYN_LINK)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gdem_warnings(${name})
  add_test(NAME ${name} COMMAND ${name} --log_level=message)
endfunction()

# Unit tests: one file per policy family.
gdem_test(contact_law_test contact_law_test.cpp)
gdem_test(cell_test cell_test.cpp)
gdem_test(search_test search_test.cpp)
gdem_test(measure_test measure_test.cpp)
gdem_test(traits_test traits_test.cpp)
gdem_test(protocol_test protocol_test.cpp)
gdem_test(checkpoint_test checkpoint_test.cpp)
gdem_test(io_test io_test.cpp)
# The contact kernel's vector lanes against one contact at a time, for the baseline
# instruction set and for this machine's (-march=native: AVX-512 lanes where it has them).
gdem_test(kernel_test kernel_test.cpp)
gdem_test(kernel_test_native kernel_test.cpp)
target_compile_options(kernel_test_native PRIVATE -march=native)
# Numerical accuracy and physics tests, apart from the unit tests.
gdem_test(collision_test accuracy/collision_test.cpp)
gdem_test(convergence_test accuracy/convergence_test.cpp)
gdem_test(stability_test accuracy/stability_test.cpp)
gdem_test(extremes_test accuracy/extremes_test.cpp)
gdem_test(compression_test accuracy/compression_test.cpp)
set_tests_properties(compression_test PROPERTIES LABELS slow)  # 90 s; 10x that sanitized
# Tests with OpenMP teams share the cores with other tests (ctest -j): waiting threads sleep
# rather than spin, or an oversubscribed team crawls.
set_tests_properties(checkpoint_test protocol_test PROPERTIES ENVIRONMENT OMP_WAIT_POLICY=passive)

# Every public header compiles on its own: one translation unit per header.
file(GLOB_RECURSE gdem_headers RELATIVE ${PROJECT_SOURCE_DIR}/include
     CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/gdem/*.hpp)
set(header_units)
foreach(h IN LISTS gdem_headers)
  string(MAKE_C_IDENTIFIER ${h} id)
  set(unit ${CMAKE_CURRENT_BINARY_DIR}/headers/${id}.cpp)
  file(CONFIGURE OUTPUT ${unit} CONTENT "#include \"${h}\"\n#include \"${h}\"\n")
  list(APPEND header_units ${unit})
endforeach()
# A compile-only check: left out of sanitized builds, where it would only cost build time.
if(NOT GDEM_SANITIZE)
  add_library(gdem_headers_alone OBJECT ${header_units})
  target_link_libraries(gdem_headers_alone PRIVATE gdem::gdem)
  gdem_warnings(gdem_headers_alone)
  add_test(NAME headers_compile_alone
           COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target gdem_headers_alone)
endif()

# The study's qualitative laws on quick samples (a few minutes on two cores).
add_test(NAME study_quick_subset
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/study/run_subset.sh $<TARGET_FILE:gdem-run>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/study-out)
set_tests_properties(study_quick_subset PROPERTIES TIMEOUT 3000 LABELS study)

# Checkpoints: SIGKILL at random points, --resume, results bit-identical; SIGTERM stops cleanly.
# Under sanitizers gdem-run is 10-40x slower: fewer kill points there.
if(GDEM_SANITIZE)
  set(gdem_kills 3)
else()
  set(gdem_kills 12)
endif()
add_test(NAME cli_kill_resume
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/kill_resume.py $<TARGET_FILE:gdem-run>
                 ${CMAKE_CURRENT_BINARY_DIR}/kill-work --kills ${gdem_kills})
set_tests_properties(cli_kill_resume PROPERTIES TIMEOUT 900)

# The speed-accuracy sweep's miniature (bench/trade --smoke): its files and its physics.
add_test(NAME bench_trade_smoke
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/trade_smoke.py ${PROJECT_SOURCE_DIR}
                 $<TARGET_FILE:gdem-run> ${CMAKE_CURRENT_BINARY_DIR}/trade-smoke)
set_tests_properties(bench_trade_smoke PROPERTIES TIMEOUT 900 LABELS slow)  # 1 min; 20x sanitized

# The study as a Slurm campaign (written, not submitted: no Slurm here).
add_test(NAME study_slurm_campaign
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/slurm_campaign.py $<TARGET_FILE:gdem-run>
                 ${CMAKE_CURRENT_BINARY_DIR}/slurm-work)

# gdem-run's handling of bad input: exit status 2, the JSON path and value, nothing written.
add_test(NAME cli_bad_input
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_input.sh $<TARGET_FILE:gdem-run>
                 ${CMAKE_CURRENT_BINARY_DIR}/cli-work)

# The CMake package: install, find_package from a consumer with its own contact law, and
# add_subdirectory.
add_test(NAME cmake_package_consumer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/consumer-work)
set_tests_properties(cmake_package_consumer PROPERTIES TIMEOUT 600)
