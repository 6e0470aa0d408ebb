#!/usr/bin/env bash
# A small wet assembly end to end (DESIGN section 7 item 9, issue 5 item 7, docs/dem.md "Wet assemblies";
# label physics): tests/physics/specs/wet-assembly.json packs 24 quartz grains (80-90 um, 10 cells per
# smallest radius, 72^3 cells) with six walls, seeds a drop at every contact or gap < 5 um (S_r 0.041 of the
# packing's pores, which is 0.03 of the whole box's void), removes the walls (they hold the grains in the DEM
# only, so no lattice cell changes), lets the sample stand 900 steps, adds one wetting increment to S_r 0.055
# (0.04 of the box's void) and relaxes 600 steps.
# Checks and bounds:
#  1. the run succeeds (no divergence, every stage reached);
#  2. the sample stands: no bridge opens (no pair seeded within 5 um separates by more than 0.1 cells), and no
#     grain moves by more than 0.5 cells (2 um) from where the packing put it (the bound of the 8-grain
#     version, kept). Held by the bridges alone the grains settle into their contacts: the
#     bridges close gaps of up to 1.14 cells, the fastest grain moves 0.43 cells in 1950 steps, and no
#     bridged pair opens by more than 0.04 cells; a sample that falls apart opens its gaps and drifts on;
#  3. the suction has settled before and after the increment: over the last 300 steps of 'stand' and of
#     'relax' it changes by less than 5 % (the seeded collars relax into menisci over ~900 steps, the suction
#     rising the while: 3479 Pa at step 100, 4801 at 500, 5253 at 900, then +-2 %; compared before that, the
#     relaxation's rise hides the increment's fall, which is how a 27-grain version read 2499 -> 3859 Pa);
#  4. over the wetting increment the suction falls (s at the end of 'relax' < s at the end of 'stand'):
#     larger bridges have a smaller mean curvature. No tolerance: the sign is the check, and (3) makes sure it
#     is the increment's sign, not the relaxation's.
set -euo pipefail
cli=$MSC_BUILD_DIR/meniscus
spec=${1:-$MSC_SOURCE_DIR/tests/physics/specs/wet-assembly.json}
py=${MSC_PYTHON:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
start=$(date +%s)
"$cli" run "$spec" -o "$work/a.h5" --quiet || { echo "FAIL: the run did not succeed (rc $?)"; rc=1; }
echo "run: $(($(date +%s) - start)) s"
"$py" - "$work/a.h5" "${rc:-0}" <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
s, g = f["/series"], f["/grains"]
dx = 4e-6
pos = g["position"][:]
ok = np.all(np.isfinite(pos), axis=(1, 2))
disp = np.linalg.norm(pos[ok] - pos[0], axis=2).max(axis=1) / dx
step, stage, suction = s["step"][:], s["stage"][:], s["suction"][:]
for i in range(len(stage)):
    print(f"step {step[i]:5d} stage {stage[i]} S_r {s['saturation'][i]:.4f} suction {suction[i]:9.2f} Pa"
          f" liquid clusters {s['n_liquid_clusters'][i]:4d}"
          f" max displacement {disp[i] if i < len(disp) else float('nan'):.3f} cells")
fails = int(sys.argv[2])
radius = g["radius"][:]
radius = radius[0] if radius.ndim > 1 else radius


def gaps(p):
    return np.linalg.norm(p[:, None] - p[None], axis=2) - radius[:, None] - radius[None]


pairs = np.triu_indices(len(radius), 1)
gap0 = gaps(pos[0])[pairs]
bridged = gap0 < 5e-6
opening = (gaps(pos[ok][-1])[pairs] - gap0)[bridged] / dx
print(f"{bridged.sum()} pairs within 5 um: largest opening {opening.max():.3f} cells, largest closing "
      f"{-opening.min():.3f} cells; max grain displacement {disp.max():.3f} cells")
if not np.all(ok) or disp.max() > 0.5 or opening.max() > 0.1:
    print("FAIL: the sample does not stand (bounds: displacement 0.5 cells, opening 0.1 cells)")
    fails += 1
names = [n.decode() if isinstance(n, bytes) else str(n) for n in f["/stages/name"][:]] if "/stages/name" in f else []


def settled(name):
    """relative change of the suction over the last 300 steps of the stage (its records)"""
    k = names.index(name)
    rows = np.flatnonzero(stage == k)
    end = rows[-1]
    before = rows[step[rows] <= step[end] - 300]
    if len(before) == 0:
        return float("inf")
    return abs(suction[end] - suction[before[-1]]) / abs(suction[end])


if "stand" in names and "relax" in names:
    ss = f["/stages/suction"][:]
    s_stand, s_wet = ss[names.index("stand")], ss[names.index("relax")]
    sr = f["/stages/saturation"][:]
    print(f"suction: {s_stand:.2f} Pa standing (S_r {sr[names.index('stand')]:.4f}) -> {s_wet:.2f} Pa after"
          f" wetting (S_r {sr[names.index('relax')]:.4f}), {100 * (s_wet / s_stand - 1):+.1f} %")
    for name in ("stand", "relax"):
        d = settled(name)
        print(f"stage {name}: the suction changed by {100 * d:.2f} % over its last 300 steps (bound 5 %)")
        if not d < 0.05:
            print(f"FAIL: the suction has not settled in stage {name}")
            fails += 1
    if not s_wet < s_stand:
        print("FAIL: the suction did not fall as the saturation rose")
        fails += 1
else:
    print("FAIL: stages reached:", names)
    fails += 1
sys.exit(1 if fails else 0)
PY
