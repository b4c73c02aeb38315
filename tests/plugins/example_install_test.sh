#!/usr/bin/env bash
# Installs calfree into a temporary prefix, builds plugins/example against the installed SDK
# only, and loads and runs it through a config with the installed program.
set -euo pipefail
build_dir=$1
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
"$prefix/bin/calfree" plugins --json | grep -q '"name": "example_point"'
"$prefix/bin/calfree" plugins --json | grep -q '"name": "mock"'   # the installed plugins too
out=$("$prefix/bin/calfree" move --json -c "$work/example/example.yaml" --by 10,-20,30)
echo "$out"
echo "$out" | grep -q '"status": "reached"'
echo "$out" | tr -d ' \n' | grep -q '"tip_mm":\[460.0,-20.0,630.0\]'
echo "example plugin built against the installed SDK, loaded and moved"
