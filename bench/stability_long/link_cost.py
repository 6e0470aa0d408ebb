#!/usr/bin/python3
"""CPU cost of numerics.interface_force "link" against the default "standard" (docs/stability.md, Owed 14).

    bench/stability_long/link_cost.py [BUILD_DIR] [REPEATS]

Runs the stability suite's fixed doublet (gap 2 cells, bridge V/R^3 = 0.77, theta 40 deg, W = 4, box 6.4 R x
3.2 R x 3.2 R) at 5 cells per radius (32 x 16 x 16, 2 000 steps) and 10 cells per radius (64 x 32 x 32, 400
steps) with `meniscus run --threads 1`, both interface forces alternately, REPEATS times (default 3), and
prints the wall and CPU seconds of each and the ratios (link / standard) of the fastest runs. CPU seconds (user
+ system of the child) are the number to compare on a shared machine; wall seconds follow the load.
Append the table to bench/RESULTS.md by hand with the date, machine, load and commit.
"""
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

R = 2.5e-4


def doublet(cells_per_radius, steps, force):
    dx = R / cells_per_radius
    d = 2 * R + 2 * dx
    lx, ly = 6.4 * R, 3.2 * R
    return {
        "name": "link-cost",
        "scene": {
            "domain": {"size": [lx, ly, ly], "boundary": "periodic"},
            "fluids": {"liquid": {"density": 1000.0, "viscosity": 0.001},
                       "gas": {"density": 1.2, "viscosity": 1.8e-05}, "surface_tension": 0.072},
            "grains": [{"center": [lx / 2 - d / 2, ly / 2, ly / 2], "radius": R, "fixed": True},
                       {"center": [lx / 2 + d / 2, ly / 2, ly / 2], "radius": R, "fixed": True}],
            "contact_angle_deg": 40,
            "water": {"bridges": [{"grains": [0, 1], "volume": 0.768 * R ** 3}]},
        },
        "numerics": {"cells_per_radius": cells_per_radius, "interface_width_cells": 4, "interface_force": force},
        "protocol": [{"stage": "run", "steps": steps}],
        "record": {"every_steps": steps},
    }


def main(argv):
    build = argv[1] if len(argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "build")
    repeats = int(argv[2]) if len(argv) > 2 else 3
    cli = os.path.join(build, "meniscus")
    work = tempfile.mkdtemp(prefix="link-cost-")
    spec, out = os.path.join(work, "spec.json"), os.path.join(work, "out.h5")
    cases = [(5, 2000), (10, 400)]
    res = {}
    for cpr, steps in cases:
        for _ in range(repeats):
            for force in ("standard", "link"):
                with open(spec, "w") as f:
                    json.dump(doublet(cpr, steps, force), f)
                r0, t0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.monotonic()
                p = subprocess.run([cli, "run", spec, "-o", out, "--quiet", "--threads", "1"],
                                   capture_output=True, text=True)
                wall = time.monotonic() - t0
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                if p.returncode != 0:
                    print(p.stdout + p.stderr)
                    return 1
                cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
                res.setdefault((cpr, force), []).append((wall, cpu))
    for name in os.listdir(work):
        os.remove(os.path.join(work, name))
    os.rmdir(work)
    print("| cells per radius | lattice | steps | standard CPU s (each run) | link CPU s (each run) | CPU ratio "
          "(fastest) | wall ratio (fastest) |")
    print("|---|---|---|---|---|---|---|")
    for cpr, steps in cases:
        a, b = res[(cpr, "standard")], res[(cpr, "link")]
        n = "%dx%dx%d" % (round(6.4 * cpr), round(3.2 * cpr), round(3.2 * cpr))
        print("| %d | %s | %d | %s | %s | %.2f | %.2f |" % (
            cpr, n, steps, ", ".join("%.2f" % c for _, c in a), ", ".join("%.2f" % c for _, c in b),
            min(c for _, c in b) / min(c for _, c in a), min(w for w, _ in b) / min(w for w, _ in a)))
    print("load average %s" % open("/proc/loadavg").read().split()[:3])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
