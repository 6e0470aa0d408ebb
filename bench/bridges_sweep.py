#!/usr/bin/python3
"""Doublet bridge: force error against the exact Young-Laplace solution, next to wall time, over a sweep of
resolutions (cells per radius), contact angles and volumes (issue 4; DESIGN 7, item 5).

  bench/bridges_sweep.py run    --bin BUILD/tests --radii 8,12,16 [--jobs 4 --threads 4] [--device cpu|cuda]
                                [--width 5] --out RUNS.txt
  bench/bridges_sweep.py report --runs RUNS.txt [--png bench/bridges_error_vs_time.png] [--results bench/RESULTS.md
                                --machine TEXT --commit SHA]

`run` calls bridge_doublet_cli (tests/physics) for every case and appends its key=value line to RUNS.txt;
--device cuda runs the same cases on the CUDA backend (BRIDGE_BACKEND=cuda for the program; the build must
have MENISCUS_CUDA=ON; use --jobs 1 on one GPU), and each line gets device=cpu|cuda. The oracle is evaluated
at the LBM's sharp volume (inside phi = 1/2, docs/observables.md); errF_phisum is the error against the
oracle at sum(phi), for comparison. `report` prints a table, draws
relative force error against wall time (one line per angle/volume, points labelled by R), and appends the table
to bench/RESULTS.md (append only; created with a header if absent).
"""
import argparse
import datetime
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

THETAS = [0, 20, 40]
VSTARS = [0.05, 0.2]
GAP_OVER_R = 0.1


def parse_line(line):
    d = {}
    for tok in line.split():
        if "=" in tok:
            k, v = tok.split("=", 1)
            try:
                d[k] = float(v)
            except ValueError:
                d[k] = v
    return d


def run(args):
    radii = [float(r) for r in args.radii.split(",")]
    thetas = [float(t) for t in args.thetas.split(",")] if args.thetas else THETAS
    vstars = [float(v) for v in args.vstars.split(",")] if args.vstars else VSTARS
    exe = os.path.join(args.bin, "bridge_doublet_cli")
    cases = [(r, t, v) for r in radii for t in thetas for v in vstars]
    env = dict(os.environ, OMP_NUM_THREADS=str(args.threads))
    if args.device == "cuda":
        env["BRIDGE_BACKEND"] = "cuda"
    else:
        env.pop("BRIDGE_BACKEND", None)
    if args.width:
        env["BRIDGE_WIDTH"] = str(args.width)

    def one(c):
        r, t, v = c
        cmd = [exe, str(r), str(GAP_OVER_R * r), str(t), str(v), str(args.max_steps), str(args.threads), "0"]
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=args.timeout)
        line = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else ""
        if p.returncode != 0 or not line:
            return "# failed R=%g theta=%g vstar=%g device=%s: %s" % (r, t, v, args.device, p.stderr.strip()[-300:])
        return line + " device=%s" % args.device

    with ThreadPoolExecutor(max_workers=args.jobs) as ex, open(args.out, "a") as out:
        for line in ex.map(one, cases):
            out.write(line + "\n")
            out.flush()
            print(line)


def load(path):
    """The runs of a file; a case run again (same R, theta, V/R^3) keeps its last line."""
    rows = {}
    with open(path) as f:
        for line in f:
            if line.startswith("R="):
                d = parse_line(line)
                d.setdefault("device", "cpu")
                d.setdefault("W", 4.0)  # lines written before W was printed ran at W = 4
                rows[(d["device"], d["W"], d["R"], d["theta"], d["vstar"])] = d
    return list(rows.values())


def report(args):
    rows = load(args.runs)
    if args.device:
        rows = [d for d in rows if d["device"] == args.device]
    if args.width:
        rows = [d for d in rows if d["W"] == args.width]
    rows.sort(key=lambda d: (d["device"], d["W"], d["theta"], d["vstar"], d["R"]))
    hdr = ("| device | W | R (cells) | theta | V/R^3 | cells | steps | conv | wall (s) | V_sharp/sum(phi) | F err | "
           "F err at sum(phi) | F_p err/F | F_st err/F | suction err | suction err (sigma/R) |")
    sep = "|" + "---|" * 16
    lines = [hdr, sep]
    for d in rows:
        ef = d["errF"]
        ep = (d["Fp"] - d["yl_Fp"]) / abs(d["yl_F"])
        et = (d["Fst"] - d["yl_Fst"]) / abs(d["yl_F"])
        vs = d["V"] / d["V_phisum"] if "V_phisum" in d else float("nan")
        efs = 100 * d["errF_phisum"] if "errF_phisum" in d else float("nan")
        es_abs = (d["s"] - d["yl_s"]) * d["R"] / 0.01  # sigma_lat = 0.01 (bridge_sim.c)
        lines.append("| %s | %g | %g | %g | %g | %s | %d | %d | %.1f | %.3f | %+.1f %% | %+.1f %% | %+.1f %% | %+.1f %% | "
                     "%+.1f %% | %+.3f |" % (
                         d["device"], d["W"], d["R"], d["theta"], d["vstar"], d["n"], d["steps"], d["converged"],
                         d["wall_s"], vs, 100 * ef, efs, 100 * ep, 100 * et, 100 * d["errs"], es_abs))
    table = "\n".join(lines)
    print(table)
    if args.png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 4.5))
        groups = sorted({(d["device"], d["W"], d["theta"], d["vstar"]) for d in rows})
        for g in groups:
            pts = sorted([d for d in rows if (d["device"], d["W"], d["theta"], d["vstar"]) == g], key=lambda d: d["R"])
            xs = [d["wall_s"] for d in pts]
            ys = [max(abs(d["errF"]), 1e-4) for d in pts]
            ax.loglog(xs, ys, "o-", label="%s W %g, theta %g, V/R^3 %g" % g)
            for d, x, y in zip(pts, xs, ys):
                ax.annotate("%g" % d["R"], (x, y), textcoords="offset points", xytext=(3, 3), fontsize=7)
        ax.axhline(0.05, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("wall time per case (s)")
        ax.set_ylabel("|relative error of the bridge force|")
        ax.set_title("doublet bridge vs Young-Laplace (labels: cells per radius)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.png, dpi=120)
        print("wrote", args.png)
    if args.results:
        new = not os.path.exists(args.results)
        with open(args.results, "a") as f:
            if new:
                f.write("# Benchmark results\n\nAppend-only: each entry says when, on what machine, at which commit.\n")
            f.write("\n## Doublet bridge: force error vs wall time (%s)\n\n" % datetime.date.today().isoformat())
            f.write("Machine: %s. Commit: %s. Gap 0.1 R, sigma = 0.01, M = 0.05, nu = 0.1, rho_l/rho_g = 1000, "
                    "W as listed. Errors against tests/physics/oracle (exact Young-Laplace) at the LBM's sharp "
                    "volume (inside phi = 1/2); the column 'at sum(phi)' gives the force error against the oracle "
                    "at the sum of phi instead; F_p/F_st errors relative to |F|; suction error also in units of "
                    "sigma/R (the suction itself can be near zero).\n\n" % (args.machine, args.commit))
            f.write(table + "\n")
            if args.png:
                f.write("\n![error vs time](%s)\n" % os.path.basename(args.png))
            if args.note:
                f.write("\n" + args.note + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--bin", required=True)
    r.add_argument("--radii", default="8,12,16,24,32")
    r.add_argument("--thetas", default="")
    r.add_argument("--vstars", default="")
    r.add_argument("--jobs", type=int, default=1)
    r.add_argument("--threads", type=int, default=2)
    r.add_argument("--max-steps", type=int, default=20000)
    r.add_argument("--timeout", type=float, default=3600)
    r.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    r.add_argument("--width", type=float, default=5.0, help="interface width W (cells), default 5")
    r.add_argument("--out", required=True)
    p = sub.add_parser("report")
    p.add_argument("--runs", required=True)
    p.add_argument("--png", default="")
    p.add_argument("--results", default="")
    p.add_argument("--machine", default="unknown")
    p.add_argument("--commit", default="unknown")
    p.add_argument("--note", default="")
    p.add_argument("--device", default="", help="only rows of this device")
    p.add_argument("--width", type=float, default=0.0, help="only rows of this W")
    a = ap.parse_args()
    run(a) if a.cmd == "run" else report(a)


if __name__ == "__main__":
    sys.exit(main())
