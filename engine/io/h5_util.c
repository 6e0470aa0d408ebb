/* HDF5 helpers for the results writer and checkpoints: the error stack turned into a message, attributes,
 * appendable datasets. Every function reports failures through msc_error naming the HDF5 call. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/h5_internal.h"

enum { STACK_KEEP = 12, STACK_ENTRY = 200 };

typedef struct stack_text {
  char entry[STACK_KEEP][STACK_ENTRY];
  int n, total;
} stack_text;

static herr_t stack_walk(unsigned n, const H5E_error2_t *e, void *data) {
  (void)n;
  stack_text *t = data;
  int slot =
      t->n < STACK_KEEP ? t->n++ : STACK_KEEP - 1; /* past the limit, the last slot keeps the deepest */
  t->total++;
  char minor[96] = "";
  if (H5Eget_msg(e->min_num, NULL, minor, sizeof minor) < 0) minor[0] = '\0';
  char *b = t->entry[slot];
  snprintf(b, STACK_ENTRY, "%s(): %s%s%s%s", e->func_name ? e->func_name : "?", e->desc ? e->desc : "",
           minor[0] ? " (" : "", minor, minor[0] ? ")" : "");
  for (char *p = b; *p; p++)
    if (*p == '\n' || *p == '\r') *p = ' ';
  return 0;
}

int msc_h5_fail(msc_error *err, const char *call, const char *fmt, ...) {
  char context[256];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(context, sizeof context, fmt, ap);
  va_end(ap);
  stack_text *t = calloc(1, sizeof *t);
  char stack[480] = "";
  if (t) {
    H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, stack_walk, t);
    /* the API entry, then the innermost cause (where the errno or the format problem is named) */
    if (t->n >= 1) snprintf(stack, sizeof stack, "%s", t->entry[0]);
    if (t->n >= 2) {
      size_t l = strlen(stack);
      snprintf(stack + l, sizeof stack - l, "%s%s", t->n > 2 ? " ... " : "; ", t->entry[t->n - 1]);
    }
    free(t);
  }
  H5Eclear2(H5E_DEFAULT);
  char callname[64];
  size_t i = 0;
  while (call[i] && call[i] != '(' && i + 1 < sizeof callname) {
    callname[i] = call[i];
    i++;
  }
  callname[i] = '\0';
  return msc_error_set(err, "", "%s: %s failed%s%s", context, callname, stack[0] ? ": " : "", stack);
}

static hid_t vlen_str_type(void) {
  hid_t t = H5Tcopy(H5T_C_S1);
  if (t < 0) return -1;
  if (H5Tset_size(t, H5T_VARIABLE) < 0 || H5Tset_cset(t, H5T_CSET_UTF8) < 0) {
    H5Tclose(t);
    return -1;
  }
  return t;
}

static int attr_write(hid_t obj, const char *name, hid_t ftype, hid_t mtype, int n, const void *v,
                      msc_error *err) {
  hsize_t dim = (hsize_t)n;
  hid_t space = n < 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &dim, NULL);
  if (space < 0) return msc_h5_fail(err, "H5Screate", "attribute %s", name);
  if (H5Aexists(obj, name) > 0 && H5Adelete(obj, name) < 0) {
    msc_h5_fail(err, "H5Adelete", "attribute %s", name);
    H5Sclose(space);
    return -1;
  }
  hid_t a = H5Acreate2(obj, name, ftype, space, H5P_DEFAULT, H5P_DEFAULT);
  msc_h5_close_keep(H5Sclose, space);
  if (a < 0) return msc_h5_fail(err, "H5Acreate2", "attribute %s", name);
  if (H5Awrite(a, mtype, v) < 0) {
    msc_h5_fail(err, "H5Awrite", "attribute %s", name);
    msc_h5_close_keep(H5Aclose, a);
    return -1;
  }
  if (H5Aclose(a) < 0) return msc_h5_fail(err, "H5Aclose", "attribute %s", name);
  return 0;
}

int msc_h5_attr_str(hid_t obj, const char *name, const char *value, msc_error *err) {
  hid_t t = vlen_str_type();
  if (t < 0) return msc_h5_fail(err, "H5Tcopy", "string type for attribute %s", name);
  const char *p = value ? value : "";
  int rc = attr_write(obj, name, t, t, -1, &p, err);
  H5Tclose(t);
  return rc;
}

int msc_h5_attr_strs(hid_t obj, const char *name, const char *const *values, int n, msc_error *err) {
  hid_t t = vlen_str_type();
  if (t < 0) return msc_h5_fail(err, "H5Tcopy", "string type for attribute %s", name);
  int rc = attr_write(obj, name, t, t, n, values, err);
  H5Tclose(t);
  return rc;
}

int msc_h5_attr_f64(hid_t obj, const char *name, const double *v, int n, msc_error *err) {
  return attr_write(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, n, v, err);
}

int msc_h5_attr_i64(hid_t obj, const char *name, const int64_t *v, int n, msc_error *err) {
  return attr_write(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, n, v, err);
}

int msc_h5_attr_u64(hid_t obj, const char *name, uint64_t v, msc_error *err) {
  return attr_write(obj, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, -1, &v, err);
}

static int attr_read(hid_t obj, const char *name, hid_t mtype, void *v, int n, msc_error *err) {
  hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  if (a < 0) return msc_h5_fail(err, "H5Aopen", "attribute %s", name);
  hid_t space = H5Aget_space(a);
  hssize_t count = space < 0 ? -1 : H5Sget_simple_extent_npoints(space);
  if (space >= 0) H5Sclose(space);
  if (count != (hssize_t)(n < 1 ? 1 : n)) {
    msc_h5_close_keep(H5Aclose, a);
    return msc_error_set(err, "", "attribute %s holds %lld values, expected %d", name, (long long)count, n);
  }
  if (H5Aread(a, mtype, v) < 0) {
    msc_h5_fail(err, "H5Aread", "attribute %s", name);
    H5Aclose(a);
    return -1;
  }
  H5Aclose(a);
  return 0;
}

int msc_h5_read_attr_f64(hid_t obj, const char *name, double *v, int n, msc_error *err) {
  return attr_read(obj, name, H5T_NATIVE_DOUBLE, v, n, err);
}

int msc_h5_read_attr_i64(hid_t obj, const char *name, int64_t *v, int n, msc_error *err) {
  return attr_read(obj, name, H5T_NATIVE_INT64, v, n, err);
}

int msc_h5_read_attr_u64(hid_t obj, const char *name, uint64_t *v, msc_error *err) {
  return attr_read(obj, name, H5T_NATIVE_UINT64, v, 1, err);
}

int msc_h5_describe(hid_t ds, const char *units, const char *description, msc_error *err) {
  if (msc_h5_attr_str(ds, "units", units, err)) return -1;
  return msc_h5_attr_str(ds, "description", description, err);
}

int msc_h5_text_dataset(hid_t loc, const char *name, const char *text, const char *description,
                        msc_error *err) {
  hid_t t = vlen_str_type();
  if (t < 0) return msc_h5_fail(err, "H5Tcopy", "string type for %s", name);
  hid_t space = H5Screate(H5S_SCALAR);
  if (space < 0) {
    msc_h5_fail(err, "H5Screate", "dataset %s", name);
    H5Tclose(t);
    return -1;
  }
  hid_t ds = H5Dcreate2(loc, name, t, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  msc_h5_close_keep(H5Sclose, space);
  if (ds < 0) {
    msc_h5_fail(err, "H5Dcreate2", "dataset %s", name);
    H5Tclose(t);
    return -1;
  }
  const char *p = text ? text : "";
  int rc = 0;
  if (H5Dwrite(ds, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, &p) < 0)
    rc = msc_h5_fail(err, "H5Dwrite", "dataset %s", name);
  H5Tclose(t);
  if (!rc) rc = msc_h5_describe(ds, "", description, err);
  H5Dclose(ds);
  return rc;
}

hid_t msc_h5_append_dataset(hid_t loc, const char *name, hid_t ftype, int rank, const hsize_t *rest,
                            hsize_t chunk0, const char *units, const char *description, msc_error *err) {
  hsize_t dims[4] = {0}, maxdims[4] = {H5S_UNLIMITED}, chunk[4] = {chunk0 ? chunk0 : 1};
  for (int i = 1; i < rank; i++) {
    dims[i] = maxdims[i] = rest[i - 1];
    chunk[i] = rest[i - 1] ? rest[i - 1] : 1;
  }
  hid_t space = H5Screate_simple(rank, dims, maxdims);
  if (space < 0) return msc_h5_fail(err, "H5Screate_simple", "dataset %s", name);
  hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  if (dcpl < 0 || H5Pset_chunk(dcpl, rank, chunk) < 0) {
    msc_h5_fail(err, "H5Pset_chunk", "dataset %s", name);
    if (dcpl >= 0) H5Pclose(dcpl);
    H5Sclose(space);
    return -1;
  }
  hid_t ds = H5Dcreate2(loc, name, ftype, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  msc_h5_close_keep(H5Pclose, dcpl);
  msc_h5_close_keep(H5Sclose, space);
  if (ds < 0) return msc_h5_fail(err, "H5Dcreate2", "dataset %s", name);
  if (msc_h5_describe(ds, units, description, err)) {
    H5Dclose(ds);
    return -1;
  }
  return ds;
}

int msc_h5_write_row(hid_t ds, hid_t mtype, hsize_t row, int rank, const hsize_t *rest, const void *buf,
                     const char *what, msc_error *err) {
  hsize_t dims[4] = {row + 1}, start[4] = {row}, count[4] = {1};
  for (int i = 1; i < rank; i++) {
    dims[i] = count[i] = rest[i - 1];
    start[i] = 0;
  }
  MSC_H5(H5Dset_extent(ds, dims), "%s row %llu", what, (unsigned long long)row);
  hid_t fspace = H5Dget_space(ds);
  if (fspace < 0) return msc_h5_fail(err, "H5Dget_space", "%s", what);
  hid_t mspace = H5Screate_simple(rank, count, NULL);
  if (mspace < 0) {
    msc_h5_fail(err, "H5Screate_simple", "%s", what);
    H5Sclose(fspace);
    return -1;
  }
  int rc = 0;
  if (H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, NULL, count, NULL) < 0)
    rc = msc_h5_fail(err, "H5Sselect_hyperslab", "%s row %llu", what, (unsigned long long)row);
  else if (H5Dwrite(ds, mtype, mspace, fspace, H5P_DEFAULT, buf) < 0)
    rc = msc_h5_fail(err, "H5Dwrite", "%s row %llu", what, (unsigned long long)row);
  H5Sclose(mspace);
  H5Sclose(fspace);
  return rc;
}

int msc_h5_write_rows(hid_t ds, hid_t mtype, hsize_t row0, hsize_t n, const void *buf, const char *what,
                      msc_error *err) {
  if (n == 0) return 0;
  hsize_t dims[1] = {row0 + n}, start[1] = {row0}, count[1] = {n};
  MSC_H5(H5Dset_extent(ds, dims), "%s rows %llu..%llu", what, (unsigned long long)row0,
         (unsigned long long)(row0 + n - 1));
  hid_t fspace = H5Dget_space(ds);
  if (fspace < 0) return msc_h5_fail(err, "H5Dget_space", "%s", what);
  hid_t mspace = H5Screate_simple(1, count, NULL);
  if (mspace < 0) {
    msc_h5_fail(err, "H5Screate_simple", "%s", what);
    H5Sclose(fspace);
    return -1;
  }
  int rc = 0;
  if (H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, NULL, count, NULL) < 0)
    rc = msc_h5_fail(err, "H5Sselect_hyperslab", "%s rows from %llu", what, (unsigned long long)row0);
  else if (H5Dwrite(ds, mtype, mspace, fspace, H5P_DEFAULT, buf) < 0)
    rc = msc_h5_fail(err, "H5Dwrite", "%s rows from %llu", what, (unsigned long long)row0);
  H5Sclose(mspace);
  H5Sclose(fspace);
  return rc;
}

hid_t msc_h5_fapl(msc_error *err) {
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  if (fapl < 0) return msc_h5_fail(err, "H5Pcreate", "file access properties");
  /* No HDF5 lock: readers (h5py with its default shared lock) may open the file while it is written; the
   * writer guards its flushes with a flock of its own (h5_writer.c). */
  if (H5Pset_file_locking(fapl, 0, 1) < 0 || H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG) < 0) {
    msc_h5_fail(err, "H5Pset_file_locking", "file access properties");
    H5Pclose(fapl);
    return -1;
  }
  /* a metadata cache that holds every object header and index node of the file between two flushes, so
   * nothing is evicted (written) outside a flush */
  H5AC_cache_config_t mdc;
  memset(&mdc, 0, sizeof mdc);
  mdc.version = H5AC__CURR_CACHE_CONFIG_VERSION;
  if (H5Pget_mdc_config(fapl, &mdc) < 0) {
    msc_h5_fail(err, "H5Pget_mdc_config", "file access properties");
    H5Pclose(fapl);
    return -1;
  }
  mdc.set_initial_size = 1;
  mdc.initial_size = (size_t)16 << 20;
  mdc.min_size = (size_t)16 << 20;
  if (mdc.max_size < ((size_t)64 << 20)) mdc.max_size = (size_t)64 << 20;
  if (H5Pset_mdc_config(fapl, &mdc) < 0) {
    msc_h5_fail(err, "H5Pset_mdc_config", "file access properties");
    H5Pclose(fapl);
    return -1;
  }
  return fapl;
}

void msc_h5_close_keep(herr_t (*close_fn)(hid_t), hid_t id) {
  hid_t st = H5Eget_current_stack();
  close_fn(id);
  if (st >= 0) H5Eset_current_stack(st);
}

uint64_t msc_fnv1a64(const void *data, size_t n) {
  const unsigned char *p = data;
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < n; i++) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}
