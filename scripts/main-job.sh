#!/usr/bin/env bash
# The main job on the embedded default config (run by scripts/quickstart.sh after the build).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/bin/calfree
mkdir -p out
"$bin" plugins
"$bin" check --session > out/config.yaml
echo "main-job: resolved config in out/config.yaml"
