/* Results in HDF5 (docs/results.md): series appended live, per-grain, stress and cluster datasets per record,
 * stage-end values, snapshots with an XDMF sidecar; checkpoints written atomically. One writer thread per
 * file, fed by a queue; every append is flushed so a reader (or a kill -9) never finds a corrupt file. */
#ifndef MENISCUS_H5IO_H
#define MENISCUS_H5IO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "meniscus/error.h"
#include "meniscus/observe.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Version of the layout in docs/results.md: the root attribute format_version (also in checkpoints). */
#define MSC_H5_FORMAT_VERSION 1

typedef struct msc_h5_meta {
  const char *spec_json;    /* the submitted JSON text */
  const char *lattice_json; /* lattice parameters as JSON text (engine writes a small JSON by hand) */
  const char *plan_text;    /* msc_plan_describe output */
  const char *stability_text;
  const char *version, *commit, *device;
  int n_grains;
  const double *grain_radius; /* n_grains, m */
  int grid[3];                /* lattice cells per axis (0 for dry) */
  double dx;                  /* m */
  double origin[3];           /* m */
  /* the sample region of /series/saturation, /series/water_content and /stages/saturation
   * (docs/observables.md): its rule ("domain", "packing", "box"; NULL: no attributes), its box in m (clipped
   * to the lattice) and its volume in cells */
  const char *saturation_rule;
  double saturation_lo[3], saturation_hi[3];
  double saturation_cells;
} msc_h5_meta;

typedef struct msc_snapshot {
  long step;
  double time;
  int n[3];
  double dx, origin[3];
  const double *phi, *pressure, *velocity; /* NULL when not asked; velocity is 3n interleaved; SI */
  const uint8_t *solid;
} msc_snapshot;

typedef struct msc_h5_writer msc_h5_writer;

/* Creates (truncating) path. With resume, opens an existing file and drops records with seq >= keep_records
 * and stage entries >= keep_stages so a resumed run continues without gap or duplicate. */
int msc_h5_open(const char *path, const msc_h5_meta *meta, bool resume, long keep_records, int keep_stages,
                int keep_snapshots, msc_h5_writer **out, msc_error *err);
int msc_h5_append_record(msc_h5_writer *w, const msc_record *rec, msc_error *err);
int msc_h5_append_stage(msc_h5_writer *w, const msc_stage_result *res, msc_error *err);
int msc_h5_write_snapshot(msc_h5_writer *w, const msc_snapshot *snap, msc_error *err);
/* Blocks until everything queued so far is written and flushed. */
int msc_h5_flush(msc_h5_writer *w, msc_error *err);
/* How the run stands, as the root attributes run_status ("running", then msc_run_status_name's word at the
 * end) and run_message (why it ended, "" when it succeeded), written and flushed in order with the records:
 * a file whose run was killed still says "running" (docs/results.md). */
int msc_h5_set_outcome(msc_h5_writer *w, const char *status, const char *message, msc_error *err);
/* Flushes, closes, writes the XDMF sidecar (path + ".xdmf" with the .h5 replaced) and frees. */
int msc_h5_close(msc_h5_writer *w, msc_error *err);
/* Appends are asynchronous: a failure in the writer thread (disk full ...) is reported by the next append,
 * flush or close call, and every call after it; records given after a failure are dropped.
 * keep_records / keep_stages / keep_snapshots < 0 on resume: keep every complete entry the file holds. */

/* The XDMF sidecar's name for a results file: a trailing .h5/.hdf5/.hdf becomes .xdmf, otherwise .xdmf is
 * appended. 0, or -1 when out is too small. */
int msc_h5_sidecar_path(const char *h5path, char *out, size_t size);

/* ---- checkpoints: a separate HDF5 file, written to path.tmp then renamed ---- */
/* fsync of a file or folder opened with flags (O_RDONLY, | O_DIRECTORY): what makes a rename durable; -1 on
 * failure (errno set). Also used by the MPI checkpoint sets' manifest (engine/mpi/checkpoint_set.c). */
int msc_fsync_path(const char *path, int flags);
typedef struct msc_checkpoint {
  const void *lattice_state;
  size_t lattice_size; /* backend save_state blob */
  const void *dem_state;
  size_t dem_size; /* DEM state blob (or NULL) */
  const void *run_state;
  size_t run_size; /* protocol cursor: stage, counters, rng, series cursor */
  long step;
  long records;  /* series records written so far */
  int stages;    /* stage results written so far */
  int snapshots; /* snapshots written so far */
} msc_checkpoint;

int msc_checkpoint_write(const char *path, const msc_checkpoint *ck, msc_error *err);
/* Fills ck with malloc'd blobs; free them with msc_checkpoint_release. */
int msc_checkpoint_read(const char *path, msc_checkpoint *ck, msc_error *err);
void msc_checkpoint_release(msc_checkpoint *ck);

#ifdef __cplusplus
}
#endif
#endif
