#!/usr/bin/env bash
# Builds the whole suite with AddressSanitizer and UBSan (Debug, -O1) into
# build-sanitize/ and runs it: any memory error, leak or undefined behaviour
# in the tests or in the server and client processes they start fails it.
# Not part of CI (a clean sanitized build and run take about 20 minutes on 2
# cores, on top of the suite): run it before submitting.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build-sanitize -G Ninja -DCMAKE_BUILD_TYPE=Debug -DDTRACER_SANITIZE=ON >/dev/null
cmake --build build-sanitize -j "$(nproc)"
# Leaks are checked everywhere but in the windowed runs: Mesa's DRI driver
# (the GUI tests' OpenGL under Xvfb) is unloaded before the process exits,
# so LeakSanitizer can neither name nor suppress what it keeps. Memory
# errors and undefined behaviour are checked there too.
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
asan="abort_on_error=1:detect_stack_use_after_return=0"
ASAN_OPTIONS=$asan ctest --test-dir build-sanitize --output-on-failure -j "$(nproc)" \
  --timeout 900 -E '^GuiWindow[.]'
ASAN_OPTIONS=$asan:detect_leaks=0 ctest --test-dir build-sanitize --output-on-failure \
  -j "$(nproc)" --timeout 900 -R '^GuiWindow[.]'

