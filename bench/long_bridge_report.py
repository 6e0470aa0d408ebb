#!/usr/bin/python3
"""Table of the long equilibrated-bridge runs of bench/long_bridge_gpu.sh (docs/stability.md Owed 14).

    /usr/bin/python3 bench/long_bridge_report.py DIR [--oracle F_N]

For every DIR/long-bridge-r<cpr>-<force>.h5: steps to equilibrium, the force on grain 0 at the start and end of
the run stage and its drift, the largest drift within the stage, the largest fluid speed (cells/step) at the
start, end and maximum of the stage, the liquid-volume drift and the suction at both ends. --oracle gives the
exact Young-Laplace force (N) to print the error of the end force against it.
"""
import argparse
import glob
import json
import os
import re

import h5py
import numpy as np


def one(path, oracle):
    with h5py.File(path, "r") as f:
        s, g = f["series"], f["grains"]
        lat = json.loads(f["spec"].attrs["lattice"])
        vs = lat.get("velocity_scale_si") or float("nan")
        step, stage = s["step"][:], s["stage"][:]
        run = np.flatnonzero(stage == stage.max())
        if stage.max() == stage.min() or len(run) < 2:
            return None
        eq_end = int(step[run[0]])
        fmag = np.linalg.norm(g["force"][:, 0, :], axis=1)
        fr = fmag[run]
        u = s["max_velocity"][:][run] / vs
        v = s["volume_liquid"][:][run]
        suc = s["suction"][:][run]
        row = {
            "eq_steps": eq_end,
            "run_steps": int(step[run[-1]] - eq_end),
            "F0": fr[0],
            "F1": fr[-1],
            "drift": (fr[-1] - fr[0]) / fr[0],
            "max_dev": float(np.max(np.abs(fr - fr[0])) / fr[0]),
            "u0": u[0],
            "u1": u[-1],
            "umax": float(np.nanmax(u)),
            "dV": (v[-1] - v[0]) / v[0],
            "s0": suc[0],
            "s1": suc[-1],
        }
        if oracle:
            row["err"] = (fr[-1] - oracle) / oracle
        return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--oracle", type=float, default=None, help="exact force on grain 0 [N]")
    a = ap.parse_args()
    print("| cells/R | force | steps to equilibrium | run steps | F start [N] | F end [N] | drift | largest drift |"
          " max speed start / end / max [cells/step] | dV/V | suction start / end [Pa] |"
          + (" F end vs oracle |" if a.oracle else ""))
    print("|---" * (11 + bool(a.oracle)) + "|")
    key = lambda p: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p)]
    for p in sorted(glob.glob(os.path.join(a.dir, "long-bridge-r*-*.h5")), key=key):
        m = re.search(r"long-bridge-r(\d+)-(\w+)\.h5", p)
        try:
            r = one(p, a.oracle)
        except (OSError, KeyError) as e:
            print(f"| {m.group(1)} | {m.group(2)} | unreadable: {e} |")
            continue
        if r is None:
            print(f"| {m.group(1)} | {m.group(2)} | did not reach the run stage |")
            continue
        line = (f"| {m.group(1)} | {m.group(2)} | {r['eq_steps']} | {r['run_steps']} | {r['F0']:.4e} | {r['F1']:.4e} |"
                f" {100 * r['drift']:+.2f} % | {100 * r['max_dev']:.2f} % | {r['u0']:.4f} / {r['u1']:.4f} /"
                f" {r['umax']:.4f} | {r['dV']:.1e} | {r['s0']:.1f} / {r['s1']:.1f} |")
        if a.oracle:
            line += f" {100 * r['err']:+.1f} % |"
        print(line)


if __name__ == "__main__":
    main()
