#!/usr/bin/env bash
# One shard of a campaign per Slurm array task; merge afterwards with a dependent job.
#
#   jid=$(sbatch --parsable --array=1-64 --cpus-per-task=8 scripts/campaign_slurm.sh CAMPAIGN.yaml OUT [options...])
#   sbatch --dependency=afterany:$jid --wrap "imavm_campaign merge OUT/shard_* --out OUT/merged"
#
# Task K of an array of N runs the worlds I with I mod N == K - 1 on --cpus-per-task processes and
# writes OUT/shard_K/. Results do not depend on N or on the CPUs per task, so the merged
# results.csv is the one a single machine would write. imavm must be installed on every node
# (imavm_campaign on PATH, or IMAVM_CAMPAIGN) and OUT must be on a shared file system.
#SBATCH --job-name=imavm_campaign
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
campaign=$1 out=$2
shift 2
bin=${IMAVM_CAMPAIGN:-imavm_campaign}
k=${SLURM_ARRAY_TASK_ID:?run with sbatch --array=1-N}
n=${SLURM_ARRAY_TASK_COUNT:?run with sbatch --array=1-N}
exec "$bin" "$campaign" --shard "$k/$n" --out "$out/shard_$k" -j "${SLURM_CPUS_PER_TASK:-1}" -q --worst 0 "$@"
