#!/usr/bin/env bash
# Fuzzing (docs/fuzzing.md): installs clang and libFuzzer (install-deps.sh --fuzz), builds the
# three libFuzzer targets of fuzz/ with ASan + UBSan in build-fuzz/, and runs each for a bounded
# time on a temporary copy of its seed corpus (fuzz/corpus/<target>/, plus the kept crash inputs
# of fuzz/regressions/<target>/), so the committed corpus stays as it is.
#
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET]        default 60
#
# Environment:
#   FUZZ_TARGETS="serial_frame_fuzzer ..."  run only these
#   FUZZ_KEEP_CORPUS=1   merge the inputs that found new coverage into fuzz/corpus/<target>/
#   FUZZ_JOBS=N          build parallelism (default: nproc)
#   FUZZ_OPTIONS="..."   more libFuzzer flags, e.g. -only_ascii=1
# Prints one line per target (executions, coverage, result). Exits 1 when a target crashed,
# broke an invariant, hung (-timeout=5 s per input) or ran out of memory; the input that did it
# is in build-fuzz/findings/<target>/ and the fuzzer's output in build-fuzz/findings/<target>.log.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-60}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: $0 [SECONDS_PER_TARGET]   (a whole number of seconds, default 60)" >&2
  exit 2
fi
targets=(${FUZZ_TARGETS:-config_fuzzer serial_frame_fuzzer database_file_fuzzer})

bash scripts/install-deps.sh --fuzz
mkdir -p build-fuzz
echo "fuzz: configuring build-fuzz (clang, libFuzzer, ASan + UBSan)"
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCALFREE_BUILD_FUZZERS=ON \
      -DCALFREE_BUILD_TESTS=OFF -DCALFREE_BUILD_BENCHMARKS=OFF > build-fuzz/configure.log 2>&1 ||
  { cat build-fuzz/configure.log >&2; exit 1; }
echo "fuzz: building ${targets[*]}"
cmake --build build-fuzz -j"${FUZZ_JOBS:-$(nproc)}" --target "${targets[@]}"

work="$(mktemp -d "${TMPDIR:-/tmp}/calfree-fuzz-XXXXXX")"
trap 'rm -rf "$work"' EXIT
summary=()
failed=0
for t in "${targets[@]}"; do
  bin="build-fuzz/bin/$t"
  corpus="$work/$t"
  findings="build-fuzz/findings/$t"
  log="build-fuzz/findings/$t.log"
  rm -rf "$findings"
  mkdir -p "$corpus" "$findings"
  cp fuzz/corpus/"$t"/* "$corpus"/
  seeds=("$corpus")
  [ -d "fuzz/regressions/$t" ] && seeds+=("fuzz/regressions/$t")
  options=(-max_total_time="$seconds" -timeout=5 -rss_limit_mb=2048 -print_final_stats=1
           -artifact_prefix="$findings/")
  [ -f "fuzz/$t.dict" ] && options+=(-dict="fuzz/$t.dict")
  options+=(${FUZZ_OPTIONS:-})
  echo "fuzz: $t for ${seconds} s"
  rc=0
  "$bin" "${options[@]}" "${seeds[@]}" > "$log" 2>&1 || rc=$?

  execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)"
  cov="$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)"
  ft="$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)"
  units="$(grep -o 'corp: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)"
  artifact="$(ls "$findings" 2>/dev/null | head -1)"
  if [ "$rc" -eq 0 ] && [ -z "$artifact" ]; then
    result="ok"
  else
    failed=1
    what="$(grep -m1 -oE 'ERROR: (libFuzzer|AddressSanitizer|LeakSanitizer): [a-z-]+|runtime error: .*|invariant broken: .*|what\(\): .*' "$log" || true)"
    result="FOUND ${artifact:-nothing written} (${what:-exit $rc}); reproduce: $bin $findings/$artifact"
  fi
  summary+=("$(printf '%-22s %8s execs (%s/s)  cov %s  ft %s  corpus %s  %s' "$t" "${execs:-?}" \
    "${rate:-?}" "${cov:-?}" "${ft:-?}" "${units:-?}" "$result")")

  if [ "${FUZZ_KEEP_CORPUS:-0}" = 1 ] && [ "$result" = ok ]; then
    "$bin" -merge=1 "fuzz/corpus/$t" "$corpus" > "$findings.merge.log" 2>&1
    echo "fuzz: merged new coverage into fuzz/corpus/$t ($(ls "fuzz/corpus/$t" | wc -l) files)"
  fi
done

echo
echo "fuzz results (${seconds} s per target; logs in build-fuzz/findings/):"
printf '%s\n' "${summary[@]}"
exit "$failed"
