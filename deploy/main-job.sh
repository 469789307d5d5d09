#!/usr/bin/env bash
# The main job: the paper's experiment in simulation, results written to disk.
# Until the carrying experiments land (issue 3/4) this is the two-robot stand scenario.
#   deploy/main-job.sh [OUT_DIR]        (default: out/main)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/main}
deploy/install-mujoco.sh
cargo build --release --workspace --bins --locked
target/release/pacc run deploy/scenarios/stand.toml --out "$out"
echo "results: $out/metrics.json, logs in $out/logs/"
