#!/usr/bin/env bash
# Installs calfree into a temporary prefix and, against the installed SDK only:
#  - the headers: the installed ones are exactly the SDK's (plugins/include), and each compiles
#    alone with only them and Eigen on the include path (sdk_headers/);
#  - plugins/example: builds, loads and moves, its validate hook runs under plain check; with a
#    symbol defined nowhere it fails to link ($3: "defs" when calfree_add_plugin links with -z
#    defs in this build, cmake/CalfreePlugin.cmake says when not);
#  - plugins/example_scene: builds, loads and pretrains on its scene through projected cameras,
#    and a few episodes through rendered ones;
#  - plugins/example_learner: builds, pretrains on the mock arm and projected cameras, and eval
#    rates the database with it;
#  - all three pass their own conformance test (calfree_add_conformance_test, run by ctest).
set -euo pipefail
build_dir=$1
source_dir=$2
zdefs=${3:-defs}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# runs a command quietly; prints its output when it fails
quiet() { "$@" > "$work/quiet.log" 2>&1 || { cat "$work/quiet.log" >&2; return 1; }; }
prefix=$work/prefix
quiet cmake --install "$build_dir" --prefix "$prefix"
test -x "$prefix/bin/calfree"
test -f "$prefix/lib/cmake/calfree/calfreeConfig.cmake"
test -f "$prefix/lib/cmake/calfree/calfreeConfigVersion.cmake"
test -f "$prefix/share/calfree/plugin-guide.md"

# the SDK stands on its own (a calfree/ folder on the compiler's own path would hide a gap)
for dir in /usr/include /usr/local/include; do
  if [ -e "$dir/calfree" ]; then
    echo "$dir/calfree exists: the SDK headers cannot be tested alone" >&2
    exit 1
  fi
done
# (plus version.hpp, which the build makes from version.hpp.in)
diff -r -x version.hpp.in -x version.hpp "$source_dir/plugins/include/calfree" \
  "$prefix/include/calfree"
test -f "$prefix/include/calfree/version.hpp"
quiet cmake -S "$source_dir/tests/plugins/sdk_headers" -B "$work/headers" \
  -DCALFREE_INCLUDE="$prefix/include"
quiet cmake --build "$work/headers" -j2

# builds the example `name` copied from the prefix into $work/$2 (default: the name)
build_example() {
  cp -r "$prefix/share/calfree/$1" "$work/${2:-$1}"
  quiet cmake -S "$work/${2:-$1}" -B "$work/${2:-$1}/build" -DCMAKE_PREFIX_PATH="$prefix"
  quiet cmake --build "$work/${2:-$1}/build"
}
build_example example
build_example example_scene
build_example example_learner
test -f "$work/example/build/calfree-example_point.so"
test -f "$work/example_scene/build/calfree-example_scene.so"
test -f "$work/example_learner/build/calfree-example_greedy.so"
# each example's CMakeLists holds it to the robot contract (calfree_add_conformance_test): the
# installed calfree runs `conformance` on the file just built, which is on no plugin path
for example in example example_scene example_learner; do
  out=$(ctest --test-dir "$work/$example/build" --output-on-failure 2>&1) ||
    { echo "$out" >&2; exit 1; }
  grep -q "100% tests passed, 0 tests failed out of 1" <<< "$out" || { echo "$out" >&2; exit 1; }
done
export CALFREE_PLUGIN_PATH=$work/example/build:$work/example_scene/build:$work/example_learner/build
# read it whole first: grep -q stops reading at its match, and under pipefail the writer's
# SIGPIPE would fail the test whenever the list is longer than a pipe's buffer
plugins=$("$prefix/bin/calfree" plugins --json)
grep -q '"name": "example_point"' <<< "$plugins"
grep -q '"name": "example_scene"' <<< "$plugins"
grep -q '"name": "example_greedy"' <<< "$plugins"
grep -q '"name": "mock"' <<< "$plugins"   # the installed plugins too

out=$("$prefix/bin/calfree" move --json -c "$work/example/example.yaml" --by 10,-20,30)
echo "$out"
grep -q '"status": "reached"' <<< "$out"
tr -d ' \n' <<< "$out" | grep -q '"tip_mm":\[460.0,-20.0,630.0\]'
# its validate hook (noise_mm below box_mm) runs under plain check, which makes no robot
if "$prefix/bin/calfree" check -c "$work/example/example.yaml" --set robot.box_mm=5 \
    --set robot.noise_mm=10 > /dev/null 2> "$work/check.log"; then
  echo "check accepted noise_mm above box_mm" >&2
  exit 1
fi
grep -q "robot.noise_mm: must be below box_mm \[plugin 'example_point'" "$work/check.log"
# the installed headers carry the handshake: the example's is the installed program's
grep -q "calfree_plugin_abi" <<< "$(nm -D --defined-only "$work/example/build/calfree-example_point.so")"

# the scene example's own config: its rig sees the tip and the targets box, pretraining learns
# (field NAME JSON: the integer value of a top-level key of a `--json` print)
field() { sed -n "s/^  \"$1\": \([0-9]*\),\{0,1\}$/\1/p" <<< "$2"; }
cd "$work"
scene=$work/example_scene/example_scene.yaml
out=$("$prefix/bin/calfree" pretrain -c "$scene" -n 20 --db "$work/scene.db" --no-report --json)
echo "$out"
[ "$(field episodes "$out")" = 20 ]
[ "$(field failed "$out")" = 0 ]
[ "$(field converged "$out")" -ge 15 ]
[ "$(field cells "$out")" -gt 0 ]
out=$("$prefix/bin/calfree" pretrain -c "$scene" -n 4 --db "$work/rendered.db" --no-report --json \
  --set vision.plugin=rendered)
echo "$out"
[ "$(field episodes "$out")" = 4 ]
[ "$(field failed "$out")" = 0 ]
[ "$(field converged "$out")" -ge 3 ]

# the learner example pretrains on the built-in mock arm and projected cameras, and eval rates
# the database with it (its DatabaseReacher)
greedy=$work/example_learner/example_learner.yaml
out=$("$prefix/bin/calfree" pretrain -c "$greedy" -n 60 --db "$work/greedy.db" --no-report --json)
echo "$out"
[ "$(field episodes "$out")" = 60 ]
[ "$(field failed "$out")" = 0 ]
[ "$(field converged "$out")" -ge 30 ]
[ "$(field cells "$out")" -gt 0 ]
"$prefix/bin/calfree" eval -c "$greedy" -n 10 --db "$work/greedy.db" --json > "$work/greedy_eval.json"
grep -q '"hit_rate"' "$work/greedy_eval.json"

if [ "$zdefs" != defs ]; then
  echo "SDK headers stand alone; the three examples built against the installed SDK (no -z defs here)"
  exit 0
fi
# calfree_add_plugin links with -z defs: a symbol the plugin uses but nobody defines is a link
# error that names it, not a load-time "undefined symbol" in every command
cp -r "$prefix/share/calfree/example" "$work/missing"
cat >> "$work/missing/point_robot.cpp" <<'CPP'
void calfree_example_defined_nowhere();
void calfree_example_calls_it() { calfree_example_defined_nowhere(); }
CPP
quiet cmake -S "$work/missing" -B "$work/missing/build" -DCMAKE_PREFIX_PATH="$prefix"
if cmake --build "$work/missing/build" > "$work/missing.log" 2>&1; then
  echo "a plugin with an undefined symbol linked" >&2
  exit 1
fi
grep -q "undefined reference to .calfree_example_defined_nowhere" "$work/missing.log" ||
  { cat "$work/missing.log" >&2; exit 1; }
echo "SDK headers stand alone; the three examples built against the installed SDK and conform:" \
  "example_point moved, example_scene pretrained (projected and rendered); a missing symbol" \
  "fails its link"
