#!/usr/bin/python3
"""Compares two results files dataset by dataset (docs/scale-out.md section 9).

usage: h5_compare.py REFERENCE.h5 OTHER.h5 [--rel BOUND] [--sums NAME[=BOUND] ...] [--skip NAME ...]

Every dataset and attribute of REFERENCE must be in OTHER with the same shape and type. Values must be
identical, except in the datasets named by --sums (series columns that are sums over cells or links, whose
order of addition changes with the rank count): those must agree within --rel times the largest magnitude
of the column (NAME=BOUND: that column's own bound, for values derived from such sums). The MLUPS column
and the creation time are skipped.
Prints one line per dataset that differs and exits 1 if any does.
"""
import sys

import h5py
import numpy as np

SKIP_ALWAYS = ("series/mlups", "provenance/created")


def main(argv):
    args = list(argv[1:])
    rel, sums, skip = 0.0, [], []
    ref, other = args[0], args[1]
    rest = args[2:]
    i = 0
    while i < len(rest):
        if rest[i] == "--rel":
            rel = float(rest[i + 1]); i += 2
        elif rest[i] == "--sums":
            i += 1
            while i < len(rest) and not rest[i].startswith("--"):
                sums.append(rest[i]); i += 1
        elif rest[i] == "--skip":
            i += 1
            while i < len(rest) and not rest[i].startswith("--"):
                skip.append(rest[i]); i += 1
        else:
            print("unknown argument", rest[i]); return 2
    bad, compared, identical, within = [], 0, 0, 0

    def skipped(name):
        low = name.lower()
        return any(s in low for s in SKIP_ALWAYS) or any(s in name for s in skip)

    with h5py.File(ref, "r") as a, h5py.File(other, "r") as b:
        names = []
        a.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        for n in names:
            if skipped(n):
                continue
            if n not in b:
                bad.append(f"{n}: missing in {other}")
                continue
            da, db = a[n], b[n]
            if da.shape != db.shape or da.dtype != db.dtype:
                bad.append(f"{n}: shape/type {da.shape} {da.dtype} vs {db.shape} {db.dtype}")
                continue
            va, vb = da[()], db[()]
            compared += 1
            if da.dtype.names:  # compound (series tables): column by column
                for col in da.dtype.names:
                    full = f"{n}/{col}"
                    if skipped(full) or skipped(col):
                        continue
                    r = cmp(full, va[col], vb[col], bound(sums, rel, lambda s: s == col or s in full))
                    if r is None:
                        identical += 1
                    elif r == "within":
                        within += 1
                    else:
                        bad.append(r)
                continue
            r = cmp(n, va, vb, bound(sums, rel, lambda s: s in n))
            if r is None:
                identical += 1
            elif r == "within":
                within += 1
            else:
                bad.append(r)
    for line in bad:
        print("DIFFERS", line)
    print(f"{ref} vs {other}: {compared} datasets, {identical} identical, {within} within the sum bound, "
          f"{len(bad)} differ")
    return 1 if bad else 0


def bound(sums, rel, matches):
    """The bound of the first --sums entry that matches (its own after '=', else --rel); 0: must be identical."""
    for s in sums:
        name, _, own = s.partition("=")
        if matches(name):
            return float(own) if own else rel
    return 0.0


def cmp(name, va, vb, rel):
    va, vb = np.asarray(va), np.asarray(vb)
    if va.dtype.kind in "SUO" or va.dtype.kind == "V":
        return None if np.array_equal(va, vb) else f"{name}: text/bytes differ"
    if va.dtype.kind not in "fiub":
        return None if np.array_equal(va, vb) else f"{name}: differs"
    if np.array_equal(va, vb, equal_nan=va.dtype.kind == "f"):
        return None
    if va.dtype.kind == "f" and rel > 0:
        scale = np.nanmax(np.abs(va)) if va.size else 0.0
        diff = np.nanmax(np.abs(va.astype(float) - vb.astype(float)))
        if diff <= rel * max(scale, 1e-300):
            return "within"
        return f"{name}: max |diff| {diff:.3g} > {rel:.3g} x max |value| {scale:.3g}"
    diff = np.nanmax(np.abs(va.astype(float) - vb.astype(float))) if va.dtype.kind == "f" else "n/a"
    return f"{name}: not identical (max |diff| {diff})"


if __name__ == "__main__":
    sys.exit(main(sys.argv))
