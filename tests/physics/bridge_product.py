#!/usr/bin/python3
"""Verification 5 (DESIGN 7) through the product: the doublet bridge as a user runs it (spec JSON ->
`meniscus run` -> HDF5 read with h5py) against the exact Young-Laplace solution (tests/physics/oracle, run as
the yl_oracle program).

  bridge_product.py --cli BUILD/meniscus --oracle BUILD/tests/yl_oracle --work DIR
                    [--cells-per-radius 12] [--theta 20] [--vstar 0.2] [--device cpu] [--threads 2]
                    [--tol-force 0.05] [--tol-suction 0.15] [--tol-split 0.15] [--keep]

The scene: two fixed equal spheres R = 0.25 mm (water/air, sigma = 0.072 N/m), surface gap 0.1 R, contact angle
theta, one bridge of volume vstar R^3, a periodic box with 8 cells between the outer faces and their images
along the axis and 6 across; default numerics (W = 5), equilibrate only. Read from the file: /stages/force,
force_suction, force_tension, suction of the last stage, and the final phi snapshot, whose volume inside
phi = 1/2 (the sharp volume, docs/observables.md) is the volume the oracle is evaluated at: the oracle is a
sharp-interface bridge, and sum(phi) (the recorded V_w) also counts the diffuse interface's excess along the
contact lines (pi^2 W^2 cot(theta) / 96 per unit length, 20-30 % of a bridge at 16 cells per radius).

Checks, each printed with its value (tolerances from the sweep in bench/RESULTS.md, see bridges.cmake):
total force along the axis (mean of the two grains) relative to the oracle; the suction relative to the oracle;
the suction part F_p and the tension part F_st, each error relative to |F| (F_p can be small). Exit 0 when all
pass, 1 when one fails, 77 when h5py/numpy are missing.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

try:
    import h5py
    import numpy as np
except ImportError as e:  # the CI image has them; a bare machine may not
    print("skipped: %s" % e)
    sys.exit(77)

SIGMA = 0.072
WATER = {"density": 1000.0, "viscosity": 1.0e-3}
AIR = {"density": 1.2, "viscosity": 1.8e-5}
R_SI = 0.25e-3
GAP_OVER_R = 0.1


def doublet_spec(cpr, theta, vstar, max_steps, tol):
    R = R_SI
    dx = R / cpr
    gap = GAP_OVER_R * R
    nx = int(math.ceil(4 * cpr + GAP_OVER_R * cpr)) + 8
    ny = int(math.ceil(2 * cpr)) + 6
    lx, ly = nx * dx, ny * dx
    cx, cy = lx / 2, ly / 2
    return {
        "name": "bridge-product-doublet",
        "scene": {
            "domain": {"size": [lx, ly, ly], "boundary": "periodic"},
            "fluids": {"liquid": WATER, "gas": AIR, "surface_tension": SIGMA},
            "grains": [{"center": [cx - R - gap / 2, cy, cy], "radius": R, "fixed": True},
                       {"center": [cx + R + gap / 2, cy, cy], "radius": R, "fixed": True}],
            "contact_angle_deg": theta,
            "water": {"bridges": [{"grains": [0, 1], "volume": vstar * R ** 3}]},
        },
        "numerics": {"cells_per_radius": cpr, "equilibrium_tolerance": tol, "max_steps_per_stage": max_steps},
        "protocol": [{"stage": "equilibrate"}],
        "record": {"every_steps": 250, "snapshots": {"at": "stage_end", "fields": ["phi", "solid"]}},
    }


def sharp_volume_cells(phi, solid, width):
    """Volume inside phi = 1/2 in cells: the same rule as msc_fluid_sharp_volume (engine/observe)."""
    p = np.clip(phi, 1e-12, 1.0 - 1e-12)
    d = 0.5 * width * np.arctanh(1.0 - 2.0 * p)
    frac = np.clip(0.5 - d, 0.0, 1.0)
    return float(frac[solid == 0].sum())


def oracle(exe, R, gap, theta, volume):
    p = subprocess.run([exe, repr(R), repr(gap), repr(theta), repr(volume), repr(SIGMA)], capture_output=True,
                       text=True)
    if p.returncode != 0:
        raise RuntimeError("yl_oracle: " + p.stderr.strip())
    return json.loads(p.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", required=True)
    ap.add_argument("--oracle", required=True)
    ap.add_argument("--work", default="")
    ap.add_argument("--cells-per-radius", type=int, default=12)
    ap.add_argument("--theta", type=float, default=20.0)
    ap.add_argument("--vstar", type=float, default=0.2)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-steps", type=int, default=12000)
    ap.add_argument("--equilibrium-tolerance", type=float, default=2e-4)
    ap.add_argument("--tol-force", type=float, default=0.05)
    ap.add_argument("--tol-suction", type=float, default=0.15)
    ap.add_argument("--tol-split", type=float, default=0.15)
    ap.add_argument("--keep", action="store_true")
    a = ap.parse_args()

    work = a.work or tempfile.mkdtemp(prefix="bridge-product-")
    os.makedirs(work, exist_ok=True)
    spec = doublet_spec(a.cells_per_radius, a.theta, a.vstar, a.max_steps, a.equilibrium_tolerance)
    spec_path = os.path.join(work, "doublet.json")
    out = os.path.join(work, "doublet.h5")
    with open(spec_path, "w") as f:
        json.dump(spec, f, indent=1)
    cmd = [a.cli, "run", spec_path, "-o", out, "--quiet", "--device", a.device]
    if a.device == "cpu" and a.threads:
        cmd += ["--threads", str(a.threads)]
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        print("meniscus run failed (exit %d): %s" % (p.returncode, p.stderr.strip()[-800:]))
        return 1

    with h5py.File(out, "r") as f:
        lat = json.loads(f["spec"].attrs["lattice"])
        dx = float(lat["dx_si"]) if "dx_si" in lat else R_SI / a.cells_per_radius
        width = float(lat.get("width_lat", 5.0))
        st = f["stages"]
        force = st["force"][-1]  # (grain, 3)
        f_suction = st["force_suction"][-1]
        f_tension = st["force_tension"][-1]
        suction = float(st["suction"][-1])
        v_phi_sum = float(st["volume_liquid"][-1])
        steps = int(st["step"][-1])
        regime = int(st["regime"][-1])
        k = sorted(f["fields"], key=int)[-1]
        phi = f["fields"][k]["phi"][:]
        solid = f["fields"][k]["solid"][:]
    v_sharp = sharp_volume_cells(phi, solid, width) * dx ** 3
    # grain 0 (left) is pulled towards +x, grain 1 towards -x: attractive positive, mean of the two
    F = 0.5 * (force[0, 0] - force[1, 0])
    Fp = 0.5 * (f_suction[0, 0] - f_suction[1, 0])
    Fst = 0.5 * (f_tension[0, 0] - f_tension[1, 0])
    yl = oracle(a.oracle, R_SI, GAP_OVER_R * R_SI, a.theta, v_sharp)
    yl_sum = oracle(a.oracle, R_SI, GAP_OVER_R * R_SI, a.theta, v_phi_sum)

    print("doublet through `meniscus run`: %d cells/R, theta %g, V/R^3 %g (spec), grid %s, %d steps, %.1f s, "
          "regime %d" % (a.cells_per_radius, a.theta, a.vstar, "x".join(str(n) for n in lat["n"]), steps, wall,
                         regime))
    print("volume: sum(phi) %.4g m^3 (V/R^3 %.4f), inside phi = 1/2 %.4g m^3 (V/R^3 %.4f), width %g cells" % (
        v_phi_sum, v_phi_sum / R_SI ** 3, v_sharp, v_sharp / R_SI ** 3, width))
    print("oracle at the sharp volume: F %.5g N (F_p %.5g, F_st %.5g), s %.5g Pa, delta %.2f deg" % (
        yl["force"], yl["force_pressure"], yl["force_tension"], yl["suction"], yl["half_filling_angle_deg"]))
    print("(oracle at sum(phi): F %.5g N, s %.5g Pa: LBM errors %+.1f %% / %+.1f %%, for comparison only)" % (
        yl_sum["force"], yl_sum["suction"], 100 * (F / yl_sum["force"] - 1), 100 * (suction / yl_sum["suction"] - 1)))
    ok = True

    def check(name, err, tol, text):
        nonlocal ok
        good = abs(err) <= tol
        ok = ok and good
        print("%-28s %s  error %+.4f (tol %.3g) %s" % (name, text, err, tol, "ok" if good else "FAIL"))

    check("total force", F / yl["force"] - 1, a.tol_force, "%.5g N vs %.5g N" % (F, yl["force"]))
    check("suction", suction / yl["suction"] - 1, a.tol_suction, "%.5g Pa vs %.5g Pa" % (suction, yl["suction"]))
    check("suction part F_p (of |F|)", (Fp - yl["force_pressure"]) / abs(yl["force"]), a.tol_split,
          "%.5g N vs %.5g N" % (Fp, yl["force_pressure"]))
    check("tension part F_st (of |F|)", (Fst - yl["force_tension"]) / abs(yl["force"]), a.tol_split,
          "%.5g N vs %.5g N" % (Fst, yl["force_tension"]))
    if not a.keep and not a.work:
        shutil.rmtree(work, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
