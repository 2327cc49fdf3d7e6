#!/usr/bin/env bash
# What sets SPHERIC Test 2's impact peak (issue 32, docs/three-d.md "What sets the impact peak"):
# spheric-test2 at one dx with one lever changed per run, each scored by floodsph validate --score-only.
#
#   bash benchmarks/impact_study.sh DX ROOT [LABEL ...]     # default: every label below
#   T_END=1.2 bash benchmarks/impact_study.sh …              # the first impact only (the heights need 6 s)
#
# Each run goes to ROOT/LABEL/spheric-test2 (one thread each; runs already there are scored, not rerun);
# the P1-P4 first peaks of every scored run are then printed as a table by benchmarks/impact_table.py.
set -euo pipefail
DX=${1:?usage: impact_study.sh DX ROOT [LABEL ...]}
ROOT=${2:?usage: impact_study.sh DX ROOT [LABEL ...]}
shift 2
declare -A SETS=(
  [c20]=""                                             # the case file: coef_sound 20 (c0 = 46.5 m/s), δ = 0.1, DBC
  [c15]="--set physics.coef_sound=15.0"
  [c10]="--set physics.coef_sound=10.0"
  [delta02]="--set physics.delta=0.2"
  [mdbc]="--set walls.condition=\"mdbc\""                # and its 3D default fallback, "hydrostatic"
  [mdbc_shepard]="--set walls.condition=\"mdbc\" --set walls.fallback=\"shepard\""  # the fallback before it
  [riemann]="--set physics.scheme=\"riemann\""           # Zhang, Hu & Adams 2017 (no Π, no δ-SPH), DBC
  [riemann_mdbc]="--set physics.scheme=\"riemann\" --set walls.condition=\"mdbc\""
)
LABELS=("$@")
[ ${#LABELS[@]} -eq 0 ] && LABELS=(c20 c15 c10 delta02 mdbc mdbc_shepard riemann riemann_mdbc)
for label in "${LABELS[@]}"; do
  out="$ROOT/$label"
  if [ ! -f "$out/spheric-test2/summary.json" ]; then
    # shellcheck disable=SC2086
    floodsph run spheric-test2 --dx "$DX" --out "$out/spheric-test2" --no-progress --threads 1 \
      ${T_END:+--t-end "$T_END"} ${SETS[$label]}
  fi
  floodsph validate spheric-test2 --score-only "$out" --out "$out" --json "$out/summary.json" > "$out/score.txt" || true
done
