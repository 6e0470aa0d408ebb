"""Measurements on a results file for the stability suite and bench/error_vs_time (Debian's h5py/numpy).

measure(spec_path, h5_path) returns a dict of plain numbers; which ones depends on the scene:

  steps, records, max_speed_lat      last step, records, largest fluid speed over the run (cells/step)
  volume_drift                       (V_w(end) - V_w(first record)) / V_w(first record)
  laplace_rel_error                  one drop, no grains: |dp - 2 sigma/R| / (2 sigma/R), dp = -suction, R of
                                     the phi = 1/2 surface fitted to the last snapshot (with laplace_R_cells,
                                     laplace_dp_Pa, laplace_theory_Pa)
  contact_angle_deg                  one drop on the z = 0 wall: angle of the spherical cap fitted to the
                                     phi = 1/2 surface of the last snapshot (contact_angle_error_deg against the
                                     spec, wetted_fraction of the wall layer)
  stage_volume_drift, stage_force_drift   relative change of V_w and of |F| on grain 0 over the last stage
  stage0_volume_first_over_end       V_w at the first record after step 0 over V_w at the last record of the
                                     first stage (an increment applied in pieces is not all in after a window)
  grain_speed_max                    largest grain speed over the run (m/s)
  kinetic_energy_ratio               translational kinetic energy of the grains, last record / first record
"""
import json
import math

import h5py
import numpy as np


def _spec(path):
    with open(path) as f:
        return json.load(f)


def _phi_last(f):
    if "fields" not in f or len(f["fields"]) == 0:
        return None, None
    k = sorted(f["fields"], key=int)[-1]
    g = f["fields"][k]
    phi = g["phi"][:] if "phi" in g else None
    solid = g["solid"][:] if "solid" in g else None
    return phi, solid


def _width(spec, lat=None):
    """Interface width W in cells: the run's own (the lattice parameters in /spec), else the spec's, else the
    engine default 5."""
    if lat and "width_lat" in lat:
        return float(lat["width_lat"])
    return float(spec.get("numerics", {}).get("interface_width_cells", 5))


def _sphere_radius_from_phi(phi, w):
    """R of the phi = 1/2 surface of one drop: invert the tanh profile in every interface cell."""
    nz, ny, nx = phi.shape
    c = []
    for axis, n in ((2, nx), (1, ny), (0, nz)):  # periodic-aware centroid (circular mean)
        prof = phi.sum(axis=tuple(a for a in range(3) if a != axis))
        ang = 2 * math.pi * (np.arange(n) + 0.5) / n
        c.append((math.atan2((prof * np.sin(ang)).sum(), (prof * np.cos(ang)).sum()) % (2 * math.pi)) * n
                 / (2 * math.pi))
    cx, cy, cz = c
    z, y, x = np.meshgrid(np.arange(nz) + 0.5, np.arange(ny) + 0.5, np.arange(nx) + 0.5, indexing="ij")
    dx = (x - cx + nx / 2) % nx - nx / 2
    dy = (y - cy + ny / 2) % ny - ny / 2
    dz = (z - cz + nz / 2) % nz - nz / 2
    r = np.sqrt(dx * dx + dy * dy + dz * dz)
    band = (phi > 0.05) & (phi < 0.95)
    if band.sum() < 10:
        return float("nan")
    d = 0.5 * w * np.arctanh(1 - 2 * phi[band])
    wgt = phi[band] * (1 - phi[band])
    return float(((r[band] - d) * wgt).sum() / wgt.sum())


def _contact_angle(phi, solid, w):
    """Angle of the cap fitted to the top phi = 1/2 surface of a drop on the wall at the bottom (z)."""
    nz, ny, nx = phi.shape
    z_wall = 0.0
    if solid is not None:
        layers = np.where(solid.reshape(nz, -1).all(axis=1))[0]
        low = layers[layers < nz // 2]
        z_wall = float(low.max() + 1) if low.size else 0.0
    first = int(math.ceil(z_wall - 1e-9))
    wetted = float((phi[first] > 0.5).mean())
    pts = []
    for j in range(ny):
        for i in range(nx):
            col = phi[:, j, i]
            for k in range(nz - 2, first, -1):  # highest crossing from the top down
                if col[k] >= 0.5 > col[k + 1]:
                    zc = k + 0.5 + (col[k] - 0.5) / (col[k] - col[k + 1])
                    if zc > z_wall + 0.5 * w:
                        pts.append((i + 0.5, j + 0.5, zc))
                    break
    out = {"wetted_fraction": wetted}
    if wetted > 0.95:  # a film over the whole wall: no cap, complete wetting
        out["contact_angle_deg"] = 0.0
        return out
    if len(pts) < 10:
        return out
    p = np.array(pts)
    a = np.column_stack([2 * p[:, 0], 2 * p[:, 1], 2 * p[:, 2], np.ones(len(p))])
    b = (p * p).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    xc, yc, zc, d = sol
    rs = math.sqrt(d + xc * xc + yc * yc + zc * zc)
    cos_t = max(-1.0, min(1.0, -(zc - z_wall) / rs))
    out["contact_angle_deg"] = math.degrees(math.acos(cos_t))
    out["cap_radius_cells"] = rs
    out["cap_centre_height_cells"] = zc - z_wall
    return out


def _stage_rows(f):
    st = f["series/stage"][:]
    return np.where(st == st[-1])[0]


def measure(spec_path, h5_path):
    spec = _spec(spec_path)
    scene = spec["scene"]
    m = {}
    with h5py.File(h5_path, "r") as f:
        lat = json.loads(f["spec"].attrs["lattice"])
        s = f["series"]
        if "step" not in s or s["step"].shape[0] == 0:
            return m
        m["steps"] = int(s["step"][-1])
        m["records"] = int(s["step"].shape[0])
        vs = lat.get("velocity_scale_si") or float("nan")
        if "max_velocity" in s and vs == vs and vs > 0:
            u = s["max_velocity"][:]
            m["max_speed_lat"] = float(np.nanmax(u)) / vs if np.isfinite(u).any() else float("nan")
        v = s["volume_liquid"][:] if "volume_liquid" in s else None
        if v is not None and np.isfinite(v[0]) and v[0] > 0:
            m["volume_drift"] = float((v[-1] - v[0]) / v[0])
        if v is not None and "stage" in s:
            first = np.flatnonzero((s["stage"][:] == s["stage"][0]) & (s["step"][:] > 0))
            if len(first) and v[first[-1]] > 0:
                m["stage0_volume_first_over_end"] = float(v[first[0]] / v[first[-1]])
        rows = _stage_rows(f)
        if v is not None and len(rows) > 1 and v[rows[0]] > 0:
            m["stage_volume_drift"] = float((v[rows[-1]] - v[rows[0]]) / v[rows[0]])
        grains = f["grains"]
        if "force" in grains and len(rows) > 1:
            fz = grains["force"][:, 0, :]
            f0, f1 = np.linalg.norm(fz[rows[0]]), np.linalg.norm(fz[rows[-1]])
            if f0 > 0:
                m["stage_force_drift"] = float((f1 - f0) / f0)
            m["force_grain0_N"] = float(fz[rows[-1], 0])
        if "velocity" in grains:
            gv = np.linalg.norm(grains["velocity"][:], axis=2)
            m["grain_speed_max"] = float(np.nanmax(gv))
            r3 = grains["radius"][:] ** 3
            ke = (gv * gv * r3[None, :]).sum(axis=1)
            if ke[0] > 0:
                m["kinetic_energy_ratio"] = float(ke[-1] / ke[0])
        phi, solid = _phi_last(f)
        if phi is not None:
            m["phi_min"] = float(np.nanmin(phi))
            m["phi_max"] = float(np.nanmax(phi))
        drops = scene.get("water", {}).get("droplets", [])
        bnd = scene["domain"].get("boundary", "periodic")
        bnd = [bnd] * 3 if isinstance(bnd, str) else bnd
        # a drop on the z = 0 wall needs room across the wall only: a cap of theta <= 90 deg is lower than
        # its radius, so the box may be shorter than 2 R along z (the sessile scenes of bench/error_vs_time)
        size = scene["domain"]["size"]
        across = size[:2] if bnd[2] == "wall" else size
        fits = len(drops) == 1 and 2 * drops[0]["radius"] < min(across)
        if phi is not None and fits and not scene.get("grains") and np.isfinite(phi).all():
            w = _width(spec, lat)
            sigma = scene["fluids"]["surface_tension"]
            if all(b == "periodic" for b in bnd) and not scene.get("walls"):
                r_cells = _sphere_radius_from_phi(phi, w)
                dp = -float(s["suction"][-1])
                theory = 2 * sigma / (r_cells * lat["dx_si"])
                m["laplace_R_cells"] = r_cells
                m["laplace_dp_Pa"] = dp
                m["laplace_theory_Pa"] = theory
                m["laplace_rel_error"] = abs(dp - theory) / theory
            elif bnd[2] == "wall":
                m.update(_contact_angle(phi, solid, w))
                if "contact_angle_deg" in m:
                    m["contact_angle_error_deg"] = abs(m["contact_angle_deg"] - scene.get("contact_angle_deg", 90))
    return m
