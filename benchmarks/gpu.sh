#!/usr/bin/env bash
# The GPU figures of issue 18 in one go (docs/gpu.md): run it once on a machine with an NVIDIA GPU.
#   bash benchmarks/gpu.sh OUT_DIR
# Writes OUT_DIR/*.json (bench results, run summaries) and OUT_DIR/gpu.log. Each part has its own time
# limit, so one slow part does not take the others with it. Needs: pip install -e ".[cuda]".
set -u
out="${1:-runs/gpu}"
mkdir -p "$out"
log="$out/gpu.log"
part() {  # part NAME LIMIT_S COMMAND...
  local name="$1" limit="$2"; shift 2
  echo "== $name: $*" | tee -a "$log"
  local t0=$SECONDS
  timeout "$limit" "$@" >>"$log" 2>&1
  echo "== $name: exit $? in $((SECONDS - t0)) s" | tee -a "$log"
}
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv >>"$log" 2>&1
# the device, and the kernels on it against the CPU backend (the simulator tests, on the real device), in one
# process (-n 0: no pytest-xdist workers, each with a CUDA context, and no warm-up of the CPU kernels' cache)
part tests 240 env FLOODSPH_TEST_GPU=1 python -m pytest -q -x -n 0 tests/test_cuda_backend.py tests/test_cuda_boundaries.py
# throughput: 2D at 1e5, 1e6, 1e7 particles; 3D at 1e6
part bench-2d-1e5 120 floodsph bench --backend cuda --particles 100000 --steps 400 --json "$out/bench_2d_1e5.json"
part bench-2d-1e6 180 floodsph bench --backend cuda --particles 1000000 --steps 100 --json "$out/bench_2d_1e6.json"
part bench-2d-1e6-f32 180 floodsph bench --backend cuda --precision float32 --particles 1000000 --steps 100 \
  --json "$out/bench_2d_1e6_f32.json"
part bench-3d-1e6 180 floodsph bench --backend cuda --dim 3 --particles 1000000 --steps 50 --json "$out/bench_3d_1e6.json"
part bench-2d-1e7 300 floodsph bench --backend cuda --particles 10000000 --steps 20 --json "$out/bench_2d_1e7.json"
# the validation metrics on the device (compare with the CPU's in docs/validation/)
part validate-inflow 300 floodsph validate dambreak-inflow --set 'physics.backend="cuda"' --out "$out/val" \
  --json "$out/validate_dambreak_inflow.json" --no-figures
part validate-lobovsky 300 floodsph validate lobovsky --set 'physics.backend="cuda"' --out "$out/val" \
  --json "$out/validate_lobovsky.json" --no-figures
# the study's case 4 end to end, output included, at 5 mm and 2.5 mm
part case4-5mm 300 floodsph run dambreak-inflow --backend cuda --dx 0.005 --out "$out/case4-5mm" --no-progress --overwrite
part case4-2.5mm 600 floodsph run dambreak-inflow --backend cuda --dx 0.0025 --out "$out/case4-2.5mm" --no-progress --overwrite
cp "$out"/case4-*/summary.json "$out"/ 2>/dev/null || true
for f in "$out"/bench_*.json; do
  python -c "import json,sys; r=json.load(open(sys.argv[1])); print(sys.argv[1], r['particles'], round(r['particle_steps_per_s']/1e6, 2), 'M particle-steps/s', r.get('device'))" "$f" | tee -a "$log"
done
