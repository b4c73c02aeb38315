#!/usr/bin/env bash
# Installs calfree into a temporary prefix, builds plugins/example against the installed SDK
# only, and loads and runs it through a config with the installed program. $2: "defs" when
# calfree_add_plugin links with -z defs in this build (cmake/CalfreePlugin.cmake says when not).
set -euo pipefail
build_dir=$1
zdefs=${2:-defs}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
cmake --install "$build_dir" --prefix "$prefix" >/dev/null
test -x "$prefix/bin/calfree"
test -f "$prefix/lib/cmake/calfree/calfreeConfig.cmake"
test -f "$prefix/lib/cmake/calfree/calfreeConfigVersion.cmake"
test -f "$prefix/include/calfree/robot.hpp"
cp -r "$prefix/share/calfree/example" "$work/example"
cmake -S "$work/example" -B "$work/example/build" -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build "$work/example/build" >/dev/null
test -f "$work/example/build/calfree-example_point.so"
export CALFREE_PLUGIN_PATH=$work/example/build
# read it whole first: grep -q stops reading at its match, and under pipefail the writer's
# SIGPIPE would fail the test whenever the list is longer than a pipe's buffer
plugins=$("$prefix/bin/calfree" plugins --json)
grep -q '"name": "example_point"' <<< "$plugins"
grep -q '"name": "mock"' <<< "$plugins"   # the installed plugins too
out=$("$prefix/bin/calfree" move --json -c "$work/example/example.yaml" --by 10,-20,30)
echo "$out"
echo "$out" | grep -q '"status": "reached"'
echo "$out" | tr -d ' \n' | grep -q '"tip_mm":\[460.0,-20.0,630.0\]'
# its validate hook (noise_mm below box_mm) runs under plain check, which makes no robot
if "$prefix/bin/calfree" check -c "$work/example/example.yaml" --set robot.box_mm=5 \
    --set robot.noise_mm=10 > /dev/null 2> "$work/check.log"; then
  echo "check accepted noise_mm above box_mm" >&2
  exit 1
fi
grep -q "robot.noise_mm: must be below box_mm \[plugin 'example_point'" "$work/check.log"
# the installed headers carry the handshake: the example's is the installed program's
grep -q "calfree_plugin_abi" <<< "$(nm -D --defined-only "$work/example/build/calfree-example_point.so")"
if [ "$zdefs" != defs ]; then
  echo "example plugin built against the installed SDK, loaded and moved (no -z defs here)"
  exit 0
fi
# calfree_add_plugin links with -z defs: a symbol the plugin uses but nobody defines is a link
# error that names it, not a load-time "undefined symbol" in every command
cp -r "$prefix/share/calfree/example" "$work/missing"
cat >> "$work/missing/point_robot.cpp" <<'CPP'
void calfree_example_defined_nowhere();
void calfree_example_calls_it() { calfree_example_defined_nowhere(); }
CPP
cmake -S "$work/missing" -B "$work/missing/build" -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
if cmake --build "$work/missing/build" > "$work/missing.log" 2>&1; then
  echo "a plugin with an undefined symbol linked" >&2
  exit 1
fi
grep -q "undefined reference to .calfree_example_defined_nowhere" "$work/missing.log" ||
  { cat "$work/missing.log" >&2; exit 1; }
echo "example plugin built against the installed SDK, loaded and moved; a missing symbol fails its link"
