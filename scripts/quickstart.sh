#!/usr/bin/env bash
# README command one: set-up (Debian packages, configure, build), then the main job on the
# embedded default config: pretrain a database in simulation, evaluate it on held-out targets,
# track a moving ball, and write figures and a summary into out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCALFREE_BUILD_TESTS=OFF \
      -DCALFREE_BUILD_BENCHMARKS=OFF
cmake --build build -j"$(nproc)"
bash scripts/main-job.sh "$@"
