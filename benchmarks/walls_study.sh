#!/usr/bin/env bash
# The wall/viscosity study of issue 12 (docs/validation/walls.md): the five problems the walls
# touch most, once per option set, at one particle spacing, then the side-by-side table.
#
#   bash benchmarks/walls_study.sh [DX] [ROOT] [SET ...]   # default DX = 0.01 m, ROOT = runs/walls-study, every set
#
# Every set spells out its wall, viscosity and density-diffusion options, so it means the same
# whatever the defaults are. δ-SPH "as the study" is the case files' own choice before issue 12:
# Fourtakas for the two inflow problems, none for the other three; the other sets use Fourtakas
# everywhere. Cost on the 2-core VM, one thread per set: ≈ 25 min per set at 10 mm (most of it the
# 6.64 s wet-bed dam break); at 5 mm about 8 times that.
set -euo pipefail
cd "$(dirname "$0")/.."
dx="${1:-0.01}"
root="${2:-runs/walls-study}"
shift $(( $# > 2 ? 2 : $# ))
inflow=(dambreak-inflow inflow-wetbed)
others=(dambreak-wetbed lobovsky dambreak-dry)
dbc='--set walls.condition="dbc"'
mdbc='--set walls.condition="mdbc"'
declare -A walls=(
  [study]="$dbc --set physics.wall_viscosity=1.0 --set particles.fill=\"lattice\" --set domain.on_exit=\"stop\""
  [exact-wall1]="$dbc --set physics.wall_viscosity=1.0"
  [exact-wall0]="$dbc --set physics.wall_viscosity=0.0"
  [dbc-wall1-ddt]="$dbc --set physics.wall_viscosity=1.0"
  [dbc-wall0-ddt]="$dbc --set physics.wall_viscosity=0.0"
  [mdbc-wall1]="$mdbc --set physics.wall_viscosity=1.0"
  [mdbc-wall0]="$mdbc --set physics.wall_viscosity=0.0"
  [laminar-sps]="$dbc --set physics.wall_viscosity=1.0 --set physics.viscosity=\"laminar_sps\""
)
# δ-SPH of the three problems whose case files did not set it: "none" as the study, or Fourtakas
declare -A ddt=([study]=none [exact-wall1]=none [exact-wall0]=none [dbc-wall1-ddt]=fourtakas
                [dbc-wall0-ddt]=fourtakas [mdbc-wall1]=fourtakas [mdbc-wall0]=fourtakas [laminar-sps]=fourtakas)
order=("$@")
[ ${#order[@]} -gt 0 ] || order=(study exact-wall1 exact-wall0 mdbc-wall1 mdbc-wall0 laminar-sps)
args=()
for label in "${order[@]}"; do
  eval "extra=(${walls[$label]})"
  out="$root/$label"
  # a missed target is a result, not an error: `|| true`
  NUMBA_NUM_THREADS=1 floodsph validate "${inflow[@]}" --dx "$dx" "${extra[@]}" \
    --set 'physics.density_diffusion="fourtakas"' --out "$out/inflow" --json "$out/inflow.json" \
    --no-progress --no-figures || true
  NUMBA_NUM_THREADS=1 floodsph validate "${others[@]}" --dx "$dx" "${extra[@]}" \
    --set "physics.density_diffusion=\"${ddt[$label]}\"" --out "$out/others" --json "$out/others.json" \
    --no-progress --no-figures || true
  args+=("$label=$out/inflow.json,$out/others.json")
done
python benchmarks/walls_study.py "${args[@]}" > "$root/table.md"
echo "table: $root/table.md"
