/* The one daemon context and the job model shared by every module of meniscusd. There is no global mutable
 * state: everything hangs off msd_ctx, which is passed around (MHD callbacks get it as their closure).
 *
 * Locking: ctx->mu guards the job registry, the queue, the workers' assignment and each job's state field;
 * job->mu guards a job's series, stages, progress and its condition variable (streams wait on job->cond).
 * Lock order: ctx->mu before job->mu, never the reverse. */
#ifndef MSD_DAEMON_H
#define MSD_DAEMON_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>

#include <jansson.h>

#include "config.h"

struct MHD_Daemon;

typedef enum msd_state {
  MSD_QUEUED = 0,
  MSD_RUNNING,
  MSD_SUCCEEDED,
  MSD_FAILED,
  MSD_CANCELLED,
  MSD_N_STATES
} msd_state;
const char *msd_state_name(msd_state s);
bool msd_state_parse(const char *s, msd_state *out);
static inline bool msd_state_finished(msd_state s) {
  return s >= MSD_SUCCEEDED;
}

/* One series record: its JSON object (read-only once published) and its NDJSON line (with '\n'). */
typedef struct msd_rec {
  json_t *obj;
  char *line;
  size_t line_len;
  long offset; /* byte offset of the line in series.ndjson */
} msd_rec;

/* A stream or long-poll whose connection is suspended until the job changes (or its wake_at passes). */
struct MHD_Connection;
typedef struct msd_waiter {
  struct MHD_Connection *conn;
  struct msd_waiter *next;
  double wake_at; /* monotonic seconds; the ticker resumes it then */
  bool suspended; /* in the job's list and suspended in MHD */
} msd_waiter;

typedef enum msd_dev_kind { MSD_DEV_ANY = 0, MSD_DEV_CPU, MSD_DEV_CUDA } msd_dev_kind;

typedef struct msd_job {
  pthread_mutex_t mu;
  pthread_cond_t cond;
  int refs; /* guarded by ctx->mu */

  /* immutable after creation */
  char id[17];
  char owner[64];
  char dir[MSD_PATH];
  int priority;
  double created;
  char idem_key[129];
  char spec_sha[65];
  msd_dev_kind dev_kind;
  int dev_index; /* -1 any */
  size_t bytes_total;
  long cells;
  char name[128];
  json_t *plan, *stability, *lattice; /* from msc_run_prepare at submit; may be NULL */
  char backend[16];

  /* guarded by ctx->mu (and job->mu for writes so streams may read under job->mu) */
  msd_state state;
  bool resume; /* was running when the daemon stopped: continue from the checkpoint */
  bool cancel_requested;
  atomic_bool cancel_now; /* read by the engine's control callback without locks */
  char cancelled_by[64];
  bool deleted;
  int worker; /* index of the worker running it, -1 */

  /* guarded by job->mu */
  double started, finished;
  double progress, eta_s, mlups, steps_per_s, residual;
  char stage[64];
  int stage_index, n_stages;
  long step;
  char device[32];
  char device_note[160]; /* why the job runs where it does, e.g. "auto" fell back to the CPU; "" = none */
  bool has_error;
  char err_kind[32];
  char err_message[768];
  char err_pointer[256];
  long err_step;
  double gpu_seconds; /* accumulated by finished runs of this job */
  msd_rec *recs;
  long n_recs, cap_recs;
  json_t *stages;                 /* array of stage-end objects, each with "after_records" */
  unsigned long version;          /* bumped on every change; streams compare */
  unsigned long progress_version; /* bumped on progress */
  unsigned long state_version;    /* bumped on state changes */
  FILE *series_fp;
  FILE *log_fp;
  msd_waiter *waiters; /* suspended streams of this job */
} msd_job;

typedef struct msd_user {
  char name[64];
  char hash[65];
  bool admin;
} msd_user;

typedef struct msd_tokens {
  msd_user *users;
  int n;
} msd_tokens;

/* The caller of a request. */
typedef struct msd_identity {
  char user[64];
  bool admin;
} msd_identity;

typedef struct msd_worker {
  struct msd_ctx *ctx;
  int index;
  msd_dev_kind kind; /* CPU or CUDA */
  int device;        /* cuda index, -1 for cpu */
  char label[32];    /* "cpu:0", "cuda:1" */
  pthread_t thread;
  bool started;
  msd_job *job; /* guarded by ctx->mu */
} msd_worker;

#define MSD_STATUS_SLOTS 600
typedef struct msd_metrics {
  atomic_ulong http_by_status[MSD_STATUS_SLOTS];
  atomic_ulong records_total;
  atomic_ulong jobs_submitted;
  atomic_int streams_open;
} msd_metrics;

typedef struct msd_ctx {
  msd_config cfg;
  bool auth; /* tokens configured */
  pthread_rwlock_t tokens_lock;
  msd_tokens tokens;

  pthread_mutex_t mu;
  pthread_cond_t queue_cond;   /* workers wait for work */
  pthread_cond_t workers_cond; /* shutdown waits for workers to stop */
  msd_job **jobs;
  int n_jobs, cap_jobs;
  msd_worker *workers;
  int n_workers;
  int workers_active;

  atomic_int stopping; /* SIGTERM: no new jobs, running jobs checkpoint and stop */
  struct MHD_Daemon *mhd;
  int port;
  char jobs_dir[MSD_PATH];
  double started_at;
  char *tls_cert_pem, *tls_key_pem; /* kept for MHD's lifetime */
  msd_metrics metrics;
} msd_ctx;

/* ---- log.c ---- */
void msd_log(msd_ctx *ctx, const char *job_id, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* Also appends the line to the job's own log file. */
void msd_job_log(msd_ctx *ctx, msd_job *job, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* ---- auth.c ---- */
int msd_tokens_load(const char *path, msd_tokens *out, char *err, size_t errn);
void msd_tokens_free(msd_tokens *t);
int msd_tokens_reload(msd_ctx *ctx);
/* Maps a raw bearer token to a user; false when unknown. */
bool msd_auth_lookup(msd_ctx *ctx, const char *token, msd_identity *who);

/* ---- jobs.c ---- */
msd_job *msd_job_new(void);
void msd_job_ref(msd_ctx *ctx, msd_job *job);
void msd_job_unref(msd_ctx *ctx, msd_job *job);
/* Finds a job visible to who (NULL if absent or someone else's); takes a reference. */
msd_job *msd_job_find(msd_ctx *ctx, const char *id, const msd_identity *who);
/* Job object (DESIGN 5a). Caller holds ctx->mu or job->mu (state is written under both). full adds plan,
 * stability and lattice. */
json_t *msd_job_json(const msd_job *job, bool full);
/* The state.json object: the job object plus what a restart needs. Caller holds job->mu. */
json_t *msd_job_state_json(const msd_job *job);
int msd_job_persist(msd_ctx *ctx, msd_job *job); /* writes state.json atomically; takes job->mu */
void msd_job_set_error(msd_job *job, const char *kind, const char *message, const char *pointer, long step);
/* Appends a record (JSON object without "seq" handled by the caller) under job->mu. */
int msd_job_add_record(msd_ctx *ctx, msd_job *job, long seq, json_t *obj);
void msd_job_truncate_records(msd_job *job, long keep);
void msd_job_notify(msd_job *job);                /* bumps version, broadcasts; caller holds job->mu */
int msd_jobs_add(msd_ctx *ctx, msd_job *job);     /* caller holds ctx->mu */
void msd_jobs_remove(msd_ctx *ctx, msd_job *job); /* caller holds ctx->mu */
void msd_job_free(msd_job *job);

/* ---- store.c ---- */
/* Creates the job folder atomically (a hidden temp folder renamed into place) with spec.json and
 * state.json, both fsynced. */
int msd_store_create(msd_ctx *ctx, msd_job *job, const char *spec, size_t spec_len, char *err, size_t errn);
/* Rescans the data directory at start: loads every job, puts interrupted ones back in the queue. */
int msd_store_rescan(msd_ctx *ctx);
int msd_store_open_series(msd_ctx *ctx, msd_job *job, bool truncate_all);
int msd_store_load_series(msd_ctx *ctx, msd_job *job);
int msd_store_delete(msd_ctx *ctx, msd_job *job);
void msd_job_path(const msd_job *job, const char *file, char *out, size_t n);

/* ---- queue.c ---- */
/* Picks the next job for worker w (priority, then the user with the fewest running jobs, then age), or NULL.
 * Caller holds ctx->mu. */
msd_job *msd_queue_pick(msd_ctx *ctx, msd_worker *w);
int msd_queue_depth(msd_ctx *ctx); /* caller holds ctx->mu */
int msd_user_active_jobs(msd_ctx *ctx, const char *user);
double msd_user_gpu_hours(msd_ctx *ctx, const char *user);

/* ---- worker.c ---- */
int msd_workers_start(msd_ctx *ctx);
/* Asks running jobs to checkpoint and stop, waits up to timeout_s; returns the number still running. */
int msd_workers_stop(msd_ctx *ctx, double timeout_s);
size_t msd_host_memory_available(void);

/* ---- http.c ---- */
int msd_http_start(msd_ctx *ctx, char *err, size_t errn);
void msd_http_quiesce(msd_ctx *ctx);
void msd_http_stop(msd_ctx *ctx);

/* ---- stream.c ---- */
/* Resumes the job's suspended streams whose wake_at <= now (all of them for INFINITY). Caller holds job->mu.
 */
void msd_waiters_wake(msd_job *job, double now);
/* Resumes due streams of every job (heartbeats, long-poll deadlines); all = true resumes every one. */
void msd_streams_tick(msd_ctx *ctx, bool all);

/* ---- metrics.c ---- */
void msd_metrics_count_status(msd_ctx *ctx, unsigned status);
char *msd_metrics_render(msd_ctx *ctx);

/* ---- spec_glue.c: the one place that knows the API layer's spec parser ---- */
struct msc_scene;
/* Parses and validates a job spec; on failure returns -1 and *errors holds [{pointer, message}]. */
int msd_spec_parse(const char *text, size_t len, struct msc_scene *scene, json_t **errors);
/* msc_run_prepare + report JSON: fills job plan/stability/lattice/backend/bytes/cells. */
int msd_spec_prepare(const struct msc_scene *scene, msd_job *job, json_t **errors);

#endif
