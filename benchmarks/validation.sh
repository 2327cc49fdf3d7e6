#!/usr/bin/env bash
# The two-resolution validation behind the published tables (docs/validation/): every problem of
# `floodsph validate` at a fine and a coarse particle spacing, one scored report per resolution,
# and the convergence tables comparing them. Run from a checkout after `pip install -e .`.
#
#   bash benchmarks/validation.sh [ROOT]        # default ROOT = runs/validation-2res
#
# Cost on the 2-core development VM: about 4 h in all, most of it the 8.9 m wet-bed dam break at
# 5 mm (≈ 1.5 h) and the 5 mm dam break meeting the inflow (10–20 min); the coarse set takes ≈ 20 min. Figures are
# drawn for the fine report only.
set -euo pipefail
root="${1:-runs/validation-2res}"
fine="$root/fine"
coarse="$root/coarse"

# fine: 5 mm for the study problems, Lobovsky and the channel; 6.25 mm for Stoker (the 0.025 m
# tailwater is a whole number of layers); the classic checks at their case files' spacing
floodsph validate dambreak-wetbed inflow-wetbed dambreak-inflow jet-tank lobovsky channel-flow \
    --dx 0.005 --out "$fine" --no-figures --no-progress || true
floodsph validate dambreak-stoker --dx 0.00625 --out "$fine" --no-figures --no-progress || true
floodsph validate dambreak-dry hydrostatic --out "$fine" --no-figures --no-progress || true
floodsph validate --score-only "$fine" --json "$fine/summary.json" || true

# coarse: twice the spacing
floodsph validate dambreak-wetbed inflow-wetbed dambreak-inflow jet-tank lobovsky channel-flow \
    --dx 0.01 --out "$coarse" --no-figures --no-progress || true
floodsph validate dambreak-stoker --dx 0.0125 --out "$coarse" --no-figures --no-progress || true
floodsph validate dambreak-dry --dx 0.0073 --out "$coarse" --no-figures --no-progress || true
floodsph validate hydrostatic --dx 0.02 --out "$coarse" --no-figures --no-progress || true
floodsph validate --score-only "$coarse" --json "$coarse/summary.json" --no-figures || true

floodsph validate --convergence "$coarse/summary.json" "$fine/summary.json" --out "$root"
echo "reports: $fine/report.md, $coarse/report.md; convergence: $root/convergence.md"
