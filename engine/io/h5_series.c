/* The results layout (docs/results.md): creating it, reopening it for a resume (with truncation), and
 * appending records and stage results. Runs in the file's writer thread only. */
#include <inttypes.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <hdf5_hl.h>

#include "io/h5_internal.h"

#define REC(f) offsetof(msc_record, f)
#define STG(f) offsetof(msc_stage_result, f)

const msc_column msc_series_columns[MSC_N_SERIES] = {
    {"time", MSC_COL_F64, REC(time), "s", "simulated physical time of the record"},
    {"step", MSC_COL_I64, REC(step), "1", "lattice (or DEM) step of the record"},
    {"stage", MSC_COL_I32, REC(stage_index), "1", "index of the protocol stage (see /stages/name)"},
    {"volume_liquid", MSC_COL_F64, REC(volume_liquid), "m^3", "liquid volume V_w"},
    {"saturation", MSC_COL_F64, REC(saturation), "1",
     "degree of saturation S_r = V_w / V_void, V_void the fluid volume of the sample region (attributes)"},
    {"water_content", MSC_COL_F64, REC(water_content), "1",
     "volumetric water content theta_w = V_w / V_total, V_total the sample region's volume (attributes)"},
    {"suction", MSC_COL_F64, REC(suction), "Pa",
     "matric suction p_gas - p_liquid, volume-weighted over clusters"},
    {"p_cap", MSC_COL_F64, REC(p_cap), "Pa", "mean capillary stress tr(sigma_cap)/3"},
    {"chi", MSC_COL_F64, REC(chi), "1", "Bishop parameter p_cap / suction"},
    {"residual", MSC_COL_F64, REC(residual), "1",
     "convergence residual of the stage (relative change per 200 steps)"},
    {"max_velocity", MSC_COL_F64, REC(max_velocity), "m/s", "largest fluid speed"},
    {"mlups", MSC_COL_F64, REC(mlups), "1e6/s",
     "million lattice cell updates per second since the last record"},
    {"n_liquid_clusters", MSC_COL_I32, REC(n_liquid_clusters), "1", "connected liquid clusters"},
    {"n_gas_clusters", MSC_COL_I32, REC(n_gas_clusters), "1", "connected gas clusters"},
    {"regime", MSC_COL_REGIME, REC(regime), "1", "liquid regime, an index into the attribute names"},
    {"seq", MSC_COL_I64, REC(seq), "1", "record number 0, 1, 2 ... (equals the row index)"},
    {"flags", MSC_COL_U32, REC(flags), "1", "bit 0: a non-finite value in this record was written as NaN"},
};

const msc_column msc_stage_columns[MSC_N_STAGE_COLS] = {
    {"index", MSC_COL_I32, STG(index), "1", "index of the protocol stage"},
    {"step", MSC_COL_I64, STG(step), "1", "step at the end of the stage"},
    {"time", MSC_COL_F64, STG(time), "s", "physical time at the end of the stage"},
    {"volume_liquid", MSC_COL_F64, STG(volume_liquid), "m^3", "liquid volume at the end of the stage"},
    {"saturation", MSC_COL_F64, STG(saturation), "1",
     "degree of saturation at the end of the stage, over the sample region (attributes)"},
    {"suction", MSC_COL_F64, STG(suction), "Pa", "suction at the end of the stage"},
    {"regime", MSC_COL_REGIME, STG(regime), "1", "liquid regime at the end of the stage, index into names"},
};

const char *const msc_grain_set_names[MSC_N_GRAIN_SETS] = {"position",      "velocity",      "force",
                                                           "force_suction", "force_tension", "torque"};
static const char *const grain_units[MSC_N_GRAIN_SETS] = {"m", "m/s", "N", "N", "N", "N m"};
static const char *const grain_desc[MSC_N_GRAIN_SETS] = {
    "grain centre, global frame",
    "grain velocity",
    "total force of the fluid on the grain, global frame",
    "pressure part of the fluid force",
    "surface-tension part of the fluid force (total - pressure - viscous)",
    "torque of the fluid on the grain about its centre",
};
const char *const msc_stress_names[MSC_N_STRESS] = {"total", "contact", "capillary"};
static const char *const stress_desc[MSC_N_STRESS] = {
    "total stress tensor of the granular assembly, row-major",
    "contact (DEM) part of the stress tensor",
    "capillary part of the stress tensor",
};
static const char *const stage_force_names[MSC_N_STAGE_FORCES] = {"force", "force_suction", "force_tension",
                                                                  "torque"};
const char *const msc_regime_names_h5[5] = {"dry", "pendular", "funicular", "capillary", "saturated"};

static hid_t col_ftype(msc_col_type t) {
  switch (t) {
  case MSC_COL_F64:
    return H5T_IEEE_F64LE;
  case MSC_COL_I64:
    return H5T_STD_I64LE;
  case MSC_COL_U32:
    return H5T_STD_U32LE;
  default:
    return H5T_STD_I32LE;
  }
}

/* ~64 KiB chunks along the record axis: few chunks (so the chunk index rarely restructures, see
 * ISTORE_K) without rewriting much more than the new row at each flush. */
static hsize_t grain_chunk(int n) {
  hsize_t c = 8192 / (3 * (hsize_t)n);
  return c ? c : 1;
}

/* Half the fan-out of the (v1 B-tree) chunk index: 512 chunks per node instead of 64, so node splits, the
 * only index update that rewrites existing nodes (and the one a kill -9 inside a flush could tear), are rare.
 */
enum { ISTORE_K = 256 };

static hid_t name_type(void) {
  hid_t t = H5Tcopy(H5T_C_S1);
  if (t < 0) return -1;
  if (H5Tset_size(t, 64) < 0 || H5Tset_strpad(t, H5T_STR_NULLPAD) < 0 || H5Tset_cset(t, H5T_CSET_UTF8) < 0) {
    H5Tclose(t);
    return -1;
  }
  return t;
}

static void iso_now(char *buf, size_t n) {
  time_t t = time(NULL);
  struct tm tm;
  if (!gmtime_r(&t, &tm) || !strftime(buf, n, "%Y-%m-%dT%H:%M:%SZ", &tm)) snprintf(buf, n, "unknown");
}

static int attach_time(hid_t time_ds, hid_t ds, msc_error *err) {
  MSC_H5(H5DSattach_scale(ds, time_ds, 0), "attaching the time scale");
  return 0;
}

static hid_t make_group(hid_t loc, const char *name, const char *description, msc_error *err) {
  hid_t g = H5Gcreate2(loc, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) return msc_h5_fail(err, "H5Gcreate2", "group %s", name);
  if (msc_h5_attr_str(g, "description", description, err)) {
    H5Gclose(g);
    return -1;
  }
  return g;
}

static int create_meta(hid_t file, const msc_h5_meta *m, msc_error *err) {
  if (msc_h5_attr_str(file, "format", "meniscus-results", err)) return -1;
  int64_t fv = MSC_H5_FORMAT_VERSION;
  if (msc_h5_attr_i64(file, "format_version", &fv, -1, err)) return -1;
  if (msc_h5_text_dataset(file, "spec", m->spec_json, "the submitted job spec (JSON text)", err)) return -1;
  hid_t spec = H5Dopen2(file, "spec", H5P_DEFAULT);
  if (spec < 0) return msc_h5_fail(err, "H5Dopen2", "/spec");
  int64_t grid[3] = {m->grid[0], m->grid[1], m->grid[2]};
  double dx = m->dx;
  int rc = msc_h5_attr_str(spec, "lattice", m->lattice_json ? m->lattice_json : "{}", err);
  if (!rc) rc = msc_h5_attr_i64(spec, "grid", grid, 3, err);
  if (!rc) rc = msc_h5_attr_f64(spec, "dx", &dx, -1, err);
  if (!rc) rc = msc_h5_attr_f64(spec, "origin", m->origin, 3, err);
  H5Dclose(spec);
  if (rc) return -1;
  hid_t prov = make_group(file, "provenance", "software, device and plan that produced this file", err);
  if (prov < 0) return -1;
  char created[40];
  iso_now(created, sizeof created);
  unsigned maj = 0, min = 0, rel = 0;
  H5get_libversion(&maj, &min, &rel);
  char h5ver[32];
  snprintf(h5ver, sizeof h5ver, "%u.%u.%u", maj, min, rel);
  const char *names[] = {"version", "commit", "device", "plan", "stability", "created", "hdf5_version"};
  const char *texts[] = {m->version, m->commit, m->device, m->plan_text, m->stability_text, created, h5ver};
  const char *descs[] = {"meniscus version",
                         "source commit",
                         "device the run used",
                         "the plan (msc_plan_describe)",
                         "the stability report",
                         "creation time (UTC, ISO 8601)",
                         "HDF5 library version of the writer"};
  for (int i = 0; i < 7 && !rc; i++) rc = msc_h5_text_dataset(prov, names[i], texts[i], descs[i], err);
  H5Gclose(prov);
  return rc;
}

/* The sample region a degree of saturation or water content is taken over (docs/observables.md), on its
 * dataset: region (the rule), region_lo / region_hi (m, the box), region_cells (its volume in cells). */
static int region_attrs(hid_t ds, const msc_h5_meta *m, msc_error *err) {
  if (!m->saturation_rule) return 0;
  if (msc_h5_attr_str(ds, "region", m->saturation_rule, err)) return -1;
  if (msc_h5_attr_f64(ds, "region_lo", m->saturation_lo, 3, err)) return -1;
  if (msc_h5_attr_f64(ds, "region_hi", m->saturation_hi, 3, err)) return -1;
  return msc_h5_attr_f64(ds, "region_cells", &m->saturation_cells, -1, err);
}

static bool over_region(const char *column) {
  return strcmp(column, "saturation") == 0 || strcmp(column, "water_content") == 0;
}

int msc_h5w_create_layout(msc_h5_writer *w, const msc_h5_meta *m, msc_error *err) {
  hid_t fapl = msc_h5_fapl(err);
  if (fapl < 0) return -1;
  hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
  if (fcpl < 0 || H5Pset_istore_k(fcpl, ISTORE_K) < 0) {
    msc_h5_fail(err, "H5Pset_istore_k", "file creation properties");
    if (fcpl >= 0) H5Pclose(fcpl);
    H5Pclose(fapl);
    return -1;
  }
  w->file = H5Fcreate(w->path, H5F_ACC_TRUNC, fcpl, fapl);
  msc_h5_close_keep(H5Pclose, fcpl);
  msc_h5_close_keep(H5Pclose, fapl);
  if (w->file < 0) return msc_h5_fail(err, "H5Fcreate", "creating");
  if (create_meta(w->file, m, err)) return -1;
  w->n_grains = m->n_grains;
  int n = m->n_grains;

  hid_t g = make_group(w->file, "series", "one value per record, appended as the run goes", err);
  if (g < 0) return -1;
  for (int i = 0; i < MSC_N_SERIES; i++) {
    const msc_column *c = &msc_series_columns[i];
    w->series[i] =
        msc_h5_append_dataset(g, c->name, col_ftype(c->type), 1, NULL, 512, c->units, c->description, err);
    if (w->series[i] < 0) {
      H5Gclose(g);
      return -1;
    }
    if (c->type == MSC_COL_REGIME && msc_h5_attr_strs(w->series[i], "names", msc_regime_names_h5, 5, err)) {
      H5Gclose(g);
      return -1;
    }
    if (over_region(c->name) && region_attrs(w->series[i], m, err)) {
      H5Gclose(g);
      return -1;
    }
  }
  H5Gclose(g);
  hid_t tds = w->series[0];
  MSC_H5(H5DSset_scale(tds, "time"), "making /series/time a dimension scale");
  for (int i = 1; i < MSC_N_SERIES; i++)
    if (attach_time(tds, w->series[i], err)) return -1;

  if (msc_h5w_create_clusters(w, tds, err)) return -1;

  g = make_group(w->file, "grains", "per-grain data, grains numbered in spec order", err);
  if (g < 0) return -1;
  int64_t ng = n;
  if (msc_h5_attr_i64(g, "n_grains", &ng, -1, err)) {
    H5Gclose(g);
    return -1;
  }
  if (n > 0) {
    hsize_t dim = (hsize_t)n;
    hid_t space = H5Screate_simple(1, &dim, NULL);
    if (space < 0) {
      msc_h5_fail(err, "H5Screate_simple", "/grains/radius");
      H5Gclose(g);
      return -1;
    }
    w->radius = H5Dcreate2(g, "radius", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    msc_h5_close_keep(H5Sclose, space);
    if (w->radius < 0) {
      msc_h5_fail(err, "H5Dcreate2", "/grains/radius");
      H5Gclose(g);
      return -1;
    }
    if (msc_h5_describe(w->radius, "m", "grain radius", err)) {
      H5Gclose(g);
      return -1;
    }
    double *r = malloc((size_t)n * sizeof *r);
    if (!r) {
      H5Gclose(g);
      return msc_error_set(err, "", "out of memory");
    }
    for (int i = 0; i < n; i++)
      r[i] = m->grain_radius && isfinite(m->grain_radius[i]) ? m->grain_radius[i] : NAN;
    herr_t st = H5Dwrite(w->radius, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, r);
    free(r);
    if (st < 0) {
      msc_h5_fail(err, "H5Dwrite", "/grains/radius");
      H5Gclose(g);
      return -1;
    }
    w->radius_written = m->grain_radius != NULL;
    hsize_t rest[2] = {(hsize_t)n, 3};
    for (int s = 0; s < MSC_N_GRAIN_SETS; s++) {
      w->grains[s] = msc_h5_append_dataset(g, msc_grain_set_names[s], H5T_IEEE_F64LE, 3, rest, grain_chunk(n),
                                           grain_units[s], grain_desc[s], err);
      if (w->grains[s] < 0 || attach_time(tds, w->grains[s], err)) {
        H5Gclose(g);
        return -1;
      }
    }
  }
  H5Gclose(g);

  g = make_group(w->file, "stress", "stress tensors (record, 3, 3), row-major, Pa", err);
  if (g < 0) return -1;
  hsize_t rest33[2] = {3, 3};
  for (int s = 0; s < MSC_N_STRESS; s++) {
    w->stress[s] = msc_h5_append_dataset(g, msc_stress_names[s], H5T_IEEE_F64LE, 3, rest33, 256, "Pa",
                                         stress_desc[s], err);
    if (w->stress[s] < 0 || attach_time(tds, w->stress[s], err)) {
      H5Gclose(g);
      return -1;
    }
  }
  H5Gclose(g);

  g = make_group(w->file, "stages", "values at the end of each protocol stage (equilibrium values)", err);
  if (g < 0) return -1;
  for (int i = 0; i < MSC_N_STAGE_COLS; i++) {
    const msc_column *c = &msc_stage_columns[i];
    w->stage_scalar[i] =
        msc_h5_append_dataset(g, c->name, col_ftype(c->type), 1, NULL, 64, c->units, c->description, err);
    if (w->stage_scalar[i] < 0 ||
        (c->type == MSC_COL_REGIME &&
         msc_h5_attr_strs(w->stage_scalar[i], "names", msc_regime_names_h5, 5, err)) ||
        (over_region(c->name) && region_attrs(w->stage_scalar[i], m, err))) {
      H5Gclose(g);
      return -1;
    }
  }
  hid_t nt = name_type();
  if (nt < 0) {
    msc_h5_fail(err, "H5Tcopy", "/stages/name type");
    H5Gclose(g);
    return -1;
  }
  w->stage_scalar[MSC_N_STAGE_COLS] =
      msc_h5_append_dataset(g, "name", nt, 1, NULL, 64, "", "stage kind (equilibrate, condense ...)", err);
  H5Tclose(nt);
  w->stage_scalar[MSC_N_STAGE_COLS + 1] = msc_h5_append_dataset(
      g, "flags", H5T_STD_U32LE, 1, NULL, 64, "1", "bit 0: a non-finite value was written as NaN", err);
  if (w->stage_scalar[MSC_N_STAGE_COLS] < 0 || w->stage_scalar[MSC_N_STAGE_COLS + 1] < 0) {
    H5Gclose(g);
    return -1;
  }
  if (n > 0) {
    hsize_t rest[2] = {(hsize_t)n, 3};
    for (int s = 0; s < MSC_N_STAGE_FORCES; s++) {
      w->stage_force[s] = msc_h5_append_dataset(g, stage_force_names[s], H5T_IEEE_F64LE, 3, rest,
                                                grain_chunk(n), grain_units[2 + s], grain_desc[2 + s], err);
      if (w->stage_force[s] < 0) {
        H5Gclose(g);
        return -1;
      }
    }
  }
  H5Gclose(g);

  g = make_group(w->file, "fields",
                 "field snapshots /fields/<k>/{phi,pressure,velocity,solid}, k in time order", err);
  if (g < 0) return -1;
  int64_t zero = 0;
  int rc = msc_h5_attr_i64(g, "count", &zero, -1, err);
  H5Gclose(g);
  return rc;
}

/* ---- resume ---- */
static hid_t open_ds(hid_t file, const char *group, const char *name, msc_error *err) {
  char p[160];
  snprintf(p, sizeof p, "/%s/%s", group, name);
  hid_t ds = H5Dopen2(file, p, H5P_DEFAULT);
  if (ds < 0) return msc_h5_fail(err, "H5Dopen2", "opening %s for the resume", p);
  return ds;
}

static int ds_rows(hid_t ds, hsize_t *rows, int *rank, hsize_t *dims, msc_error *err) {
  hid_t sp = H5Dget_space(ds);
  if (sp < 0) return msc_h5_fail(err, "H5Dget_space", "resume");
  int r = H5Sget_simple_extent_ndims(sp);
  hsize_t d[8] = {0};
  if (r < 1 || r > 8 || H5Sget_simple_extent_dims(sp, d, NULL) < 0) {
    msc_h5_fail(err, "H5Sget_simple_extent_dims", "resume");
    H5Sclose(sp);
    return -1;
  }
  H5Sclose(sp);
  *rows = d[0];
  if (rank) *rank = r;
  if (dims)
    for (int i = 0; i < r; i++) dims[i] = d[i];
  return 0;
}

static int truncate_to(hid_t ds, hsize_t keep, const char *what, msc_error *err) {
  hsize_t d[8];
  int rank;
  hsize_t rows;
  if (ds_rows(ds, &rows, &rank, d, err)) return -1;
  d[0] = keep;
  MSC_H5(H5Dset_extent(ds, d), "truncating %s to %llu rows", what, (unsigned long long)keep);
  return 0;
}

/* Opens a group of append datasets, finds the common length, checks it covers keep (keep < 0: keep that
 * common length) and truncates all of them to it. Returns the kept row count or -1. */
static long open_and_truncate(hid_t *ids, int count, long keep, const char *group, msc_error *err) {
  hsize_t min_rows = (hsize_t)-1;
  for (int i = 0; i < count; i++) {
    if (ids[i] < 0) continue;
    hsize_t rows = 0;
    if (ds_rows(ids[i], &rows, NULL, NULL, err)) return -1;
    if (rows < min_rows) min_rows = rows;
  }
  if (min_rows == (hsize_t)-1) min_rows = 0;
  if (keep < 0) keep = (long)min_rows;
  if ((hsize_t)keep > min_rows)
    return msc_error_set(err, "", "resume: /%s holds %llu complete rows, the checkpoint expects %ld", group,
                         (unsigned long long)min_rows, keep);
  for (int i = 0; i < count; i++)
    if (ids[i] >= 0 && truncate_to(ids[i], (hsize_t)keep, group, err)) return -1;
  return keep;
}

int msc_h5w_open_layout(msc_h5_writer *w, msc_error *err) {
  hid_t fapl = msc_h5_fapl(err);
  if (fapl < 0) return -1;
  w->file = H5Fopen(w->path, H5F_ACC_RDWR, fapl);
  msc_h5_close_keep(H5Pclose, fapl);
  if (w->file < 0) return msc_h5_fail(err, "H5Fopen", "reopening for the resume");
  hid_t g = H5Gopen2(w->file, "/grains", H5P_DEFAULT);
  if (g < 0) return msc_h5_fail(err, "H5Gopen2", "/grains");
  int64_t ng = 0;
  int rc = msc_h5_read_attr_i64(g, "n_grains", &ng, 1, err);
  H5Gclose(g);
  if (rc) return -1;
  if (w->meta && w->meta->n_grains != ng)
    return msc_error_set(err, "", "resume: the file has %lld grains, the scene %d", (long long)ng,
                         w->meta->n_grains);
  w->n_grains = (int)ng;
  for (int i = 0; i < MSC_N_SERIES; i++)
    if ((w->series[i] = open_ds(w->file, "series", msc_series_columns[i].name, err)) < 0) return -1;
  if (w->n_grains > 0) {
    if ((w->radius = open_ds(w->file, "grains", "radius", err)) < 0) return -1;
    w->radius_written = true;
    for (int s = 0; s < MSC_N_GRAIN_SETS; s++)
      if ((w->grains[s] = open_ds(w->file, "grains", msc_grain_set_names[s], err)) < 0) return -1;
    for (int s = 0; s < MSC_N_STAGE_FORCES; s++)
      if ((w->stage_force[s] = open_ds(w->file, "stages", stage_force_names[s], err)) < 0) return -1;
  }
  for (int s = 0; s < MSC_N_STRESS; s++)
    if ((w->stress[s] = open_ds(w->file, "stress", msc_stress_names[s], err)) < 0) return -1;
  for (int i = 0; i < MSC_N_STAGE_COLS; i++)
    if ((w->stage_scalar[i] = open_ds(w->file, "stages", msc_stage_columns[i].name, err)) < 0) return -1;
  if ((w->stage_scalar[MSC_N_STAGE_COLS] = open_ds(w->file, "stages", "name", err)) < 0) return -1;
  if ((w->stage_scalar[MSC_N_STAGE_COLS + 1] = open_ds(w->file, "stages", "flags", err)) < 0) return -1;

  if (msc_h5w_open_clusters(w, err)) return -1;

  hid_t rec_ids[MSC_N_SERIES + MSC_N_GRAIN_SETS + MSC_N_STRESS + MSC_N_CLUSTER_REC];
  int nr = 0;
  for (int i = 0; i < MSC_N_SERIES; i++) rec_ids[nr++] = w->series[i];
  for (int i = 0; i < MSC_N_CLUSTER_REC; i++) rec_ids[nr++] = w->cluster_rec[i];
  for (int s = 0; s < MSC_N_GRAIN_SETS; s++) rec_ids[nr++] = w->grains[s];
  for (int s = 0; s < MSC_N_STRESS; s++) rec_ids[nr++] = w->stress[s];
  long kept = open_and_truncate(rec_ids, nr, w->keep_records, "series", err);
  if (kept < 0) return -1;
  w->n_records = kept;
  if (msc_h5w_truncate_clusters(w, kept, err)) return -1;
  hid_t st_ids[MSC_N_STAGE_SCALARS + MSC_N_STAGE_FORCES];
  int ns = 0;
  for (int i = 0; i < MSC_N_STAGE_SCALARS; i++) st_ids[ns++] = w->stage_scalar[i];
  for (int s = 0; s < MSC_N_STAGE_FORCES; s++) st_ids[ns++] = w->stage_force[s];
  long kept_st = open_and_truncate(st_ids, ns, w->keep_stages, "stages", err);
  if (kept_st < 0) return -1;
  w->n_stages = (int)kept_st;
  if (msc_h5w_load_snapshots(w, err)) return -1;
  hid_t root = H5Gopen2(w->file, "/provenance", H5P_DEFAULT);
  if (root >= 0) {
    char now[40];
    iso_now(now, sizeof now);
    rc = msc_h5_attr_str(root, "resumed", now, err);
    H5Gclose(root);
    if (rc) return -1;
  }
  return 0;
}

/* ---- appends ---- */
static int write_column(hid_t ds, const msc_column *c, const void *base, hsize_t row, msc_error *err) {
  const char *p = (const char *)base + c->offset;
  switch (c->type) {
  case MSC_COL_F64:
    return msc_h5_write_row(ds, H5T_NATIVE_DOUBLE, row, 1, NULL, p, c->name, err);
  case MSC_COL_I64: {
    int64_t v = *(const long *)p;
    return msc_h5_write_row(ds, H5T_NATIVE_INT64, row, 1, NULL, &v, c->name, err);
  }
  case MSC_COL_I32: {
    int32_t v = *(const int *)p;
    return msc_h5_write_row(ds, H5T_NATIVE_INT32, row, 1, NULL, &v, c->name, err);
  }
  case MSC_COL_U32: {
    uint32_t v = *(const unsigned *)p;
    return msc_h5_write_row(ds, H5T_NATIVE_UINT32, row, 1, NULL, &v, c->name, err);
  }
  case MSC_COL_REGIME: {
    int32_t v = (int32_t) * (const msc_regime *)p;
    return msc_h5_write_row(ds, H5T_NATIVE_INT32, row, 1, NULL, &v, c->name, err);
  }
  }
  return msc_error_set(err, "", "column %s: unknown type", c->name);
}

int msc_h5w_write_record(msc_h5_writer *w, const msc_record *rec, const msc_cluster_rows *clusters,
                         msc_error *err) {
  if (rec->seq != w->n_records)
    return msc_error_set(err, "", "record seq %ld but the file holds %ld records (a gap or a duplicate)",
                         rec->seq, w->n_records);
  hsize_t row = (hsize_t)w->n_records;
  /* every other dataset first, seq last: a row whose seq is there is complete (its clusters included) */
  if (msc_h5w_write_clusters(w, clusters, rec->seq, row, err)) return -1;
  for (int i = 0; i < MSC_N_SERIES; i++) {
    const msc_column *c = &msc_series_columns[i];
    if (strcmp(c->name, "seq") == 0) continue;
    if (write_column(w->series[i], c, rec, row, err)) return -1;
  }
  if (w->n_grains > 0) {
    hsize_t rest[2] = {(hsize_t)w->n_grains, 3};
    const double *sets[MSC_N_GRAIN_SETS] = {rec->position,      rec->velocity,      rec->force,
                                            rec->force_suction, rec->force_tension, rec->torque};
    for (int s = 0; s < MSC_N_GRAIN_SETS; s++)
      if (msc_h5_write_row(w->grains[s], H5T_NATIVE_DOUBLE, row, 3, rest, sets[s], msc_grain_set_names[s],
                           err))
        return -1;
    if (!w->radius_written && rec->radius) {
      MSC_H5(H5Dwrite(w->radius, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rec->radius),
             "/grains/radius");
      w->radius_written = true;
    }
  }
  hsize_t rest33[2] = {3, 3};
  const double *st[MSC_N_STRESS] = {rec->stress_total, rec->stress_contact, rec->stress_capillary};
  for (int s = 0; s < MSC_N_STRESS; s++)
    if (msc_h5_write_row(w->stress[s], H5T_NATIVE_DOUBLE, row, 3, rest33, st[s], msc_stress_names[s], err))
      return -1;
  for (int i = 0; i < MSC_N_SERIES; i++) {
    const msc_column *c = &msc_series_columns[i];
    if (strcmp(c->name, "seq") == 0 && write_column(w->series[i], c, rec, row, err)) return -1;
  }
  w->n_records++;
  return 0;
}

int msc_h5w_write_stage(msc_h5_writer *w, const msc_stage_result *st, unsigned flags, msc_error *err) {
  hsize_t row = (hsize_t)w->n_stages;
  for (int i = 0; i < MSC_N_STAGE_COLS; i++)
    if (write_column(w->stage_scalar[i], &msc_stage_columns[i], st, row, err)) return -1;
  hid_t nt = name_type();
  if (nt < 0) return msc_h5_fail(err, "H5Tcopy", "/stages/name type");
  char name[64] = {0};
  snprintf(name, sizeof name, "%s", st->name);
  int rc = msc_h5_write_row(w->stage_scalar[MSC_N_STAGE_COLS], nt, row, 1, NULL, name, "/stages/name", err);
  H5Tclose(nt);
  if (rc) return -1;
  uint32_t f = flags;
  if (msc_h5_write_row(w->stage_scalar[MSC_N_STAGE_COLS + 1], H5T_NATIVE_UINT32, row, 1, NULL, &f,
                       "/stages/flags", err))
    return -1;
  if (w->n_grains > 0) {
    hsize_t rest[2] = {(hsize_t)w->n_grains, 3};
    const double *sets[MSC_N_STAGE_FORCES] = {st->force, st->force_suction, st->force_tension, st->torque};
    for (int s = 0; s < MSC_N_STAGE_FORCES; s++)
      if (msc_h5_write_row(w->stage_force[s], H5T_NATIVE_DOUBLE, row, 3, rest, sets[s], stage_force_names[s],
                           err))
        return -1;
  }
  w->n_stages++;
  return 0;
}

static void close_ids(hid_t *ids, int n) {
  for (int i = 0; i < n; i++) {
    if (ids[i] >= 0) H5Dclose(ids[i]);
    ids[i] = -1;
  }
}

void msc_h5w_close_handles(msc_h5_writer *w) {
  close_ids(w->series, MSC_N_SERIES);
  close_ids(w->grains, MSC_N_GRAIN_SETS);
  close_ids(&w->radius, 1);
  close_ids(w->stress, MSC_N_STRESS);
  close_ids(w->stage_scalar, MSC_N_STAGE_SCALARS);
  close_ids(w->stage_force, MSC_N_STAGE_FORCES);
  msc_h5w_close_clusters(w);
  if (w->file >= 0) H5Fclose(w->file);
  w->file = -1;
}
