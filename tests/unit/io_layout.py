"""Issue 6, check 1: h5py opens a finished results file and finds every documented dataset (docs/results.md)
with its shape, units and values. The file is written by `io_writer_demo layout` (3 grains, 50 records,
3 stages, 2 snapshots)."""
import os
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import io_common as C  # noqa: E402

failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
        print("FAIL:", msg)


demo = C.demo_path()
d = C.workdir("io_layout")
path = os.path.join(d, "result.h5")
subprocess.run([demo, "layout", path], check=True)

with h5py.File(path, "r") as f:
    check(f.attrs["format"] == "meniscus-results", "format attribute")
    check(int(f.attrs["format_version"]) == 1, "format_version attribute")
    N = 50

    # every dataset in the file has units and description attributes
    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            check("units" in obj.attrs, "%s has no units attribute" % name)
            check("description" in obj.attrs and len(obj.attrs["description"]) > 0, "%s has no description" % name)
    f.visititems(visit)

    for name, (units, kind) in C.SERIES.items():
        ds = f["series/" + name]
        check(ds.shape == (N,), "series/%s shape %s" % (name, ds.shape))
        check(ds.maxshape == (None,), "series/%s not unlimited" % name)
        check(ds.chunks is not None, "series/%s not chunked" % name)
        check(ds.attrs["units"] == units, "series/%s units %r != %r" % (name, ds.attrs["units"], units))
        check(ds.dtype.kind == kind, "series/%s dtype %s" % (name, ds.dtype))
        if name != "time":
            check(len(ds.dims[0]) == 1 and ds.dims[0][0].name == "/series/time",
                  "series/%s has no time dimension scale" % name)
    check(f["series/time"].is_scale if hasattr(f["series/time"], "is_scale") else True, "time is a scale")
    reg = f["series/regime"]
    check(list(reg.attrs["names"]) == C.REGIMES, "regime names %s" % list(reg.attrs["names"]))
    check(list(f["stages/regime"].attrs["names"]) == C.REGIMES, "stage regime names")
    bad = C.check_records(f, N, layout=True)
    for b in bad:
        check(False, b)
    check(np.isnan(f["series/suction"][7]) and f["series/flags"][7] == 1, "NaN suction flagged")
    check(np.isnan(f["grains/force"][9, 1, 2]) and f["series/flags"][9] == 1, "infinite force stored NaN, flagged")

    check(int(f["grains"].attrs["n_grains"]) == 3, "grains n_grains attribute")
    r = f["grains/radius"]
    check(r.shape == (3,) and r.attrs["units"] == "m" and np.allclose(r[:], [1e-3, 2e-3, 3e-3]), "grains/radius")
    for name, units in C.GRAIN_SETS.items():
        ds = f["grains/" + name]
        check(ds.shape == (N, 3, 3), "grains/%s shape %s" % (name, ds.shape))
        check(ds.attrs["units"] == units, "grains/%s units %r" % (name, ds.attrs["units"]))
        check(ds.dims[0][0].name == "/series/time", "grains/%s time scale" % name)
    for name in C.STRESS:
        ds = f["stress/" + name]
        check(ds.shape == (N, 3, 3) and ds.attrs["units"] == "Pa", "stress/%s shape/units" % name)
        check(ds.dims[0][0].name == "/series/time", "stress/%s time scale" % name)

    # /clusters: the ragged per-record cluster table (first/count per record, one row per cluster)
    cl = f["clusters"]
    for name in ("first", "count"):
        ds = cl[name]
        check(ds.shape == (N,) and ds.maxshape == (None,) and ds.chunks is not None, "clusters/%s shape" % name)
        check(ds.attrs["units"] == "1" and ds.dtype.kind == "i", "clusters/%s units/dtype" % name)
        check(len(ds.dims[0]) == 1 and ds.dims[0][0].name == "/series/time", "clusters/%s time scale" % name)
    n_rows = sum(len(C.cluster_rows(i)) for i in range(N))
    for name, (units, kind) in C.CLUSTER_COLS.items():
        ds = cl[name]
        check(ds.shape == (n_rows,) and ds.maxshape == (None,), "clusters/%s shape %s" % (name, ds.shape))
        check(ds.attrs["units"] == units, "clusters/%s units %r" % (name, ds.attrs["units"]))
        check(ds.dtype.kind == kind, "clusters/%s dtype %s" % (name, ds.dtype))
    check(list(cl["kind"].attrs["names"]) == ["liquid", "gas"], "clusters/kind names")
    n_refs = sum(len(r[3]) for i in range(N) for r in C.cluster_rows(i))
    check(cl["grains"].shape == (n_refs,) and cl["grains"].attrs["units"] == "1", "clusters/grains shape")
    # the counts agree with the series' cluster counts
    liquid = np.bincount(cl["record"][:][cl["kind"][:] == 0], minlength=N)
    check(np.array_equal(liquid, f["series/n_liquid_clusters"][:]), "clusters vs series/n_liquid_clusters")

    S = 3
    st = f["stages"]
    want_units = {"index": "1", "name": "", "step": "1", "time": "s", "volume_liquid": "m^3", "saturation": "1",
                  "suction": "Pa", "regime": "1", "flags": "1", "force": "N", "force_suction": "N",
                  "force_tension": "N"}
    for name, units in want_units.items():
        check(name in st, "stages/%s missing" % name)
        if name not in st:
            continue
        ds = st[name]
        check(ds.shape[0] == S, "stages/%s has %d rows" % (name, ds.shape[0]))
        check(ds.attrs["units"] == units, "stages/%s units %r" % (name, ds.attrs["units"]))
    check([x.decode() for x in st["name"][:]] == ["equilibrate", "condense", "evaporate"], "stage names %s"
          % st["name"][:])
    check(list(st["index"][:]) == [0, 1, 2] and list(st["step"][:]) == [1000, 2000, 3000], "stage index/step")
    check(np.allclose(st["time"][:], [0.5, 1.0, 1.5]) and np.allclose(st["volume_liquid"][:], [1e-11, 2e-11, 3e-11]),
          "stage time/volume")
    check(np.allclose(st["saturation"][:], [0.1, 0.2, 0.3]) and np.allclose(st["suction"][:], [10, 20, 30]),
          "stage saturation/suction")
    check(list(st["regime"][:]) == [1, 2, 3], "stage regime")
    for s, name in enumerate(["force", "force_suction", "force_tension"]):
        ds = st[name]
        k = np.arange(S, dtype=float)[:, None, None]
        g = np.arange(3, dtype=float)[None, :, None]
        c = np.arange(3, dtype=float)[None, None, :]
        check(ds.shape == (S, 3, 3) and np.allclose(ds[:], s * 100.0 + k + 0.01 * g + 0.001 * c),
              "stages/%s values" % name)

    spec = f["spec"]
    check(spec.asstr()[()] == '{"name": "io-demo", "scene": {}}', "spec text %r" % spec[()])
    check("D3Q19" in spec.attrs["lattice"], "spec lattice attribute")
    check(list(spec.attrs["grid"]) == [8, 6, 4] and np.isclose(spec.attrs["dx"], 1e-4), "spec grid/dx")
    prov = f["provenance"]
    for name, want in [("version", "0.1.0"), ("commit", "demo"), ("device", "cpu"), ("plan", "plan: demo"),
                       ("stability", "stable")]:
        check(prov[name].asstr()[()] == want, "provenance/%s = %r" % (name, prov[name][()]))
    check(prov["created"].asstr()[()].startswith("20"), "provenance/created")
    check(prov["hdf5_version"].asstr()[()].startswith("1."), "provenance/hdf5_version")

    check(int(f["fields"].attrs["count"]) == 2 and sorted(f["fields"].keys()) == ["0", "1"], "two snapshots")
    for k, step in [(0, 4000), (1, 8000)]:
        g = f["fields/%d" % k]
        check(int(g.attrs["step"]) == step, "fields/%d step" % k)
        check(np.isclose(g.attrs["dx"], 1e-4) and np.allclose(g.attrs["origin"], [1e-3, 2e-3, 3e-3]),
              "fields/%d dx/origin" % k)
        z, y, x = np.meshgrid(np.arange(4), np.arange(6), np.arange(8), indexing="ij")
        phi = x + 10.0 * y + 100.0 * z + 1000.0 * k
        check(g["phi"].shape == (4, 6, 8) and np.array_equal(g["phi"][:], phi), "fields/%d/phi [z][y][x]" % k)
        check(np.array_equal(g["pressure"][:], -phi) and g["pressure"].attrs["units"] == "Pa", "pressure")
        v = g["velocity"]
        check(v.shape == (4, 6, 8, 3) and v.attrs["units"] == "m/s" and
              np.array_equal(v[:], phi[..., None] + 0.25 * np.arange(3)), "fields/%d/velocity" % k)
        s = g["solid"]
        check(s.dtype == np.uint8 and np.array_equal(s[:], (x + y + z) % 2), "fields/%d/solid" % k)
        for fld in ("phi", "pressure", "velocity", "solid"):
            for a in ("step", "time", "dx", "origin"):
                check(a in g[fld].attrs, "fields/%d/%s lacks attribute %s" % (k, fld, a))

# a resume keeps the clusters of the kept records and appends after them, with no gap or duplicate
import shutil  # noqa: E402
resumed = os.path.join(d, "resumed.h5")
shutil.copy(path, resumed)
subprocess.run([demo, "resume", resumed, "12", "30"], check=True)
with h5py.File(resumed, "r") as f:
    check(f["series/seq"].shape == (30,), "resumed file holds %s records" % (f["series/seq"].shape,))
    for b in C.check_clusters(f, 30):
        check(False, "resumed " + b)
    n_rows = sum(len(C.cluster_rows(i)) for i in range(30))
    check(f["clusters/id"].shape == (n_rows,), "resumed cluster table has %d rows, want %d"
          % (f["clusters/id"].shape[0], n_rows))
    n_refs = sum(len(r[3]) for i in range(30) for r in C.cluster_rows(i))
    check(f["clusters/grains"].shape == (n_refs,), "resumed clusters/grains length")

# the plot example of docs/results.md runs on this file
src = os.environ.get("MSC_SOURCE_DIR", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
doc = open(os.path.join(src, "docs", "results.md")).read()
example = doc.split("## Reading the file (h5py)", 1)[1].split("```python", 1)[1].split("```", 1)[0]
env = dict(os.environ, MPLBACKEND="Agg")
r = subprocess.run([sys.executable, "-c", example], cwd=d, env=env, capture_output=True, text=True)
check(r.returncode == 0 and os.path.exists(os.path.join(d, "swcc.png")), "docs example failed: %s" % r.stderr[-500:])
print(r.stdout.strip())

if failures:
    print("%d failures" % len(failures))
    sys.exit(1)
print("layout ok: every documented dataset present with units and values")
