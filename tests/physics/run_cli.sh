#!/usr/bin/env bash
# End to end through the offline runner (label physics):
#  1. `meniscus run` on a tiny doublet writes a complete results file (h5py checks names, units, stage rows);
#  2. SIGTERM with --checkpoint stops resumable; --resume finishes; the series equal an uninterrupted run's
#     bit for bit (the CPU backend's restore is bit-identical: docs/results.md);
#  3. kill -9 mid-run leaves a file that opens and holds every record flushed before the kill;
#  and the file's run_status attribute says succeeded / suspended / running (killed) in the three cases.
set -euo pipefail
cli=$MSC_BUILD_DIR/meniscus
spec=$MSC_SOURCE_DIR/tests/physics/specs/tiny-doublet.json
py=${MSC_PYTHON:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=2

"$cli" validate "$spec" >"$work/validate.txt"
grep -q "stable: the spec would run" "$work/validate.txt"

"$cli" run "$spec" -o "$work/full.h5" --quiet
"$py" - "$work/full.h5" <<'PY'
import sys, json, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
for name in ["time", "step", "stage", "volume_liquid", "saturation", "water_content", "suction", "residual"]:
    d = f["/series/" + name]
    assert "units" in d.attrs, name + " has no units"
    assert d.shape[0] >= 3, (name, d.shape)
n = f["/series/step"].shape[0]
assert f["/grains/force"].shape == (n, 2, 3), f["/grains/force"].shape
st = f["/stages"]
assert st["force"].shape[0] == 3, st["force"].shape  # equilibrate + 2 condense increments
fx = st["force"][:, :, 0]
# an attractive bridge pulls grain 0 towards +x and grain 1 towards -x (DESIGN 5a sign convention)
assert (fx[:, 0] > 0).all() and (fx[:, 1] < 0).all(), fx
v = st["volume_liquid"][:]
assert v[2] > v[0], v
spec = f["/spec"]
text = spec[()] if isinstance(spec, h5py.Dataset) else spec.attrs["json"]
json.loads(text if isinstance(text, str) else text.decode())
assert len(f["/fields"]) == 3, list(f["/fields"])
# io_stab: /clusters holds each record's clusters (docs/results.md): the counts match the series, every
# record has one liquid cluster (the bridge) touching both grains
c = f["/clusters"]
assert np.array_equal(c["count"][:], f["/series/n_liquid_clusters"][:] + f["/series/n_gas_clusters"][:])
assert np.array_equal(c["first"][1:], np.cumsum(c["count"][:])[:-1]) and c["first"][0] == 0
kind, rec = c["kind"][:], c["record"][:]
assert np.array_equal(np.bincount(rec[kind == 0], minlength=n), f["/series/n_liquid_clusters"][:])
k = c["first"][n - 1]
g0 = c["grains_first"][k]
assert kind[k] == 0 and list(c["grains"][g0:g0 + c["n_grains"][k]]) == [0, 1], (kind[k], c["n_grains"][k])
assert 0 < c["volume"][k] <= f["/series/volume_liquid"][n - 1], c["volume"][k]
assert f.attrs["run_status"] == "succeeded" and f.attrs["run_message"] == "", dict(f.attrs)
print("full run: %d records, stage forces on grain 0: %s N" % (n, fx[:, 0]))
PY

# checkpoint-and-stop on SIGTERM, then resume; compare with the uninterrupted run
"$cli" run "$spec" -o "$work/parts.h5" --quiet --checkpoint "$work/ck.h5" --checkpoint-every 1e9 &
pid=$!
for _ in $(seq 200); do
  [ -f "$work/parts.h5" ] && "$py" -c "import h5py,sys; f=h5py.File(sys.argv[1],'r'); sys.exit(0 if f['/series/step'].shape[0] >= 6 else 1)" "$work/parts.h5" 2>/dev/null && break
  sleep 0.1
done
kill -TERM $pid
set +e
wait $pid
rc=$?
set -e
[ $rc -ne 0 ] || { echo "the run finished before SIGTERM reached it: make the spec longer"; exit 1; }
[ -f "$work/ck.h5" ] || { echo "no checkpoint after SIGTERM"; exit 1; }
"$py" -c "import h5py,sys; s=h5py.File(sys.argv[1],'r').attrs['run_status']; sys.exit(0 if s == 'suspended' else 'run_status %s after the stop' % s)" "$work/parts.h5"
"$cli" run "$spec" -o "$work/parts.h5" --quiet --checkpoint "$work/ck.h5" --resume
"$py" - "$work/full.h5" "$work/parts.h5" <<'PY'
import sys, h5py, numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
for name in ["step", "volume_liquid", "suction", "residual", "saturation"]:
    x, y = a["/series/" + name][:], b["/series/" + name][:]
    assert x.shape == y.shape, (name, x.shape, y.shape)
    assert np.array_equal(x, y, equal_nan=True), (name, np.nanmax(np.abs(x - y)))
assert np.array_equal(a["/grains/force"][:], b["/grains/force"][:])
# io_stab: every record, stage and cluster dataset bit for bit (mlups is wall-clock throughput)
for group in ["series", "grains", "stress", "stages", "clusters"]:
    for name in a[group]:
        if name == "mlups" or not isinstance(a[group][name], h5py.Dataset):
            continue
        x, y = a[group][name][:], b[group][name][:]
        assert x.shape == y.shape, (group, name, x.shape, y.shape)
        same = np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f" else np.array_equal(x, y)
        assert same, (group, name)
assert np.array_equal(a["/series/seq"][:], np.arange(a["/series/seq"].shape[0]))
assert np.array_equal(b["/series/seq"][:], np.arange(b["/series/seq"].shape[0]))
assert b.attrs["run_status"] == "succeeded", b.attrs["run_status"]
print("resumed run equals the uninterrupted one bit for bit (%d records)" % a["/series/step"].shape[0])
PY

# kill -9 mid-run
"$cli" run "$spec" -o "$work/killed.h5" --quiet &
pid=$!
for _ in $(seq 200); do
  [ -f "$work/killed.h5" ] && "$py" -c "import h5py,sys; f=h5py.File(sys.argv[1],'r'); sys.exit(0 if f['/series/step'].shape[0] >= 4 else 1)" "$work/killed.h5" 2>/dev/null && break
  sleep 0.1
done
kill -9 $pid
wait $pid 2>/dev/null || true
"$py" - "$work/killed.h5" <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
n = f["/series/step"].shape[0]
assert n >= 4, n
assert np.array_equal(f["/series/seq"][:], np.arange(n))
assert f.attrs["run_status"] == "running", f.attrs["run_status"]  # killed: never said how it ended
print("after kill -9 the file opens with %d records" % n)
PY
echo "3 passed, 0 failed"
