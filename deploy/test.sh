#!/usr/bin/env bash
# The whole test suite: installs MuJoCo if missing, builds every binary once (release), then runs
# every unit and multi-process integration test of the workspace. Every test binary runs even when
# one fails (--no-fail-fast), so one failure never hides another; the exit code is still non-zero.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-mujoco.sh
cargo build --release --workspace --bins --locked
cargo test --release --workspace --locked --no-fail-fast "$@"
