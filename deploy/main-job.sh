#!/usr/bin/env bash
# The main job: the paper's robot-robot carrying of a 7 kg rigid bar (Sec. IV-A) in simulation,
# results written to disk. It runs the flat-ground version (rr-rigid-flat, 30 s simulated); the
# same pair on the paper's two-stage circuit is deploy/scenarios/rr-rigid.toml (170 s simulated).
#   deploy/main-job.sh [OUT_DIR]        (default: out/main)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/main}
deploy/install-mujoco.sh
cargo build --release --workspace --bins --locked
target/release/pacc run deploy/scenarios/rr-rigid-flat.toml --out "$out" --video
echo "results: $out/metrics.json, video $out/run.mp4, Foxglove recording $out/run.mcap, time series $out/robot-*-telemetry.csv, $out/robot-*-ground-truth.csv, $out/payload.csv, logs in $out/logs/"
