/* /clusters of the results file (docs/results.md): every record's liquid and gas clusters as a ragged table.
 * Per record: first (the record's first row in the cluster table) and count; per cluster: record, kind, id,
 * volume, n_grains, grains_first (into /clusters/grains, the concatenated touched-grain lists), spans,
 * touches_boundary. Rows are appended before the record's first/count (and before /series/seq), so after a
 * kill -9 a complete record's clusters are complete too; a resume cuts the table at the kept records' end.
 * The writer-thread functions run in the file's writer thread only; msc_cluster_rows_copy on the caller's. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <hdf5_hl.h>

#include "io/h5_internal.h"

static const char *const rec_names[MSC_N_CLUSTER_REC] = {"first", "count"};
static const char *const rec_desc[MSC_N_CLUSTER_REC] = {
    "row in the cluster table of the record's first cluster (its rows are first .. first + count - 1)",
    "clusters of the record, liquid then gas",
};
enum { COL_RECORD, COL_KIND, COL_ID, COL_VOLUME, COL_NGRAINS, COL_GFIRST, COL_SPANS, COL_TOUCHES };
static const char *const col_names[MSC_N_CLUSTER_COLS] = {
    "record", "kind", "id", "volume", "n_grains", "grains_first", "spans", "touches_boundary"};
static const char *const col_units[MSC_N_CLUSTER_COLS] = {"1", "1", "1", "m^3", "1", "1", "1", "1"};
static const char *const col_desc[MSC_N_CLUSTER_COLS] = {
    "record (/series/seq) the cluster was found in",
    "phase of the cluster: 0 liquid, 1 gas (attribute names)",
    "cluster label within its phase and record: 0, 1, ... in [z][y][x] scan order",
    "cluster volume: sum of its phase fraction (phi liquid, 1 - phi gas) over its cells times dx^3",
    "number of grains the cluster touches",
    "index into /clusters/grains of the first grain it touches (n_grains entries, sorted)",
    "bit a (x 1, y 2, z 4): the cluster spans axis a (wraps a periodic axis or touches both wall faces)",
    "1 when the cluster reaches a face of a wall (non-periodic) axis",
};
static const char *const kind_names[2] = {"liquid", "gas"};

static hid_t col_ftype(int i) {
  switch (i) {
  case COL_RECORD:
  case COL_GFIRST:
    return H5T_STD_I64LE;
  case COL_VOLUME:
    return H5T_IEEE_F64LE;
  case COL_SPANS:
  case COL_TOUCHES:
    return H5T_STD_U8LE;
  default:
    return H5T_STD_I32LE;
  }
}

void msc_h5w_clusters_init(msc_h5_writer *w) {
  for (int i = 0; i < MSC_N_CLUSTER_REC; i++) w->cluster_rec[i] = -1;
  for (int i = 0; i < MSC_N_CLUSTER_COLS; i++) w->cluster_col[i] = -1;
  w->cluster_grains = -1;
  w->n_cluster_rows = w->n_cluster_refs = 0;
}

int msc_h5w_create_clusters(msc_h5_writer *w, hid_t time_ds, msc_error *err) {
  hid_t g = H5Gcreate2(w->file, "clusters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) return msc_h5_fail(err, "H5Gcreate2", "group clusters");
  int rc = msc_h5_attr_str(g, "description",
                           "flood-fill clusters of every record (docs/observables.md): a ragged table, the "
                           "rows of record i are first[i] .. first[i] + count[i] - 1",
                           err);
  for (int i = 0; !rc && i < MSC_N_CLUSTER_REC; i++) {
    w->cluster_rec[i] = msc_h5_append_dataset(g, rec_names[i], i == 0 ? H5T_STD_I64LE : H5T_STD_I32LE, 1,
                                              NULL, 512, "1", rec_desc[i], err);
    if (w->cluster_rec[i] < 0)
      rc = -1;
    else if (H5DSattach_scale(w->cluster_rec[i], time_ds, 0) < 0)
      rc = msc_h5_fail(err, "H5DSattach_scale", "/clusters/%s", rec_names[i]);
  }
  for (int i = 0; !rc && i < MSC_N_CLUSTER_COLS; i++) {
    w->cluster_col[i] =
        msc_h5_append_dataset(g, col_names[i], col_ftype(i), 1, NULL, 1024, col_units[i], col_desc[i], err);
    if (w->cluster_col[i] < 0) rc = -1;
  }
  if (!rc && msc_h5_attr_strs(w->cluster_col[COL_KIND], "names", kind_names, 2, err)) rc = -1;
  if (!rc) {
    w->cluster_grains =
        msc_h5_append_dataset(g, "grains", H5T_STD_I32LE, 1, NULL, 1024, "1",
                              "touched grains of every cluster, concatenated (grain index "
                              "in spec order); cluster k's are grains_first[k] .. + n_grains[k]",
                              err);
    if (w->cluster_grains < 0) rc = -1;
  }
  H5Gclose(g);
  return rc;
}

int msc_h5w_open_clusters(msc_h5_writer *w, msc_error *err) {
  char p[64];
  for (int i = 0; i < MSC_N_CLUSTER_REC; i++) {
    snprintf(p, sizeof p, "/clusters/%s", rec_names[i]);
    if ((w->cluster_rec[i] = H5Dopen2(w->file, p, H5P_DEFAULT)) < 0)
      return msc_h5_fail(err, "H5Dopen2", "opening %s for the resume", p);
  }
  for (int i = 0; i < MSC_N_CLUSTER_COLS; i++) {
    snprintf(p, sizeof p, "/clusters/%s", col_names[i]);
    if ((w->cluster_col[i] = H5Dopen2(w->file, p, H5P_DEFAULT)) < 0)
      return msc_h5_fail(err, "H5Dopen2", "opening %s for the resume", p);
  }
  if ((w->cluster_grains = H5Dopen2(w->file, "/clusters/grains", H5P_DEFAULT)) < 0)
    return msc_h5_fail(err, "H5Dopen2", "opening /clusters/grains for the resume");
  return 0;
}

static int rows_of(hid_t ds, hsize_t *rows, msc_error *err) {
  hid_t sp = H5Dget_space(ds);
  if (sp < 0) return msc_h5_fail(err, "H5Dget_space", "/clusters");
  hsize_t d[1] = {0};
  int rc = H5Sget_simple_extent_dims(sp, d, NULL) == 1
               ? 0
               : msc_h5_fail(err, "H5Sget_simple_extent_dims", "/clusters");
  H5Sclose(sp);
  *rows = d[0];
  return rc;
}

static int read_i64(hid_t ds, hsize_t row, int64_t *v, const char *what, msc_error *err) {
  hsize_t start[1] = {row}, count[1] = {1};
  hid_t fs = H5Dget_space(ds);
  if (fs < 0) return msc_h5_fail(err, "H5Dget_space", "%s", what);
  hid_t ms = H5Screate_simple(1, count, NULL);
  int rc = 0;
  if (ms < 0 || H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, NULL, count, NULL) < 0 ||
      H5Dread(ds, H5T_NATIVE_INT64, ms, fs, H5P_DEFAULT, v) < 0)
    rc = msc_h5_fail(err, "H5Dread", "%s row %llu", what, (unsigned long long)row);
  if (ms >= 0) H5Sclose(ms);
  H5Sclose(fs);
  return rc;
}

int msc_h5w_truncate_clusters(msc_h5_writer *w, long records, msc_error *err) {
  int64_t rows = 0, refs = 0;
  if (records > 0) {
    int64_t first = 0, count = 0;
    if (read_i64(w->cluster_rec[0], (hsize_t)records - 1, &first, "/clusters/first", err) ||
        read_i64(w->cluster_rec[1], (hsize_t)records - 1, &count, "/clusters/count", err))
      return -1;
    rows = first + count;
  }
  for (int i = 0; i < MSC_N_CLUSTER_COLS; i++) {
    hsize_t have = 0;
    if (rows_of(w->cluster_col[i], &have, err)) return -1;
    if (rows < 0 || (hsize_t)rows > have)
      return msc_error_set(err, "", "resume: /clusters/%s holds %llu rows, the kept records need %lld",
                           col_names[i], (unsigned long long)have, (long long)rows);
  }
  if (rows > 0) {
    int64_t gfirst = 0, ng = 0;
    if (read_i64(w->cluster_col[COL_GFIRST], (hsize_t)rows - 1, &gfirst, "/clusters/grains_first", err) ||
        read_i64(w->cluster_col[COL_NGRAINS], (hsize_t)rows - 1, &ng, "/clusters/n_grains", err))
      return -1;
    refs = gfirst + ng;
  }
  hsize_t have = 0;
  if (rows_of(w->cluster_grains, &have, err)) return -1;
  if (refs < 0 || (hsize_t)refs > have)
    return msc_error_set(err, "", "resume: /clusters/grains holds %llu entries, the kept records need %lld",
                         (unsigned long long)have, (long long)refs);
  hsize_t d[1] = {(hsize_t)rows};
  for (int i = 0; i < MSC_N_CLUSTER_COLS; i++)
    MSC_H5(H5Dset_extent(w->cluster_col[i], d), "truncating /clusters/%s", col_names[i]);
  d[0] = (hsize_t)refs;
  MSC_H5(H5Dset_extent(w->cluster_grains, d), "truncating /clusters/grains");
  w->n_cluster_rows = (long)rows;
  w->n_cluster_refs = (long)refs;
  return 0;
}

int msc_h5w_write_clusters(msc_h5_writer *w, const msc_cluster_rows *r, long seq, hsize_t row,
                           msc_error *err) {
  const hsize_t n = (hsize_t)r->n, r0 = (hsize_t)w->n_cluster_rows;
  int rc = 0;
  if (n > 0) {
    int64_t *rec = malloc(2 * n * sizeof *rec);
    if (!rec) return msc_error_set(err, "", "/clusters: out of memory for %d rows", r->n);
    int64_t *gfirst = rec + n;
    int64_t at = w->n_cluster_refs;
    for (hsize_t k = 0; k < n; k++) {
      rec[k] = seq;
      gfirst[k] = at;
      at += r->n_grains[k];
    }
    rc = msc_h5_write_rows(w->cluster_grains, H5T_NATIVE_INT32, (hsize_t)w->n_cluster_refs,
                           (hsize_t)r->n_refs, r->grains, "/clusters/grains", err);
    const void *bufs[MSC_N_CLUSTER_COLS] = {rec,         r->kind, r->id,    r->volume,
                                            r->n_grains, gfirst,  r->spans, r->touches_boundary};
    const hid_t mt[MSC_N_CLUSTER_COLS] = {H5T_NATIVE_INT64,  H5T_NATIVE_INT32, H5T_NATIVE_INT32,
                                          H5T_NATIVE_DOUBLE, H5T_NATIVE_INT32, H5T_NATIVE_INT64,
                                          H5T_NATIVE_UINT8,  H5T_NATIVE_UINT8};
    for (int i = 0; !rc && i < MSC_N_CLUSTER_COLS; i++)
      rc = msc_h5_write_rows(w->cluster_col[i], mt[i], r0, n, bufs[i], col_names[i], err);
    free(rec);
  }
  if (rc) return -1;
  int64_t first = (int64_t)r0;
  int32_t count = r->n;
  if (msc_h5_write_row(w->cluster_rec[0], H5T_NATIVE_INT64, row, 1, NULL, &first, "/clusters/first", err) ||
      msc_h5_write_row(w->cluster_rec[1], H5T_NATIVE_INT32, row, 1, NULL, &count, "/clusters/count", err))
    return -1;
  w->n_cluster_rows += r->n;
  w->n_cluster_refs += r->n_refs;
  return 0;
}

void msc_h5w_close_clusters(msc_h5_writer *w) {
  for (int i = 0; i < MSC_N_CLUSTER_REC; i++)
    if (w->cluster_rec[i] >= 0) H5Dclose(w->cluster_rec[i]);
  for (int i = 0; i < MSC_N_CLUSTER_COLS; i++)
    if (w->cluster_col[i] >= 0) H5Dclose(w->cluster_col[i]);
  if (w->cluster_grains >= 0) H5Dclose(w->cluster_grains);
  msc_h5w_clusters_init(w);
}

int msc_cluster_rows_copy(msc_cluster_rows *r, const msc_record *rec, msc_error *err) {
  memset(r, 0, sizeof *r);
  const msc_clusters *phase[2] = {rec->liquid_clusters, rec->gas_clusters};
  long n = 0, refs = 0;
  for (int k = 0; k < 2; k++) {
    if (!phase[k]) continue;
    if (phase[k]->count < 0 || (phase[k]->count > 0 && (!phase[k]->volume || !phase[k]->grains_offset)))
      return msc_error_set(err, "", "record %ld: malformed %s cluster table", rec->seq, kind_names[k]);
    n += phase[k]->count;
    refs += phase[k]->count > 0 ? phase[k]->grains_offset[phase[k]->count] : 0;
  }
  if (n == 0) return 0;
  if (n > INT32_MAX / 64) return msc_error_set(err, "", "record %ld: %ld clusters are too many", rec->seq, n);
  const size_t bytes =
      (size_t)n * (sizeof(double) + 3 * sizeof(int32_t) + 2) + (size_t)refs * sizeof(int32_t);
  char *d = malloc(bytes);
  if (!d) return msc_error_set(err, "", "results writer: out of memory for %ld clusters", n);
  r->data = d;
  r->n = (int)n;
  r->n_refs = refs;
  /* doubles first, then the 4-byte columns, then the bytes: every column aligned */
  r->volume = (double *)(void *)d;
  r->kind = (int32_t *)(void *)(d + (size_t)n * sizeof(double));
  r->id = r->kind + n;
  r->n_grains = r->id + n;
  r->grains = r->n_grains + n;
  r->spans = (uint8_t *)(r->grains + refs);
  r->touches_boundary = r->spans + n;
  long at = 0, gat = 0;
  const double cell = rec->cluster_cell_volume;
  for (int k = 0; k < 2; k++) {
    const msc_clusters *c = phase[k];
    if (!c) continue;
    for (int l = 0; l < c->count; l++, at++) {
      r->kind[at] = k;
      r->id[at] = l;
      r->volume[at] = c->volume[l] * cell;
      const int g0 = c->grains_offset[l], g1 = c->grains_offset[l + 1];
      r->n_grains[at] = g1 - g0;
      for (int g = g0; g < g1; g++) r->grains[gat++] = c->grains ? c->grains[g] : -1;
      r->spans[at] = c->spans ? c->spans[l] : 0;
      r->touches_boundary[at] = c->touches_boundary && c->touches_boundary[l] ? 1 : 0;
    }
  }
  return 0;
}
