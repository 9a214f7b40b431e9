# libFuzzer targets: bytes in, every outcome either accepted or refused with an InputError
# (an uncaught exception, a crash or a sanitizer report is a finding). scripts/fuzz runs them.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "GDEM_BUILD_FUZZ needs clang (CXX=clang++)")
endif()
foreach(target protocol_fuzz state_fuzz)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE gdem::gdem)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined -g -O1)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
