"""Owed item 13 of docs/stability.md: the equilibrium residual does not depend on the record window.

The CI long-run bridge (fixed doublet R = 5 cells, gap 2 cells, V = 1.2e-11 m^3, theta = 40, tolerance 2e-3)
is equilibrated twice, recording every 250 and every 1000 steps. The residual is a relative change per 200
steps (docs/protocol.md), so both runs must reach equilibrium (before the fix the 1000-step run never did:
residual 0.008 after 4 000 steps), and the stage must end at the same point up to the window granularity:
equilibrium needs two calm windows, so the end steps may differ by at most two of the longer windows (2 000
steps). The equilibrium force on grain 0 must agree to 1 % (the tolerance 2e-3 per 200 steps bounds the
remaining drift well below that; the measured creep is ~0.1 % per 1 000 steps, docs/stability.md).
"""
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

src = os.environ.get("MSC_SOURCE_DIR", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
cli = os.path.join(os.environ.get("MSC_BUILD_DIR", "build"), "meniscus")
base = json.load(open(os.path.join(src, "tests", "stability", "cases", "long_run_bridge_5000", "spec.json")))
base["protocol"] = [{"stage": "equilibrate"}]
tmp = tempfile.TemporaryDirectory(prefix="residual_window_")
work = tmp.name
ends, forces = {}, {}
failures = []
for every in (250, 1000):
    spec = json.loads(json.dumps(base))
    spec["name"] = "residual-window-%d" % every
    spec["record"] = {"every_steps": every}
    path = os.path.join(work, "w%d.json" % every)
    with open(path, "w") as f:
        json.dump(spec, f)
    out = os.path.join(work, "w%d.h5" % every)
    r = subprocess.run([cli, "run", path, "-o", out, "--quiet", "--threads", "1"], capture_output=True, text=True)
    if r.returncode != 0:
        failures.append("every_steps %d: the equilibrate stage failed: %s" % (every, r.stderr.strip()[-300:]))
        continue
    with h5py.File(out, "r") as f:
        ends[every] = int(f["stages/step"][0])
        forces[every] = float(np.linalg.norm(f["stages/force"][0, 0]))
        print("every_steps %5d: equilibrium at step %d, |F0| = %.5g N, last residual %.3g"
              % (every, ends[every], forces[every], f["series/residual"][-1]))
if len(ends) == 2:
    if abs(ends[1000] - ends[250]) > 2000:
        failures.append("the stage ends at step %d (every 250) and %d (every 1000): more than two windows apart"
                        % (ends[250], ends[1000]))
    rel = abs(forces[1000] - forces[250]) / forces[250]
    if rel > 0.01:
        failures.append("equilibrium force differs by %.3g (> 1 %%)" % rel)
for f in failures:
    print("FAIL:", f)
tmp.cleanup()
sys.exit(1 if failures else 0)
