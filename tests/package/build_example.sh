#!/usr/bin/env bash
# The installed package as an outside project sees it: install this build into a fresh prefix,
# configure and build examples/EXAMPLE against that prefix alone, run the example's own tests.
# usage: build_example.sh BUILD_DIR SOURCE_DIR EXAMPLE WORK_DIR
set -euo pipefail
build=$1 src=$2 example=$3 work=$4
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$src/examples/$example" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/build" -j2
ctest --test-dir "$work/build" --output-on-failure
