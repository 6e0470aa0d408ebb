"""Shared by the io_*.py tests: the values io_writer_demo writes, recomputed, and checks of one record.

Run with Debian's /usr/bin/python3 (h5py, numpy)."""
import os
import sys

import numpy as np

NG = 3
SERIES = {
    # name: (units, dtype kind)
    "time": ("s", "f"), "step": ("1", "i"), "stage": ("1", "i"), "volume_liquid": ("m^3", "f"),
    "saturation": ("1", "f"), "water_content": ("1", "f"), "suction": ("Pa", "f"), "p_cap": ("Pa", "f"),
    "chi": ("1", "f"), "residual": ("1", "f"), "max_velocity": ("m/s", "f"), "mlups": ("1e6/s", "f"),
    "n_liquid_clusters": ("1", "i"), "n_gas_clusters": ("1", "i"), "regime": ("1", "i"), "seq": ("1", "i"),
    "flags": ("1", "u"),
}
GRAIN_SETS = {"position": "m", "velocity": "m/s", "force": "N", "force_suction": "N", "force_tension": "N",
              "torque": "N m"}
GRAIN_SET_ORDER = ["position", "velocity", "force", "force_suction", "force_tension", "torque"]
STRESS = ["total", "contact", "capillary"]
REGIMES = ["dry", "pendular", "funicular", "capillary", "saturated"]


def series_value(name, i):
    i = np.asarray(i, dtype=np.int64)
    fi = i.astype(np.float64)
    return {
        "time": 1e-3 * fi, "step": 200 * i, "stage": i // 17, "volume_liquid": 1e-11 * (fi + 1),
        "saturation": fi / 100.0, "water_content": fi / 200.0, "suction": 100.0 + fi, "p_cap": 50.0 + fi,
        "chi": (50.0 + fi) / (100.0 + fi), "residual": 1.0 / (fi + 1), "max_velocity": 1e-4 * fi,
        "mlups": 10.0 + fi, "n_liquid_clusters": i % 5, "n_gas_clusters": np.ones_like(i), "regime": i % 5,
        "seq": i, "flags": np.zeros_like(i),
    }[name]


def grain_value(set_index, i, g, c):
    return set_index * 1000.0 + i + 0.01 * g + 0.001 * c


def grain_block(set_index, rows):
    """(len(rows), NG, 3) expected values."""
    r = np.asarray(rows, dtype=np.float64)[:, None, None]
    g = np.arange(NG, dtype=np.float64)[None, :, None]
    c = np.arange(3, dtype=np.float64)[None, None, :]
    return set_index * 1000.0 + r + 0.01 * g + 0.001 * c


def stress_block(kind, rows):
    r = np.asarray(rows, dtype=np.float64)[:, None, None]
    a = np.arange(3, dtype=np.float64)[None, :, None]
    b = np.arange(3, dtype=np.float64)[None, None, :]
    return kind * 100.0 + r + 0.1 * a + 0.01 * b


def check_records(f, n, layout=False):
    """Every series / grain / stress dataset holds at least n rows whose values are the demo's formulas
    (layout: as written by `io_writer_demo layout`, whose record 7 has a NaN suction and record 9 an infinite
    force on grain 1, z: both stored as NaN with flags bit 0 set). Returns a list of problems."""
    bad = []
    rows = np.arange(n)
    for name in SERIES:
        d = f["series/" + name]
        if d.shape[0] < n:
            bad.append("series/%s has %d rows < %d" % (name, d.shape[0], n))
            continue
        got = d[:n]
        want = series_value(name, rows).astype(np.float64)
        if layout and name == "suction" and n > 7:
            want[7] = np.nan
        if layout and name == "flags":
            want[[7, 9]] = 1
        if not np.allclose(got, want, rtol=1e-12, atol=0, equal_nan=True):
            bad.append("series/%s values differ: %s vs %s" % (name, got[:5], want[:5]))
    for s, name in enumerate(GRAIN_SET_ORDER):
        d = f["grains/" + name]
        if d.shape[0] < n or d.shape[1:] != (NG, 3):
            bad.append("grains/%s shape %s" % (name, d.shape))
            continue
        want = grain_block(s, rows)
        if layout and name == "force" and n > 9:
            want[9, 1, 2] = np.nan
        if not np.allclose(d[:n], want, rtol=1e-12, atol=0, equal_nan=True):
            bad.append("grains/%s values differ" % name)
    for k, name in enumerate(STRESS):
        d = f["stress/" + name]
        if d.shape[0] < n or d.shape[1:] != (3, 3):
            bad.append("stress/%s shape %s" % (name, d.shape))
            continue
        if not np.allclose(d[:n], stress_block(k, rows), rtol=1e-12, atol=0):
            bad.append("stress/%s values differ" % name)
    bad += check_clusters(f, n)
    return bad


CLUSTER_CELL = 1e-12  # m^3 per cell in io_writer_demo
CLUSTER_COLS = {  # name: (units, dtype kind)
    "record": ("1", "i"), "kind": ("1", "i"), "id": ("1", "i"), "volume": ("m^3", "f"), "n_grains": ("1", "i"),
    "grains_first": ("1", "i"), "spans": ("1", "u"), "touches_boundary": ("1", "u"),
}


def cluster_rows(i):
    """Record i's clusters as io_writer_demo writes them: (kind, id, volume m^3, grains, spans, touches)."""
    rows = []
    for l in range(i % 5):
        rows.append((0, l, (10.0 * (l + 1) + i) * CLUSTER_CELL, list(range(l % 3 + 1)), l & 3, l % 2))
    rows.append((1, 0, (1000.0 + i) * CLUSTER_CELL, [0, 1, 2], 7, 0))
    return rows


def check_clusters(f, n):
    """The /clusters ragged table of the first n records equals cluster_rows, read the documented way
    (first/count per record, grains_first/n_grains per cluster). Returns a list of problems."""
    bad = []
    c = f["clusters"]
    first, count = c["first"], c["count"]
    if first.shape[0] < n or count.shape[0] < n:
        return ["clusters/first,count have %d,%d rows < %d" % (first.shape[0], count.shape[0], n)]
    first, count = first[:n], count[:n]
    cols = {k: c[k][:] for k in CLUSTER_COLS}
    grains = c["grains"][:]
    at = 0
    for i in range(n):
        want = cluster_rows(i)
        if first[i] != at or count[i] != len(want):
            bad.append("clusters: record %d first/count %d/%d, want %d/%d" % (i, first[i], count[i], at, len(want)))
            return bad
        for j, (kind, cid, vol, gr, spans, touch) in enumerate(want):
            k = first[i] + j
            got_gr = list(grains[cols["grains_first"][k]:cols["grains_first"][k] + cols["n_grains"][k]])
            got = (int(cols["record"][k]), int(cols["kind"][k]), int(cols["id"][k]), got_gr,
                   int(cols["spans"][k]), int(cols["touches_boundary"][k]))
            if got != (i, kind, cid, gr, spans, touch) or not np.isclose(cols["volume"][k], vol, rtol=1e-12, atol=0):
                bad.append("clusters: record %d cluster %d is %s vol %g, want %s vol %g"
                           % (i, j, got, cols["volume"][k], (i, kind, cid, gr, spans, touch), vol))
                return bad
        at += len(want)
    return bad


def demo_path():
    if len(sys.argv) < 2 or not os.access(sys.argv[1], os.X_OK):
        print("usage: %s PATH/TO/io_writer_demo" % sys.argv[0])
        sys.exit(2)
    return sys.argv[1]


def workdir(name):
    d = os.path.join(os.getcwd(), name)
    os.makedirs(d, exist_ok=True)
    for x in os.listdir(d):
        os.unlink(os.path.join(d, x))
    return d
