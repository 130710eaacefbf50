#!/usr/bin/env bash
# travexplorer-sim on a Slurm cluster: a job array whose task K runs shard K/N
# of the episode set, and a dependent job that merges the shards.
#
# Usually submitted by scripts/slurm/submit, which submits both stages. It can
# also be submitted directly; the first array task then submits the merge job
# itself (afterok on the whole array):
#
#   EPISODES=data/benchmark/objectnav-100/episodes.json.gz OUT=results/100 \
#     sbatch --array=0-9 --cpus-per-task=2 scripts/slurm/run-benchmark.sbatch
#
# Parameters (environment variables, exported to the job by sbatch):
#   OUT          result root (required): shards in $OUT/shards/<K>, the merged
#                run (summary.json, results.jsonl, ...) in $OUT itself
#   SIM          the travexplorer-sim binary (default: travexplorer-sim on PATH,
#                else <submit dir>/build/bin/travexplorer-sim)
#   EPISODES     episode file (default: the bundled data/benchmark/default)
#   SCENES_DIR   what scene ids are relative to (default: the runner's)
#   CONFIG       explorer YAML (default: built-in defaults)
#   METHOD       travexplorer | frontier2d-value | nearest-frontier | frontier3d
#   ABLATIONS    space-separated runner flags, e.g. "--no-penetration"
#   PERCEPTION   perfect | paper | harsh (default paper)
#   JOBS         worker threads per task (default: $SLURM_CPUS_PER_TASK, else 1)
#   SEED         run seed (default 1)
#   MAX_STEPS    step budget per episode (default 500)
#   LIMIT        at most LIMIT episodes per task (the runner's --limit: it
#                applies after the shard selection)
#   EXTRA_ARGS   anything else for `travexplorer-sim run`
#   STAGE        shard (default) | merge
#   MERGE_SHARDS number of shards the merge stage expects (all must be complete)
#   SUBMIT_MERGE 1 (default): the first array task submits the merge job;
#                scripts/slurm/submit sets 0 and submits it itself
#
# A requeued or restarted task resumes its shard (--resume): finished
# episodes are kept, the results do not depend on where a task stopped.
#
#SBATCH --job-name=travexplorer-bench
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%x-%A_%a.out
#SBATCH --open-mode=append
#SBATCH --requeue
set -euo pipefail

die() { echo "run-benchmark.sbatch: $*" >&2; exit 2; }

[[ -n "${OUT:-}" ]] || die "OUT: required (the result root)"
STAGE="${STAGE:-shard}"
if [[ -z "${SIM:-}" ]]; then
  if command -v travexplorer-sim >/dev/null 2>&1; then
    SIM="$(command -v travexplorer-sim)"
  else
    SIM="${SLURM_SUBMIT_DIR:-$PWD}/build/bin/travexplorer-sim"
  fi
fi
[[ -x "$SIM" ]] || die "SIM: $SIM is not an executable travexplorer-sim"

# Task K of an array of N runs shard K/N; outside an array, the whole set.
if [[ "$STAGE" == shard && -n "${SLURM_ARRAY_TASK_ID:-}" ]]; then
  SHARD_INDEX=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
  SHARD_COUNT="${SLURM_ARRAY_TASK_COUNT:-1}"
else
  SHARD_INDEX=0
  SHARD_COUNT=1
fi

case "$STAGE" in
  shard)
    if [[ -n "${SLURM_ARRAY_TASK_ID:-}" && "${SUBMIT_MERGE:-1}" == 1 && \
          "$SLURM_ARRAY_TASK_ID" == "${SLURM_ARRAY_TASK_MIN:-0}" && "${SLURM_RESTART_COUNT:-0}" == 0 ]]; then
      # Submitted directly: the first task queues the merge once ($0 is
      # Slurm's copy of this script; sbatch stores it again).
      merge_id=$(STAGE=merge MERGE_SHARDS="$SHARD_COUNT" SIM="$SIM" sbatch --parsable --export=ALL \
        --job-name="${SLURM_JOB_NAME:-travexplorer-bench}-merge" --cpus-per-task=1 \
        --dependency="afterok:${SLURM_ARRAY_JOB_ID}" --kill-on-invalid-dep=yes \
        --chdir="${SLURM_SUBMIT_DIR:-$PWD}" --output="slurm-%x-%j.out" "$0")
      echo "submitted the merge job $merge_id (after the array job ${SLURM_ARRAY_JOB_ID})"
    fi
    shard_dir="$OUT/shards/$SHARD_INDEX"
    mkdir -p "$shard_dir"
    args=(run --shard "$SHARD_INDEX/$SHARD_COUNT" --out "$shard_dir" --quiet
          --jobs "${JOBS:-${SLURM_CPUS_PER_TASK:-1}}"
          --method "${METHOD:-travexplorer}" --perception "${PERCEPTION:-paper}"
          --seed "${SEED:-1}" --max-steps "${MAX_STEPS:-500}")
    [[ -n "${EPISODES:-}" ]] && args+=(--episodes "$EPISODES")
    [[ -n "${SCENES_DIR:-}" ]] && args+=(--scenes-dir "$SCENES_DIR")
    [[ -n "${CONFIG:-}" ]] && args+=(--config "$CONFIG")
    [[ -n "${LIMIT:-}" ]] && args+=(--limit "$LIMIT")
    [[ -f "$shard_dir/run.json" ]] && args+=(--resume)
    # shellcheck disable=SC2206  # word splitting of the flag lists is wanted
    args+=(${ABLATIONS:-} ${EXTRA_ARGS:-})
    echo "task $SHARD_INDEX/$SHARD_COUNT on $(hostname): $SIM ${args[*]}"
    # Wall and CPU time of the task (docs/scaling.md: episodes per core-hour).
    TIMEFORMAT="task $SHARD_INDEX/$SHARD_COUNT done: wall %R s, cpu %U s user + %S s sys"
    time "$SIM" "${args[@]}"
    ;;
  merge)
    SHARD_COUNT="${MERGE_SHARDS:-}"
    [[ "$SHARD_COUNT" =~ ^[1-9][0-9]*$ ]] || die "MERGE_SHARDS: the number of shards to merge, >= 1 (got \"$SHARD_COUNT\")"
    dirs=()
    for ((k = 0; k < SHARD_COUNT; ++k)); do
      d="$OUT/shards/$k"
      [[ -f "$d/summary.json" ]] || die "$d/summary.json: missing (shard $k/$SHARD_COUNT did not finish)"
      grep -q '"complete": true' "$d/summary.json" || die "$d/summary.json: complete: false (shard $k/$SHARD_COUNT)"
      dirs+=("$d")
    done
    echo "merging $SHARD_COUNT shards into $OUT"
    "$SIM" merge "${dirs[@]}" --out "$OUT"
    grep -q '"complete": true' "$OUT/summary.json" || die "$OUT/summary.json: complete: false after the merge"
    ;;
  *) die "STAGE: unknown stage \"$STAGE\" (known: shard, merge)" ;;
esac
