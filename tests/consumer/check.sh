#!/usr/bin/env bash
# Installs gdem into a scratch prefix, builds tests/consumer against it (find_package) and
# through add_subdirectory, and runs the consumer's own law in both.  check.sh SRC WORK
set -euo pipefail
src=$1 work=$2
rm -rf "$work" && mkdir -p "$work"
cmake -S "$src" -B "$work/gdem" -DGDEM_BUILD_TESTS=OFF -DGDEM_BUILD_BENCH=OFF >/dev/null
cmake --install "$work/gdem" --prefix "$work/prefix" >/dev/null
test -f "$work/prefix/share/cmake/gdem/gdemConfig.cmake"
test -f "$work/prefix/share/cmake/gdem/gdemConfigVersion.cmake"
test -f "$work/prefix/include/gdem/simulation.hpp"
cmake -S "$src/tests/consumer" -B "$work/installed" -DCMAKE_PREFIX_PATH="$work/prefix" \
      -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/installed" >/dev/null
"$work/installed/cohesive"
cmake -S "$src/tests/consumer" -B "$work/subdir" -DGDEM_SOURCE_DIR="$src" \
      -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/subdir" --target cohesive >/dev/null
"$work/subdir/cohesive"
