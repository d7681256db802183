#!/usr/bin/env bash
# The chapter-5 grid of docs/reproduction.md, resumable: run it again after any interruption.
#
# Each sweep writes straight into results/: finished runs (done.json) are skipped, interrupted
# ones resume from their checkpoint. `collect` in place then adds the reduced replay counters
# (sampling.csv, sorted_counts.csv) to every finished run, and .gitignore keeps checkpoints,
# models and raw counters out of git, so `git add results` commits only what the report reads.
# `report` regenerates the report trees, each whole under results/reports/NAME/, then copies
# the files docs/reproduction.md links into docs/figures/reproduction/NAME/ (docs_figures.py).
#
# Usage: bash scripts/reproduce_chapter5.sh [PHASE ...]
#   PHASE: minigrid (simple-crossing, lava-easy), lava-hard, minatar, ablation, timeout-terminal,
#          report; default: all of them, in that order. WORKERS (default 2) runs at a time.
set -euo pipefail
cd "$(dirname "$0")/.."
WORKERS="${WORKERS:-2}"
BUFFERS=uer,per,ter,usr,usar  # chapter 5's chosen grid, not every sampler (PSR is chapter 6's)
LAVA_HARD_STEPS=500000  # from the lava-hard pilots (docs/reproduction.md#lava-hard-pilots-and-horizon)
MINIGRID_ENVS=simple-crossing,lava-easy,lava-hard
MINATAR_GAMES=freeway,breakout,asterix,space-invaders,seaquest

# One sweep: seed-major (every (env, buffer) gets its first seed before any gets its second, so
# a grid stopped half-way still covers every cell), every worker busy from one seed to the next.
sweep() {
  replaycore sweep --buffers "$BUFFERS" --seeds 0,1,2 --protocol "${PROTOCOL:-cpu}" --workers "$WORKERS" "$@"
}

phase_minigrid() {
  # The learning floor (UER on simple-crossing) first, then the rest of the two 300k envs.
  BUFFERS=uer sweep --envs simple-crossing --out results/minigrid
  sweep --envs lava-easy,simple-crossing --out results/minigrid
  replaycore collect results/minigrid --out results/minigrid
}

phase_lava_hard() {
  # The pilots first, then five seeds: claim 1, the thesis's central result, is decided here.
  replaycore sweep --envs lava-hard --buffers uer,usr --seeds 0, --protocol cpu --workers "$WORKERS" \
      --steps "$LAVA_HARD_STEPS" --out results/minigrid
  sweep --envs lava-hard --seeds 0,1,2,3,4 --steps "$LAVA_HARD_STEPS" --out results/minigrid
  replaycore collect results/minigrid --out results/minigrid
}

phase_minatar() {
  # Three games with every seed first (claim 3 was first decided on them), then the other two.
  sweep --envs breakout,asterix,space-invaders --out results/minatar
  sweep --envs freeway,seaquest --out results/minatar
  replaycore collect results/minatar --out results/minatar
}

phase_ablation() {
  # The TER code's time-out semantics on lava-hard (one seed of UER and USR).
  replaycore sweep --envs lava-hard --buffers uer,usr --seeds 1, --protocol cpu --workers "$WORKERS" \
      --steps "$LAVA_HARD_STEPS" --set timeout_is_terminal=true --out results/ablations/timeout-terminal
  replaycore collect results/ablations/timeout-terminal --out results/ablations/timeout-terminal
  # PER (and TER's PER half) as Schaul et al. configure it: eps 1e-6, no clipping, weights over
  # the largest any live transition could get (the protocol cpu-schaul).
  BUFFERS=per,ter PROTOCOL=cpu-schaul sweep --envs simple-crossing,lava-easy --out results/ablations/per-schaul
  BUFFERS=per,ter PROTOCOL=cpu-schaul sweep --envs lava-hard --steps "$LAVA_HARD_STEPS" \
      --out results/ablations/per-schaul
  BUFFERS=per,ter PROTOCOL=cpu-schaul sweep --envs breakout,asterix,space-invaders --out results/ablations/per-schaul
  replaycore collect results/ablations/per-schaul --out results/ablations/per-schaul
  # The TER code's eps 0.01, clip at 1 and batch-normalised weights, but on the TD error in the
  # scaled reward units (lava-hard's rewards x 0.01, so the clip is at 100 reward units).
  BUFFERS=per PROTOCOL=cpu-schaul sweep --envs lava-hard --seeds 0,1 --steps "$LAVA_HARD_STEPS" \
      --set 'buffer_options={"per":{"eps":0.01}}' --set priority_error_max=1 --set weight_normalization=batch \
      --out results/ablations/per-clip-on-scaled-error
  replaycore collect results/ablations/per-clip-on-scaled-error --out results/ablations/per-clip-on-scaled-error
}

phase_timeout_terminal() {
  # Claim 1 under the TER code's time-out semantics (the protocol cpu-timeout-terminal): every
  # buffer on lava-hard, five seeds, then the learning floor (UER on simple-crossing).
  PROTOCOL=cpu-timeout-terminal sweep --envs lava-hard --seeds 0,1,2,3,4 --steps "$LAVA_HARD_STEPS" \
      --out results/timeout-terminal
  BUFFERS=uer PROTOCOL=cpu-timeout-terminal sweep --envs simple-crossing --out results/timeout-terminal
  replaycore collect results/timeout-terminal --out results/timeout-terminal
}

# A report reads one tree: `merged_report OUT ENVS SOURCE...` copies, for each env, the seeds
# 0-2 of the runs SOURCE/<env>/<buffer> that exist (a later source replaces an earlier one's
# buffer) into a scratch tree, reports it to OUT, and removes it. Three seeds of every buffer,
# as the ablations have, so the grid's lava-hard seeds 3 and 4 do not leave its claims waiting
# for ablation runs that are not planned. Runs not there yet show as missing.
merged_report() {
  local out=$1 envs=$2 merged env source buffer seed
  shift 2
  merged=$(mktemp -d)
  for env in ${envs//,/ }; do
    mkdir -p "$merged/$env"
    for source in "$@"; do
      for buffer in "$source/$env"/*/; do
        [ -d "$buffer" ] || continue
        rm -rf "$merged/$env/$(basename "$buffer")"
        mkdir -p "$merged/$env/$(basename "$buffer")"
        for seed in 0 1 2; do
          if [ -d "$buffer/seed_$seed" ]; then cp -r "$buffer/seed_$seed" "$merged/$env/$(basename "$buffer")/"; fi
        done
      done
    done
  done
  replaycore report "$merged" --envs "$envs" --out "$out"
  rm -rf "$merged"
}

phase_report() {
  replaycore report results/minigrid --out results/reports/minigrid
  replaycore report results/minatar --out results/reports/minatar
  # The Schaul-settings PER and TER beside the grid's UER, USR and USAR.
  merged_report results/reports/per-schaul-minigrid "$MINIGRID_ENVS" results/minigrid results/ablations/per-schaul
  merged_report results/reports/per-schaul-minatar breakout,asterix,space-invaders \
      results/minatar results/ablations/per-schaul
  # The ablation's runs beside the grid's runs of the same buffers and seed.
  replaycore plot results/minigrid/lava-hard/uer/seed_1 results/minigrid/lava-hard/usr/seed_1 \
      results/ablations/timeout-terminal --threshold 300 --out results/reports/timeout-terminal
  # The time-outs-terminal grid, as far as it has finished: its claims need the 5 planned seeds
  # (claims.md lists what is missing). Its learning floor beside the cpu protocol's.
  if compgen -G "results/timeout-terminal/lava-hard/*/seed_*/done.json" > /dev/null; then
    replaycore report results/timeout-terminal --envs lava-hard --seeds 5 --out results/reports/timeout-terminal-grid
  fi
  if compgen -G "results/timeout-terminal/simple-crossing/uer/seed_*/done.json" > /dev/null; then
    replaycore plot results/minigrid/simple-crossing/uer results/timeout-terminal/simple-crossing/uer \
        --threshold 300 --out results/reports/timeout-terminal-floor
  fi
  replaycore report results/n-step-3/minigrid --out results/reports/n-step-minigrid
  replaycore report results/psr/minigrid --out results/reports/psr-minigrid
  replaycore report results/protocol-search/lr3e-4 --threshold 300 --out results/reports/floor-lr3e-4
  replaycore report results/protocol-search/lr1e-3 --threshold 300 --out results/reports/floor-lr1e-3
  python scripts/docs_figures.py reproduction
}

phases=("$@")
[ ${#phases[@]} -eq 0 ] && phases=(minigrid lava-hard minatar ablation timeout-terminal report)
for phase in "${phases[@]}"; do
  case "$phase" in
    minigrid) phase_minigrid ;;
    lava-hard) phase_lava_hard ;;
    minatar) phase_minatar ;;
    ablation) phase_ablation ;;
    timeout-terminal) phase_timeout_terminal ;;
    report) phase_report ;;
    *) echo "unknown phase '$phase'; expected minigrid, lava-hard, minatar, ablation, timeout-terminal or report" >&2; exit 2 ;;
  esac
done
