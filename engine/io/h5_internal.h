/* Internals of the results writer (engine/io): the job queue between callers and the writer thread, the
 * writer's state (touched only by its thread once open returns), and the HDF5 helpers shared by the io files.
 * Not a public header. */
#ifndef MSC_IO_H5_INTERNAL_H
#define MSC_IO_H5_INTERNAL_H

#include <hdf5.h>
#include <pthread.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "meniscus/error.h"
#include "meniscus/h5io.h"
#include "meniscus/observe.h"

/* ---- jobs and the bounded queue (write_queue.c) ---- */
typedef enum msc_job_kind {
  MSC_JOB_RECORD,
  MSC_JOB_STAGE,
  MSC_JOB_SNAPSHOT,
  MSC_JOB_FLUSH,
  MSC_JOB_OUTCOME, /* data: status '\0' message '\0' */
  MSC_JOB_CLOSE
} msc_job_kind;

/* The /clusters rows of one record, deep-copied from its msc_clusters (h5_clusters.c): liquid clusters first,
 * then gas. One owned block (data). */
typedef struct msc_cluster_rows {
  int n;         /* clusters */
  long n_refs;   /* touched-grain entries */
  int32_t *kind; /* n: 0 liquid, 1 gas */
  int32_t *id;   /* n: label within its phase */
  int32_t *n_grains;
  uint8_t *spans, *touches_boundary;
  double *volume;  /* n, m^3 */
  int32_t *grains; /* n_refs */
  void *data;
} msc_cluster_rows;

typedef struct msc_job {
  msc_job_kind kind;
  long ticket; /* position in the queue's history, 1, 2, ... */
  size_t bytes;
  struct msc_job *next;
  msc_record rec;            /* RECORD: arrays point into data */
  msc_cluster_rows clusters; /* RECORD: its /clusters rows */
  msc_stage_result stage;    /* STAGE: arrays point into data */
  msc_snapshot snap;         /* SNAPSHOT: arrays point into data */
  unsigned snap_flags;       /* SNAPSHOT: MSC_RECORD_NONFINITE when a field held a non-finite value */
  void *data;                /* one owned block */
} msc_job;

typedef struct msc_wqueue {
  pthread_mutex_t mu;
  pthread_cond_t changed; /* any push, pop or completion */
  msc_job *head, *tail;
  size_t count, bytes, max_count, max_bytes;
  long pushed, completed;
  /* the first error the writer thread met: every later call reports it */
  bool failed;
  msc_error error;
} msc_wqueue;

int msc_wqueue_init(msc_wqueue *q, size_t max_count, size_t max_bytes);
void msc_wqueue_destroy(msc_wqueue *q);
/* Blocks while the queue is full; returns the job's ticket. */
long msc_wqueue_push(msc_wqueue *q, msc_job *job);
/* Blocks until a job is there. */
msc_job *msc_wqueue_pop(msc_wqueue *q);
void msc_wqueue_complete(msc_wqueue *q, long ticket);
/* Blocks until the job with this ticket is complete. */
void msc_wqueue_wait(msc_wqueue *q, long ticket);
void msc_wqueue_fail(msc_wqueue *q, const msc_error *err);
/* 0 when no failure so far, else copies the failure into err and returns -1. */
int msc_wqueue_status(msc_wqueue *q, msc_error *err);
void msc_job_free(msc_job *job);

/* ---- the writer ---- */
enum {
  MSC_N_SERIES = 17,
  MSC_N_GRAIN_SETS = 6,
  MSC_N_STRESS = 3,
  MSC_N_STAGE_COLS = 7,
  MSC_N_STAGE_SCALARS = 9,
  MSC_N_STAGE_FORCES = 4, /* force, its suction and tension parts, torque */
  MSC_N_CLUSTER_REC = 2,  /* /clusters/{first,count}: one row per record */
  MSC_N_CLUSTER_COLS = 8, /* /clusters/{record,kind,id,volume,n_grains,grains_first,spans,touches_boundary} */
};

typedef struct msc_snapinfo {
  int k;
  long step;
  double time;
  int n[3];
  double dx, origin[3];
  bool has[4]; /* phi, pressure, velocity, solid */
} msc_snapinfo;

struct msc_h5_writer {
  char *path;
  msc_wqueue q;
  pthread_t thread;
  bool thread_started;
  msc_job *close_job; /* allocated at open so closing never needs memory */
  /* open parameters, read by the thread while msc_h5_open waits */
  const msc_h5_meta *meta;
  bool resume;
  long keep_records;
  int keep_stages, keep_snapshots;
  int open_state; /* 0 pending, 1 open, -1 failed */
  msc_error open_error;
  /* ---- from here on, only the writer thread ---- */
  int lock_fd; /* the results file, opened for flock: held exclusively while a record is written and flushed
                */
  bool locked;
  bool lock_patient; /* false after a wait for readers timed out, until the lock is had again */
  hid_t file;
  hid_t series[MSC_N_SERIES];
  hid_t grains[MSC_N_GRAIN_SETS]; /* position velocity force force_suction force_tension torque */
  hid_t radius;
  bool radius_written;
  hid_t stress[MSC_N_STRESS];
  hid_t stage_scalar[MSC_N_STAGE_SCALARS]; /* the columns, then name, then flags */
  hid_t stage_force[MSC_N_STAGE_FORCES];
  hid_t cluster_rec[MSC_N_CLUSTER_REC];
  hid_t cluster_col[MSC_N_CLUSTER_COLS];
  hid_t cluster_grains;
  long n_cluster_rows, n_cluster_refs; /* rows in the cluster table and in /clusters/grains */
  int n_grains;
  long n_records;
  int n_stages;
  int n_snapshots;
  msc_snapinfo *snaps;
  int snaps_cap;
};

/* per-series table (h5_series.c) */
typedef enum msc_col_type { MSC_COL_F64, MSC_COL_I64, MSC_COL_I32, MSC_COL_U32, MSC_COL_REGIME } msc_col_type;
typedef struct msc_column {
  const char *name;
  msc_col_type type;
  size_t offset; /* into msc_record or msc_stage_result */
  const char *units;
  const char *description;
} msc_column;
extern const msc_column msc_series_columns[MSC_N_SERIES];
extern const msc_column msc_stage_columns[MSC_N_STAGE_COLS];
extern const char *const msc_grain_set_names[MSC_N_GRAIN_SETS];
extern const char *const msc_stress_names[MSC_N_STRESS];
extern const char *const msc_regime_names_h5[5];

/* thread-side operations */
int msc_h5w_create_layout(msc_h5_writer *w, const msc_h5_meta *meta, msc_error *err);
int msc_h5w_open_layout(msc_h5_writer *w, msc_error *err); /* resume: opens every dataset, truncates */
int msc_h5w_write_record(msc_h5_writer *w, const msc_record *rec, const msc_cluster_rows *clusters,
                         msc_error *err);
int msc_h5w_write_stage(msc_h5_writer *w, const msc_stage_result *st, unsigned flags, msc_error *err);
int msc_h5w_write_snapshot(msc_h5_writer *w, const msc_snapshot *snap, unsigned flags, msc_error *err);
int msc_h5w_load_snapshots(msc_h5_writer *w, msc_error *err); /* resume: drops k >= keep, lists the rest */
/* /clusters (h5_clusters.c) */
void msc_h5w_clusters_init(msc_h5_writer *w); /* every id -1 */
int msc_h5w_create_clusters(msc_h5_writer *w, hid_t time_ds, msc_error *err);
int msc_h5w_open_clusters(msc_h5_writer *w, msc_error *err); /* resume: opens the datasets */
/* resume: after the record datasets (first, count among them) hold `records` rows, cuts the table to match */
int msc_h5w_truncate_clusters(msc_h5_writer *w, long records, msc_error *err);
int msc_h5w_write_clusters(msc_h5_writer *w, const msc_cluster_rows *rows, long seq, hsize_t row,
                           msc_error *err);
void msc_h5w_close_clusters(msc_h5_writer *w);
/* caller side: deep copy of rec's cluster tables into rows (zero rows when the record has none) */
int msc_cluster_rows_copy(msc_cluster_rows *rows, const msc_record *rec, msc_error *err);
void msc_h5w_close_handles(msc_h5_writer *w);
int msc_xdmf_write(const char *h5path, const msc_snapinfo *snaps, int n, msc_error *err);

/* ---- HDF5 helpers (h5_util.c) ---- */
/* Fills err with "context: call failed: <HDF5 error stack>", clears the stack, returns -1. */
int msc_h5_fail(msc_error *err, const char *call, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* Runs an HDF5 call returning herr_t/hid_t; on a negative result returns from the function with msc_h5_fail.
 */
#define MSC_H5(call, ...)                                                                                    \
  do {                                                                                                       \
    if ((call) < 0) return msc_h5_fail(err, #call, __VA_ARGS__);                                             \
  } while (0)

int msc_h5_attr_str(hid_t obj, const char *name, const char *value, msc_error *err);
int msc_h5_attr_strs(hid_t obj, const char *name, const char *const *values, int n, msc_error *err);
int msc_h5_attr_f64(hid_t obj, const char *name, const double *v, int n, msc_error *err);
int msc_h5_attr_i64(hid_t obj, const char *name, const int64_t *v, int n, msc_error *err);
int msc_h5_attr_u64(hid_t obj, const char *name, uint64_t v, msc_error *err);
int msc_h5_read_attr_f64(hid_t obj, const char *name, double *v, int n, msc_error *err);
int msc_h5_read_attr_i64(hid_t obj, const char *name, int64_t *v, int n, msc_error *err);
int msc_h5_read_attr_u64(hid_t obj, const char *name, uint64_t *v, msc_error *err);
/* units + description attributes */
int msc_h5_describe(hid_t ds, const char *units, const char *description, msc_error *err);
/* A scalar variable-length UTF-8 string dataset. */
int msc_h5_text_dataset(hid_t loc, const char *name, const char *text, const char *description,
                        msc_error *err);
/* A chunked dataset, unlimited along dim 0 (created with 0 rows); returns the id or -1. */
hid_t msc_h5_append_dataset(hid_t loc, const char *name, hid_t ftype, int rank, const hsize_t *rest,
                            hsize_t chunk0, const char *units, const char *description, msc_error *err);
/* Extends ds along dim 0 to row + 1 and writes one row (rank-1 dims rest). */
int msc_h5_write_row(hid_t ds, hid_t mtype, hsize_t row, int rank, const hsize_t *rest, const void *buf,
                     const char *what, msc_error *err);
/* Extends a 1-D ds to row0 + n and writes n values (nothing when n = 0). */
int msc_h5_write_rows(hid_t ds, hid_t mtype, hsize_t row0, hsize_t n, const void *buf, const char *what,
                      msc_error *err);
hid_t msc_h5_fapl(msc_error *err);
/* Closes id while keeping the thread's HDF5 error stack (for cleanup between a failed call and msc_h5_fail).
 */
void msc_h5_close_keep(herr_t (*close_fn)(hid_t), hid_t id);
uint64_t msc_fnv1a64(const void *data, size_t n);

#endif
