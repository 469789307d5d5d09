#!/bin/bash
# A campaign as a Slurm array job: one array task per shard, then one merge.
#
#   jid=$(sbatch --parsable --array=0-9 deploy/campaigns/slurm-array.sbatch deploy/campaigns/rr-rigid.toml)
#   sbatch --dependency=afterany:$jid deploy/campaigns/slurm-array.sbatch --merge
#
# Each array task runs `pacc campaign --shard I/N` (I = task id + 1, N = the array's size) into
# its own folder on the shared file system. Every run draws from (campaign seed, run index)
# alone, so a shard draws what the whole campaign would, on any node, in any order, and a task
# that is re-run draws the same again. Each shard is independent: every run starts its own
# sim-server, agents and leader on the node's loopback network, so no Zenoh traffic crosses
# nodes and no router is needed.
#
# The merge (afterany: a failed shard still leaves what it measured) reads every shard's
# campaign.json, refuses shards of another campaign and runs found twice, and writes
# shared/dir/merged/{campaign.json,campaign.md,falls.png} referring to the shards' run folders;
# it lists the runs missing and exits 1 if there are any.
#
#SBATCH --job-name=pacc-campaign
#SBATCH --cpus-per-task=2          # one run at a time (--jobs 1) keeps about 2 cores busy
#SBATCH --time=02:00:00            # per shard: its runs one after the other (a circuit run simulates 170-230 s)
#SBATCH --output=slurm-%A_%a.log
set -euo pipefail

PACC=${PACC:-target/release/pacc}   # built once: cargo build --release --workspace --bins
OUT=shared/dir                      # a folder every node sees

if [[ "${1:-}" == "--merge" ]]; then
  "$PACC" campaign-merge --out "$OUT/merged" "$OUT"/shard-*
  exit
fi

CAMPAIGN=${1:-deploy/campaigns/rr-rigid.toml}
"$PACC" campaign "$CAMPAIGN" \
  --shard $((SLURM_ARRAY_TASK_ID+1))/$SLURM_ARRAY_TASK_COUNT \
  --out "$OUT/shard-$SLURM_ARRAY_TASK_ID" \
  --jobs 1
