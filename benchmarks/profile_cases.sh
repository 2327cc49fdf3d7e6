#!/usr/bin/env bash
# Per-phase profiles of the cases issue 14 names (docs/performance.md): the study's case 4
# (dambreak-inflow) at Δl = 5 mm and dambreak-wetbed at 10 mm, each in the configuration given, with
# output as the case file writes it.
#
#   bash benchmarks/profile_cases.sh [ROOT] [THREADS] [EXTRA --set …]
#
# ROOT defaults to runs/profile, THREADS to 2. The inflow run goes to t = 0.5 s and the wet bed to
# t = 1.42 s (the first profile time of each): the mix of phases is set by the case, not by the
# time reached. Cost on the 2-core VM: ≈ 5–10 min.
set -euo pipefail
cd "$(dirname "$0")/.."
root="${1:-runs/profile}"
threads="${2:-2}"
shift $(( $# > 2 ? 2 : $# ))
export NUMBA_NUM_THREADS="$threads"
floodsph run dambreak-inflow --dx 0.005 --t-end 0.5 --profile --no-progress --out "$root/dambreak-inflow-5mm" "$@"
floodsph run dambreak-wetbed --dx 0.01 --t-end 1.42 --profile --no-progress --out "$root/dambreak-wetbed-10mm" "$@"
python benchmarks/profile_table.py "dambreak-inflow 5 mm=$root/dambreak-inflow-5mm/summary.json" \
  "dambreak-wetbed 10 mm=$root/dambreak-wetbed-10mm/summary.json" > "$root/table.md"
echo "table: $root/table.md"
