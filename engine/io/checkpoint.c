/* Checkpoints: a small HDF5 file of opaque blobs (uint8 datasets, each with an FNV-1a 64 checksum attribute)
 * and scalar counters (root attributes). Written to <path>.tmp, fsync'd, renamed over <path> and the
 * directory fsync'd: a torn write leaves at most a stale .tmp, never a damaged <path>. HDF5's error printing
 * is turned off around these calls (in the calling thread only) and the error stack goes into msc_error. */
#include <fcntl.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "io/h5_internal.h"

static const char *const blob_names[3] = {"lattice_state", "dem_state", "run_state"};

typedef struct quiet {
  H5E_auto2_t func;
  void *data;
} quiet;

static void quiet_on(quiet *q) {
  q->func = NULL;
  q->data = NULL;
  H5Eget_auto2(H5E_DEFAULT, &q->func, &q->data);
  H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}

static void quiet_off(const quiet *q) {
  H5Eset_auto2(H5E_DEFAULT, q->func, q->data);
}

static int write_blob(hid_t file, const char *name, const void *data, size_t size, msc_error *err) {
  if (!data || !size) return 0;
  hsize_t dim = (hsize_t)size;
  hid_t space = H5Screate_simple(1, &dim, NULL);
  if (space < 0) return msc_h5_fail(err, "H5Screate_simple", "checkpoint %s", name);
  hid_t ds = H5Dcreate2(file, name, H5T_STD_U8LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  msc_h5_close_keep(H5Sclose, space);
  if (ds < 0) return msc_h5_fail(err, "H5Dcreate2", "checkpoint %s", name);
  int rc = 0;
  if (H5Dwrite(ds, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    rc = msc_h5_fail(err, "H5Dwrite", "checkpoint %s", name);
  if (!rc) rc = msc_h5_describe(ds, "1", "opaque state blob", err);
  if (!rc) rc = msc_h5_attr_u64(ds, "fnv1a64", msc_fnv1a64(data, size), err);
  H5Dclose(ds);
  return rc;
}

int msc_fsync_path(const char *path, int flags) {
  int fd = open(path, flags);
  if (fd < 0) return -1;
  int rc = fsync(fd);
  close(fd);
  return rc;
}

static int write_file(const char *tmp, const msc_checkpoint *ck, msc_error *err) {
  hid_t fapl = msc_h5_fapl(err);
  if (fapl < 0) return -1;
  hid_t file = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  msc_h5_close_keep(H5Pclose, fapl);
  if (file < 0) return msc_h5_fail(err, "H5Fcreate", "checkpoint %s", tmp);
  int64_t step = ck->step, records = ck->records, stages = ck->stages, snaps = ck->snapshots,
          fv = MSC_H5_FORMAT_VERSION;
  int rc = msc_h5_attr_str(file, "format", "meniscus-checkpoint", err);
  if (!rc) rc = msc_h5_attr_i64(file, "format_version", &fv, -1, err);
  if (!rc) rc = msc_h5_attr_i64(file, "step", &step, -1, err);
  if (!rc) rc = msc_h5_attr_i64(file, "records", &records, -1, err);
  if (!rc) rc = msc_h5_attr_i64(file, "stages", &stages, -1, err);
  if (!rc) rc = msc_h5_attr_i64(file, "snapshots", &snaps, -1, err);
  const void *data[3] = {ck->lattice_state, ck->dem_state, ck->run_state};
  size_t size[3] = {ck->lattice_size, ck->dem_size, ck->run_size};
  for (int i = 0; i < 3 && !rc; i++) rc = write_blob(file, blob_names[i], data[i], size[i], err);
  if (H5Fclose(file) < 0 && !rc) rc = msc_h5_fail(err, "H5Fclose", "checkpoint %s", tmp);
  return rc;
}

int msc_checkpoint_write(const char *path, const msc_checkpoint *ck, msc_error *err) {
  if (!path || !ck) return msc_error_set(err, "", "msc_checkpoint_write: no path or checkpoint");
  size_t len = strlen(path);
  char *tmp = malloc(len + 5), *dir = malloc(len + 1);
  if (!tmp || !dir) {
    free(tmp);
    free(dir);
    return msc_error_set(err, "", "checkpoint %s: out of memory", path);
  }
  snprintf(tmp, len + 5, "%s.tmp", path);
  memcpy(dir, path, len + 1);
  quiet q;
  quiet_on(&q);
  int rc = write_file(tmp, ck, err);
  quiet_off(&q);
  if (!rc && msc_fsync_path(tmp, O_RDONLY)) rc = msc_error_set(err, "", "checkpoint %s: fsync failed", tmp);
  if (!rc && rename(tmp, path))
    rc = msc_error_set(err, "", "checkpoint: renaming %s to %s failed", tmp, path);
  if (!rc)
    msc_fsync_path(dirname(dir), O_RDONLY | O_DIRECTORY); /* best effort: the rename is already visible */
  if (rc) unlink(tmp);
  free(tmp);
  free(dir);
  return rc;
}

static int read_blob(hid_t file, const char *name, void **data, size_t *size, msc_error *err) {
  *data = NULL;
  *size = 0;
  htri_t e = H5Lexists(file, name, H5P_DEFAULT);
  if (e < 0) return msc_h5_fail(err, "H5Lexists", "checkpoint %s", name);
  if (!e) return 0;
  hid_t ds = H5Dopen2(file, name, H5P_DEFAULT);
  if (ds < 0) return msc_h5_fail(err, "H5Dopen2", "checkpoint %s", name);
  hid_t sp = H5Dget_space(ds);
  hssize_t n = sp < 0 ? -1 : H5Sget_simple_extent_npoints(sp);
  if (sp >= 0) msc_h5_close_keep(H5Sclose, sp);
  if (n < 0) {
    msc_h5_fail(err, "H5Sget_simple_extent_npoints", "checkpoint %s", name);
    H5Dclose(ds);
    return -1;
  }
  void *buf = malloc(n ? (size_t)n : 1);
  if (!buf) {
    H5Dclose(ds);
    return msc_error_set(err, "", "checkpoint %s: out of memory for %lld bytes", name, (long long)n);
  }
  uint64_t sum = 0;
  int rc = 0;
  if (H5Dread(ds, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0)
    rc = msc_h5_fail(err, "H5Dread", "checkpoint %s", name);
  if (!rc) rc = msc_h5_read_attr_u64(ds, "fnv1a64", &sum, err);
  if (!rc && sum != msc_fnv1a64(buf, (size_t)n))
    rc = msc_error_set(err, "", "checkpoint %s: checksum mismatch (the file is damaged)", name);
  H5Dclose(ds);
  if (rc) {
    free(buf);
    return -1;
  }
  *data = buf;
  *size = (size_t)n;
  return 0;
}

static int read_file(const char *path, msc_checkpoint *ck, msc_error *err) {
  hid_t fapl = msc_h5_fapl(err);
  if (fapl < 0) return -1;
  hid_t file = H5Fopen(path, H5F_ACC_RDONLY, fapl);
  msc_h5_close_keep(H5Pclose, fapl);
  if (file < 0) return msc_h5_fail(err, "H5Fopen", "checkpoint %s", path);
  int64_t step = 0, records = 0, stages = 0, snaps = 0, fv = 0;
  int rc = msc_h5_read_attr_i64(file, "format_version", &fv, 1, err);
  if (!rc && fv != MSC_H5_FORMAT_VERSION)
    rc = msc_error_set(err, "", "checkpoint %s: format version %lld, this build reads %d", path,
                       (long long)fv, MSC_H5_FORMAT_VERSION);
  if (!rc) rc = msc_h5_read_attr_i64(file, "step", &step, 1, err);
  if (!rc) rc = msc_h5_read_attr_i64(file, "records", &records, 1, err);
  if (!rc) rc = msc_h5_read_attr_i64(file, "stages", &stages, 1, err);
  if (!rc) rc = msc_h5_read_attr_i64(file, "snapshots", &snaps, 1, err);
  void *data[3] = {NULL, NULL, NULL};
  size_t size[3] = {0, 0, 0};
  for (int i = 0; i < 3 && !rc; i++) rc = read_blob(file, blob_names[i], &data[i], &size[i], err);
  H5Fclose(file);
  if (rc) {
    for (int i = 0; i < 3; i++) free(data[i]);
    return -1;
  }
  ck->step = (long)step;
  ck->records = (long)records;
  ck->stages = (int)stages;
  ck->snapshots = (int)snaps;
  ck->lattice_state = data[0];
  ck->lattice_size = size[0];
  ck->dem_state = data[1];
  ck->dem_size = size[1];
  ck->run_state = data[2];
  ck->run_size = size[2];
  return 0;
}

int msc_checkpoint_read(const char *path, msc_checkpoint *ck, msc_error *err) {
  if (!path || !ck) return msc_error_set(err, "", "msc_checkpoint_read: no path or checkpoint");
  memset(ck, 0, sizeof *ck);
  if (access(path, R_OK)) return msc_error_set(err, "", "checkpoint %s: no such readable file", path);
  quiet q;
  quiet_on(&q);
  int rc = read_file(path, ck, err);
  quiet_off(&q);
  return rc;
}

void msc_checkpoint_release(msc_checkpoint *ck) {
  if (!ck) return;
  free((void *)ck->lattice_state);
  free((void *)ck->dem_state);
  free((void *)ck->run_state);
  ck->lattice_state = ck->dem_state = ck->run_state = NULL;
  ck->lattice_size = ck->dem_size = ck->run_size = 0;
}
