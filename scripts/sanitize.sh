#!/usr/bin/env bash
# Builds the whole suite with AddressSanitizer and UBSan (Debug, -O1) into
# build-sanitize/ and runs it: any memory error, leak or undefined behaviour
# in the tests or in the server and client processes they start fails it.
# Run it before submitting; CI runs it after scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build-sanitize -G Ninja -DCMAKE_BUILD_TYPE=Debug -DDTRACER_SANITIZE=ON >/dev/null
cmake --build build-sanitize -j "$(nproc)"
# Leaks are checked in our code; Mesa's llvmpipe (the GUI tests' OpenGL under
# Xvfb) and fontconfig keep allocations for the life of the process.
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
export ASAN_OPTIONS="abort_on_error=1:detect_stack_use_after_return=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir build-sanitize --output-on-failure -j "$(nproc)" --timeout 900
