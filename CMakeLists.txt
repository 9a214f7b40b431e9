# gdem: header-only 2D periodic DEM core; this file builds its tests, benchmarks and examples.
cmake_minimum_required(VERSION 3.25)
project(gdem VERSION 0.1.0 LANGUAGES CXX)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)

add_library(gdem INTERFACE)
add_library(gdem::gdem ALIAS gdem)
target_include_directories(gdem INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(gdem INTERFACE cxx_std_20)
target_link_libraries(gdem INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json)

# Everything below is for gdem's own development; consumers that add_subdirectory(gdem) get
# only the INTERFACE target above, with no flags forced on them.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_CXX_EXTENSIONS OFF)
  include(cmake/gdemWarnings.cmake)

  option(GDEM_BUILD_TESTS "Build gdem's test suite" ON)
  option(GDEM_BUILD_BENCH "Build gdem's benchmarks (needs libbenchmark-dev)" ON)
  option(GDEM_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
  # OpenMP for gdem's own executables (Simulation::set_threads, --threads); the header-only
  # target stays free of it: a consumer adds -fopenmp itself if it wants threads.
  option(GDEM_OPENMP "Build gdem's executables with OpenMP" ON)
  if(GDEM_OPENMP)
    find_package(OpenMP COMPONENTS CXX)
    if(OpenMP_CXX_FOUND)
      link_libraries(OpenMP::OpenMP_CXX)
    endif()
  endif()
  if(GDEM_NATIVE)
    add_compile_options(-march=native)
  endif()
  # Sanitizers for the tests and examples (scripts/test runs the suite with
  # GDEM_SANITIZE=address,undefined); any report fails the run.
  set(GDEM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
  if(GDEM_SANITIZE)
    add_compile_options(-fsanitize=${GDEM_SANITIZE} -fno-sanitize-recover=all
                        -fno-omit-frame-pointer)
    add_link_options(-fsanitize=${GDEM_SANITIZE})
  endif()
  # libFuzzer targets for the protocol parser and the state readers (clang only).
  option(GDEM_BUILD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
  if(GDEM_BUILD_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()

  add_subdirectory(examples)
  if(GDEM_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
  if(GDEM_BUILD_BENCH)
    add_subdirectory(bench)
  endif()
endif()

# Installation: headers, the exported gdem::gdem target and a package config, so that a
# downstream project writes find_package(gdem CONFIG REQUIRED) and links gdem::gdem.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS gdem EXPORT gdemTargets)
install(DIRECTORY include/gdem DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT gdemTargets NAMESPACE gdem:: DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/gdem)
configure_package_config_file(cmake/gdemConfig.cmake.in ${PROJECT_BINARY_DIR}/gdemConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/gdem)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/gdemConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/gdemConfig.cmake ${PROJECT_BINARY_DIR}/gdemConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/gdem)
