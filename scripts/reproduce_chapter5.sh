#!/usr/bin/env bash
# The chapter-5 grid of docs/reproduction.md, resumable: run it again after any interruption.
#
# Each sweep writes straight into results/: finished runs (done.json) are skipped, interrupted
# ones resume from their checkpoint. `collect` in place then adds the reduced replay counters
# (sampling.csv, sorted_counts.csv) to every finished run, and .gitignore keeps checkpoints,
# models and raw counters out of git, so `git add results` commits only what the report reads.
# `report` regenerates the figures and tables that docs/reproduction.md shows.
#
# Usage: bash scripts/reproduce_chapter5.sh [PHASE ...]
#   PHASE: minigrid (simple-crossing, lava-easy), lava-hard, minatar, ablation, report;
#          default: all of them, in that order. WORKERS (default 2) runs at a time.
set -euo pipefail
cd "$(dirname "$0")/.."
WORKERS="${WORKERS:-2}"
BUFFERS=uer,per,ter,usr,usar
LAVA_HARD_STEPS=500000  # from the lava-hard pilots (docs/reproduction.md#lava-hard-pilots-and-horizon)

# One sweep over the three seeds: it runs seed-major (every (env, buffer) gets its first seed
# before any gets its second, so a grid stopped half-way still covers every cell) and keeps
# every worker busy from one seed to the next.
sweep() {
  replaycore sweep --buffers "$BUFFERS" --seeds 0,1,2 --protocol cpu --workers "$WORKERS" "$@"
}

phase_minigrid() {
  # The learning floor (UER on simple-crossing) first, then the rest of the two 300k envs.
  BUFFERS=uer sweep --envs simple-crossing --out results/minigrid
  sweep --envs lava-easy,simple-crossing --out results/minigrid
  replaycore collect results/minigrid --out results/minigrid
}

phase_lava_hard() {
  replaycore sweep --envs lava-hard --buffers uer,usr --seeds 0, --protocol cpu --workers "$WORKERS" \
      --steps "$LAVA_HARD_STEPS" --out results/minigrid   # the pilots first
  sweep --envs lava-hard --steps "$LAVA_HARD_STEPS" --out results/minigrid
  replaycore collect results/minigrid --out results/minigrid
}

phase_minatar() {
  # Three games with every seed first, so a grid stopped part-way has three complete games;
  # then the other two.
  sweep --envs breakout,asterix,space-invaders --out results/minatar
  sweep --envs freeway,seaquest --out results/minatar
  replaycore collect results/minatar --out results/minatar
}

phase_ablation() {
  # The TER code's time-out semantics on lava-hard (one seed of UER and USR).
  replaycore sweep --envs lava-hard --buffers uer,usr --seeds 1, --protocol cpu --workers "$WORKERS" \
      --steps "$LAVA_HARD_STEPS" --set timeout_is_terminal=true --out results/ablations/timeout-terminal
  replaycore collect results/ablations/timeout-terminal --out results/ablations/timeout-terminal
  # PER as the TER code configures pfrl's PrioritizedReplayBuffer (eps 0.01, |TD error| clipped
  # at 1, weights over the batch's largest), three seeds, on the three MinAtar games, then lava-hard.
  local per_ter_code=(--set 'buffer_options={"per":{"eps":0.01}}' --set priority_error_max=1
                      --set weight_normalization=batch --out results/ablations/per-ter-code)
  BUFFERS=per sweep --envs breakout,asterix,space-invaders "${per_ter_code[@]}"
  BUFFERS=per sweep --envs lava-hard --steps "$LAVA_HARD_STEPS" "${per_ter_code[@]}"
  replaycore collect results/ablations/per-ter-code --out results/ablations/per-ter-code
}

# The MinAtar games the grid completes first; claim 3's verdict comes from these.
MINATAR_FIRST=breakout,asterix,space-invaders

phase_report() {
  replaycore report results/minigrid --out docs/figures/reproduction/minigrid
  replaycore report results/minatar --envs "$MINATAR_FIRST" --out docs/figures/reproduction/minatar
  replaycore report results/minatar --envs freeway,seaquest --out docs/figures/reproduction/minatar-freeway-seaquest
  # Claim 3 again with the TER code's PER: the grid's other four buffers beside the ablation's
  # PER runs, in a scratch tree, because a report reads one tree. Runs not there yet show as missing.
  local merged game
  merged=$(mktemp -d)
  for game in ${MINATAR_FIRST//,/ }; do
    mkdir -p "$merged/$game"
    for source in results/minatar/$game/{uer,ter,usr,usar} results/ablations/per-ter-code/$game/per; do
      if [ -d "$source" ]; then cp -r "$source" "$merged/$game/"; fi
    done
  done
  replaycore report "$merged" --envs "$MINATAR_FIRST" --out docs/figures/reproduction/minatar-per-ter-code
  rm -rf "$merged"
  # The ablation's runs beside the grid's runs of the same buffers and seed.
  replaycore plot results/minigrid/lava-hard/uer/seed_1 results/minigrid/lava-hard/usr/seed_1 \
      results/ablations/timeout-terminal --threshold 300 --out docs/figures/reproduction/timeout-terminal
  replaycore plot results/minatar/{breakout,asterix,space-invaders}/per results/minigrid/lava-hard/per \
      results/ablations/per-ter-code --out docs/figures/reproduction/per-ter-code
}

phases=("$@")
[ ${#phases[@]} -eq 0 ] && phases=(minigrid lava-hard minatar ablation report)
for phase in "${phases[@]}"; do
  case "$phase" in
    minigrid) phase_minigrid ;;
    lava-hard) phase_lava_hard ;;
    minatar) phase_minatar ;;
    ablation) phase_ablation ;;
    report) phase_report ;;
    *) echo "unknown phase '$phase'; expected minigrid, lava-hard, minatar, ablation or report" >&2; exit 2 ;;
  esac
done
