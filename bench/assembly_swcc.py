"""Reads a wetting/drying-path results file (series: saturation, suction, p_cap, chi, stage) and plots the
SWCC s(S_r), p_cap(S_r) and chi(S_r) (Bishop chi = p_cap / s), one point per record, stage ends marked.
usage: /usr/bin/python3 bench/assembly_swcc.py RESULT.h5 OUT.png"""
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

f = h5py.File(sys.argv[1], "r")
s = f["series"]
sr, suc, pc, chi = (s[k][:] for k in ("saturation", "suction", "p_cap", "chi"))
step, stage = s["step"][:], s["stage"][:]
print("| step | stage | S_r | suction (Pa) | p_cap (Pa) | chi |")
print("|---|---|---|---|---|---|")
for i in range(len(sr)):
    print(f"| {step[i]} | {stage[i]} | {sr[i]:.4f} | {suc[i]:.4g} | {pc[i]:.4g} | {chi[i]:.4g} |")
names = [n.decode() if isinstance(n, bytes) else str(n) for n in f["stages/name"][:]] if "stages/name" in f else []
st_sr = f["stages/saturation"][:] if "stages/saturation" in f else []
st_s = f["stages/suction"][:] if "stages/suction" in f else []
print("stage ends:", list(zip(names, [round(float(x), 4) for x in st_sr], [float(x) for x in st_s])))
# chi = p_cap / s is meaningless where the suction is still ~0 (the first records after seeding): not plotted
chi = [c if abs(x) > 0.01 * max(abs(suc)) else float("nan") for c, x in zip(chi, suc)]
fig, ax = plt.subplots(1, 3, figsize=(13, 4))
for a, y, lab in zip(ax, (suc, pc, chi), ("suction s (Pa)", "p_cap = tr(sigma_cap)/3 (Pa)", "Bishop chi = p_cap / s")):
    a.plot(sr, y, "o-", ms=3)
    a.set_xlabel("S_r")
    a.set_ylabel(lab)
    a.grid(alpha=0.3)
ax[0].set_title("SWCC (per record)")
fig.suptitle(f"{f['spec'][()].decode()[:0]}scaled-down assembly: {f['grains/radius'].shape[0]} grains")
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=110)
print("wrote", sys.argv[2])
