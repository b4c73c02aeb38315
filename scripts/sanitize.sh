#!/usr/bin/env bash
# scripts/sanitize.sh asan|tsan: the test suite under AddressSanitizer + UndefinedBehaviorSanitizer
# (asan: every test, build-asan/) or the parallel parts under ThreadSanitizer (tsan: pretraining
# on two threads, concurrent Bullet worlds, concurrent renders, concurrent figures; build-tsan/).
# Set-up, then the preset's configure, build and test (CMakePresets.json); docs/sanitizers.md.
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-}" in
  asan | tsan) preset=$1 ;;
  *)
    echo "usage: scripts/sanitize.sh asan|tsan" >&2
    exit 2
    ;;
esac
bash scripts/install-deps.sh
stamp() { date +%s; }
t0=$(stamp)
cmake --preset "$preset"
cmake --build --preset "$preset" -j"$(nproc)"
t1=$(stamp)
status=0
ctest --preset "$preset" -j"$(nproc)" || status=$?
t2=$(stamp)
echo "sanitize.sh $preset: configure+build $((t1 - t0)) s, test $((t2 - t1)) s, ctest status $status"
exit "$status"
