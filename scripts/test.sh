#!/usr/bin/env bash
# README command two: set-up (Debian packages, configure, build), then the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# warnings are errors here (CALFREE_WERROR), where the project checks itself
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCALFREE_BUILD_TESTS=ON \
      -DCALFREE_BUILD_BENCHMARKS=ON -DCALFREE_WERROR=ON
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 600
