# Warning flags for gdem's own targets (tests, benchmarks, examples), never for consumers.
function(gdem_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror=return-type)
endfunction()
