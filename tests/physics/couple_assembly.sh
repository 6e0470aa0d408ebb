#!/usr/bin/env bash
# A small wet assembly end to end (DESIGN section 7 item 9, docs/dem.md "Wet assemblies"; label physics):
# tests/physics/specs/wet-assembly.json packs 8 quartz grains (80-90 um, 10 cells per smallest radius) with
# six walls, seeds a drop at every contact or gap < 5 um (S_r 0.05), removes the walls (they hold the grains
# in the DEM only, so no lattice cell changes) and runs a short wetting increment to S_r 0.08.
# Checks and bounds:
#  1. the run succeeds (no divergence, every stage reached);
#  2. the sample stands: no grain moves by more than 0.5 cells (2 um) from where the packing put it. Held by
#     the bridges alone, the grains only settle into their contacts (elastic overlaps of the packing ~1e-3 R
#     released, bridges pulling contacts shut); a sample that falls apart drifts by cells;
#  3. over the wetting increment the suction falls (s at the end of the increment < s at the end of the
#     standing stage): larger bridges have a smaller mean curvature. No tolerance: the sign is the check.
set -euo pipefail
cli=$MSC_BUILD_DIR/meniscus
spec=$MSC_SOURCE_DIR/tests/physics/specs/wet-assembly.json
py=${MSC_PYTHON:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=2
start=$(date +%s)
"$cli" run "$spec" -o "$work/a.h5" --quiet || { echo "FAIL: the run did not succeed (rc $?)"; rc=1; }
echo "run: $(( $(date +%s) - start )) s"
"$py" - "$work/a.h5" "${rc:-0}" <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
s, g = f["/series"], f["/grains"]
dx = 4e-6
pos = g["position"][:]
ok = np.all(np.isfinite(pos), axis=(1, 2))
disp = np.linalg.norm(pos[ok] - pos[0], axis=2).max(axis=1) / dx
stage = s["stage"][:]
for i in range(len(stage)):
    print(f"step {s['step'][i]:5d} stage {stage[i]} S_r {s['saturation'][i]:.4f} suction {s['suction'][i]:9.2f} Pa"
          f" max displacement {disp[i] if i < len(disp) else float('nan'):.3f} cells")
fails = int(sys.argv[2])
if not np.all(ok) or disp.max() > 0.5:
    print(f"FAIL: the sample does not stand: max grain displacement {disp.max():.3f} cells (bound 0.5)")
    fails += 1
names = [n.decode() if isinstance(n, bytes) else str(n) for n in f["/stages/name"][:]] if "/stages/name" in f else []
if "stand" in names and any(n.startswith("wet") for n in names):
    ss = f["/stages/suction"][:]
    s_stand = ss[names.index("stand")]
    s_wet = ss[[i for i, n in enumerate(names) if n.startswith("wet")][-1]]
    print(f"suction: {s_stand:.2f} Pa standing (S_r 0.05) -> {s_wet:.2f} Pa after wetting (S_r 0.08)")
    if not s_wet < s_stand:
        print("FAIL: the suction did not fall as the saturation rose")
        fails += 1
else:
    print("FAIL: stages reached:", names)
    fails += 1
sys.exit(1 if fails else 0)
PY
