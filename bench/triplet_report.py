#!/usr/bin/python3
"""The triplet examples' stage ends (issue 4): liquid volume, regime, liquid clusters and the vertical capillary
force on the upper grain (grain 2, the +y one; attraction towards the others is -y, reported positive), with the
jump at coalescence (pendular -> funicular on condensation) and the drop at the split (funicular -> pendular on
evaporation) in per cent, next to the reference study's +30 % / -31 % at theta = 50 deg.

  bench/triplet_report.py DIR_OR_FILES... [--results bench/RESULTS.md --machine TEXT --commit SHA]

Reads <name>.h5 results files (tests/gpu/examples.sh writes them without snapshots)."""
import argparse
import datetime
import glob
import os
import sys

import h5py
import numpy as np


def stage_rows(path):
    with h5py.File(path, "r") as f:
        st = f["stages"]
        names = [n.decode().rstrip("\0") if isinstance(n, bytes) else str(n) for n in st["name"][:]]
        regime_names = [r.decode() if isinstance(r, bytes) else str(r) for r in st["regime"].attrs["names"]]
        steps = st["step"][:]
        ser = f["series"]
        ser_steps = ser["step"][:]
        nliq = ser["n_liquid_clusters"][:] if "n_liquid_clusters" in ser else None
        rows = []
        for k in range(len(steps)):
            i = int(np.searchsorted(ser_steps, steps[k]))
            i = min(i, len(ser_steps) - 1)
            rows.append({
                "stage": names[k], "step": int(steps[k]), "volume_uL": float(st["volume_liquid"][k]) * 1e9,
                "regime": regime_names[int(st["regime"][k])], "clusters": int(nliq[i]) if nliq is not None else -1,
                "force_up_N": -float(st["force"][k, 2, 1]), "suction_Pa": float(st["suction"][k])})
        return rows, int(ser_steps[-1])


def transitions(rows):
    """(jump %, volumes) at the first pendular -> funicular change on condensation; (drop %, volumes) at the
    first funicular -> pendular change after it (on evaporation)."""
    out = {}
    for a, b in zip(rows, rows[1:]):
        if "jump" not in out and a["regime"] == "pendular" and b["regime"] in ("funicular", "capillary"):
            out["jump"] = (100.0 * (b["force_up_N"] / a["force_up_N"] - 1.0), a["volume_uL"], b["volume_uL"])
        elif "jump" in out and "drop" not in out and a["regime"] in ("funicular", "capillary") \
                and b["regime"] == "pendular" and b["volume_uL"] < a["volume_uL"]:
            out["drop"] = (100.0 * (b["force_up_N"] / a["force_up_N"] - 1.0), a["volume_uL"], b["volume_uL"])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="+")
    ap.add_argument("--results", default=None)
    ap.add_argument("--machine", default="")
    ap.add_argument("--commit", default="")
    a = ap.parse_args()
    files = []
    for p in a.paths:
        files += sorted(glob.glob(os.path.join(p, "*.h5"))) if os.path.isdir(p) else [p]
    text = []
    for path in files:
        rows, last = stage_rows(path)
        name = os.path.basename(path)[:-3]
        text.append("\n**%s** (%d steps)\n" % (name, last))
        text.append("| stage | step | V (uL) | regime | liquid clusters | F_up on grain 2 (mN) | suction (Pa) |")
        text.append("|---|---|---|---|---|---|---|")
        for r in rows:
            text.append("| %s | %d | %.2f | %s | %d | %.4f | %.2f |" % (
                r["stage"], r["step"], r["volume_uL"], r["regime"], r["clusters"], 1e3 * r["force_up_N"],
                r["suction_Pa"]))
        t = transitions(rows)
        for k, label in (("jump", "coalescence (pendular -> funicular)"), ("drop", "split (funicular -> pendular)")):
            if k in t:
                text.append("\n%s between %.2f and %.2f uL: force %+.1f %%" % (label, t[k][1], t[k][2], t[k][0]))
            else:
                text.append("\n%s: not seen" % label)
    out = "\n".join(text)
    print(out)
    if a.results:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        with open(a.results, "a") as f:
            f.write("\n## Triplet examples to the end (%s, %s, commit %s)\n\nReference study at theta = 50 deg: "
                    "+30 %% at coalescence, -31 %% at the split.\n%s\n" % (stamp, a.machine, a.commit, out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
