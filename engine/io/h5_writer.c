/* The results writer's public face: msc_h5_open starts one writer thread per file and waits until the file
 * is created (or reopened and truncated for a resume); the append calls deep-copy their argument (non-finite
 * values become NaN and set MSC_RECORD_NONFINITE), queue it and return; the thread writes each job and
 * flushes the file after it. A failure in the thread is kept and reported by every later call. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <time.h>
#include <unistd.h>

#include "io/h5_internal.h"

enum { QUEUE_MAX_JOBS = 64 };
#define QUEUE_MAX_BYTES ((size_t)512 << 20)

static unsigned clean_copy(double *dst, const double *src, size_t n) {
  unsigned bad = 0;
  if (!src) {
    for (size_t i = 0; i < n; i++) dst[i] = NAN;
    return 0;
  }
  for (size_t i = 0; i < n; i++) {
    double v = src[i];
    if (!isfinite(v)) {
      v = NAN;
      bad = 1;
    }
    dst[i] = v;
  }
  return bad;
}

static unsigned clean_scalar(double *v) {
  if (isfinite(*v)) return 0;
  *v = NAN;
  return 1;
}

static void fail_prefixed(msc_h5_writer *w, const msc_error *e) {
  msc_error p;
  msc_error_set(&p, e->path, "results file %s: %s", w->path, e->message);
  msc_wqueue_fail(&w->q, &p);
}

/* Readers that open the file the default way (h5py, h5dump: HDF5 takes a shared flock and keeps it while
 * open) never see a half-flushed file: the writer holds an exclusive flock on it while it writes a job and
 * flushes, so such a reader either fails to open at once ("unable to lock file": retry) or sees a consistent
 * file for as long as it keeps it open. A reader that keeps the file open delays the writer by at most
 * READER_WAIT_MS; after such a timeout the writer only tries once per job (no wait) until it gets the lock
 * again, so a reader left open in a notebook costs one delay, not one per record. Where flock is not
 * supported (some network file systems) there is no guard. */
enum { READER_WAIT_MS = 1000, LOCK_POLL_US = 100 };

static double mono_ms(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return 1e3 * (double)ts.tv_sec + 1e-6 * (double)ts.tv_nsec;
}

static void guard_on(msc_h5_writer *w, bool create) {
  if (w->lock_fd < 0) {
    w->lock_fd = open(w->path, O_RDONLY | O_CLOEXEC | (create ? O_CREAT : 0), 0644);
    if (w->lock_fd < 0) return;
  }
  double deadline = w->lock_patient ? mono_ms() + READER_WAIT_MS : 0;
  for (;;) {
    if (flock(w->lock_fd, LOCK_EX | LOCK_NB) == 0) {
      w->locked = true;
      w->lock_patient = true;
      return;
    }
    if (errno != EWOULDBLOCK && errno != EINTR) return;
    if (mono_ms() >= deadline) {
      w->lock_patient = false;
      return;
    }
    struct timespec ts = {0, LOCK_POLL_US * 1000L};
    nanosleep(&ts, NULL);
  }
}

static void guard_off(msc_h5_writer *w) {
  if (w->locked) flock(w->lock_fd, LOCK_UN);
  w->locked = false;
}

static void guard_close(msc_h5_writer *w) {
  guard_off(w);
  if (w->lock_fd >= 0) close(w->lock_fd);
  w->lock_fd = -1;
}

static int flush_file(msc_h5_writer *w, msc_error *err) {
  MSC_H5(H5Fflush(w->file, H5F_SCOPE_GLOBAL), "flushing");
  return 0;
}

static void set_open_state(msc_h5_writer *w, int state) {
  pthread_mutex_lock(&w->q.mu);
  w->open_state = state;
  pthread_cond_broadcast(&w->q.changed);
  pthread_mutex_unlock(&w->q.mu);
}

static int write_outcome(msc_h5_writer *w, const char *data, msc_error *err) {
  hid_t root = H5Gopen2(w->file, "/", H5P_DEFAULT);
  if (root < 0) return msc_h5_fail(err, "H5Gopen2", "/ for the run status");
  int rc = msc_h5_attr_str(root, "run_status", data, err);
  if (!rc) rc = msc_h5_attr_str(root, "run_message", data + strlen(data) + 1, err);
  H5Gclose(root);
  return rc;
}

static void *writer_main(void *arg) {
  msc_h5_writer *w = arg;
  /* this thread's HDF5 error stack: no automatic printing, msc_h5_fail turns it into messages */
  H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
  msc_error err;
  msc_error_clear(&err);
  guard_on(w, !w->resume);
  int rc = w->resume ? msc_h5w_open_layout(w, &err) : msc_h5w_create_layout(w, w->meta, &err);
  if (!rc) rc = flush_file(w, &err);
  guard_off(w);
  if (!rc && w->resume) rc = msc_xdmf_write(w->path, w->snaps, w->n_snapshots, &err);
  if (rc) {
    msc_h5w_close_handles(w);
    guard_close(w);
    msc_error_set(&w->open_error, err.path, "results file %s: %s", w->path, err.message);
    set_open_state(w, -1);
    return NULL;
  }
  set_open_state(w, 1);
  for (;;) {
    msc_job *job = msc_wqueue_pop(&w->q);
    bool failed = msc_wqueue_status(&w->q, NULL) != 0;
    msc_error_clear(&err);
    rc = 0;
    msc_job_kind kind = job->kind;
    long ticket = job->ticket;
    if (!failed && kind != MSC_JOB_CLOSE) {
      guard_on(w, false);
      switch (kind) {
      case MSC_JOB_RECORD:
        rc = msc_h5w_write_record(w, &job->rec, &job->clusters, &err);
        if (!rc) rc = flush_file(w, &err);
        break;
      case MSC_JOB_STAGE:
        rc = msc_h5w_write_stage(w, &job->stage, job->snap_flags, &err);
        if (!rc) rc = flush_file(w, &err);
        break;
      case MSC_JOB_SNAPSHOT:
        rc = msc_h5w_write_snapshot(w, &job->snap, job->snap_flags, &err);
        if (!rc) rc = flush_file(w, &err);
        if (!rc) rc = msc_xdmf_write(w->path, w->snaps, w->n_snapshots, &err);
        break;
      case MSC_JOB_FLUSH:
        rc = flush_file(w, &err);
        break;
      case MSC_JOB_OUTCOME:
        rc = write_outcome(w, job->data, &err);
        if (!rc) rc = flush_file(w, &err);
        break;
      case MSC_JOB_CLOSE:
        break;
      }
      guard_off(w);
      if (rc) fail_prefixed(w, &err);
    }
    msc_job_free(job);
    if (kind == MSC_JOB_CLOSE) {
      msc_error_clear(&err);
      rc = 0;
      guard_on(w, false);
      if (w->file >= 0 && H5Fflush(w->file, H5F_SCOPE_GLOBAL) < 0)
        rc = msc_h5_fail(&err, "H5Fflush", "closing");
      hid_t file = w->file;
      w->file = -1;
      msc_h5w_close_handles(w);
      if (file >= 0 && H5Fclose(file) < 0 && !rc) rc = msc_h5_fail(&err, "H5Fclose", "closing");
      guard_close(w);
      if (!rc) rc = msc_xdmf_write(w->path, w->snaps, w->n_snapshots, &err);
      if (rc) fail_prefixed(w, &err);
      msc_wqueue_complete(&w->q, ticket);
      return NULL;
    }
    msc_wqueue_complete(&w->q, ticket);
  }
}

static void writer_free(msc_h5_writer *w) {
  if (!w) return;
  msc_wqueue_destroy(&w->q);
  msc_job_free(w->close_job);
  free(w->snaps);
  free(w->path);
  free(w);
}

int msc_h5_open(const char *path, const msc_h5_meta *meta, bool resume, long keep_records, int keep_stages,
                int keep_snapshots, msc_h5_writer **out, msc_error *err) {
  if (!out) return msc_error_set(err, "", "msc_h5_open: no output pointer");
  *out = NULL;
  if (!path || !path[0]) return msc_error_set(err, "", "msc_h5_open: no path");
  if (!resume && !meta)
    return msc_error_set(err, "", "msc_h5_open %s: a new results file needs its metadata", path);
  if (meta && (meta->n_grains < 0 || (meta->n_grains > 0 && meta->n_grains > INT32_MAX / 64)))
    return msc_error_set(err, "", "msc_h5_open %s: invalid grain count %d", path, meta->n_grains);
  msc_h5_writer *w = calloc(1, sizeof *w);
  if (!w) return msc_error_set(err, "", "msc_h5_open %s: out of memory", path);
  w->path = strdup(path);
  if (!w->path) {
    free(w);
    return msc_error_set(err, "", "msc_h5_open %s: out of memory", path);
  }
  if (msc_wqueue_init(&w->q, QUEUE_MAX_JOBS, QUEUE_MAX_BYTES)) {
    free(w->path);
    free(w);
    return msc_error_set(err, "", "msc_h5_open %s: cannot create the queue's mutex", path);
  }
  w->meta = meta;
  w->resume = resume;
  w->keep_records = keep_records;
  w->keep_stages = keep_stages;
  w->keep_snapshots = keep_snapshots;
  w->n_grains = meta ? meta->n_grains : 0;
  w->close_job = calloc(1, sizeof *w->close_job);
  if (!w->close_job) {
    writer_free(w);
    return msc_error_set(err, "", "msc_h5_open %s: out of memory", path);
  }
  w->file = -1;
  w->lock_fd = -1;
  w->lock_patient = true;
  w->radius = -1;
  for (int i = 0; i < MSC_N_SERIES; i++) w->series[i] = -1;
  for (int i = 0; i < MSC_N_GRAIN_SETS; i++) w->grains[i] = -1;
  for (int i = 0; i < MSC_N_STRESS; i++) w->stress[i] = -1;
  for (int i = 0; i < MSC_N_STAGE_SCALARS; i++) w->stage_scalar[i] = -1;
  for (int i = 0; i < MSC_N_STAGE_FORCES; i++) w->stage_force[i] = -1;
  msc_h5w_clusters_init(w);
  if (pthread_create(&w->thread, NULL, writer_main, w)) {
    writer_free(w);
    return msc_error_set(err, "", "msc_h5_open %s: cannot start the writer thread", path);
  }
  w->thread_started = true;
  pthread_mutex_lock(&w->q.mu);
  while (w->open_state == 0) pthread_cond_wait(&w->q.changed, &w->q.mu);
  int state = w->open_state;
  pthread_mutex_unlock(&w->q.mu);
  w->meta = NULL; /* the caller's metadata is not kept */
  if (state < 0) {
    pthread_join(w->thread, NULL);
    if (err) *err = w->open_error;
    writer_free(w);
    return -1;
  }
  *out = w;
  return 0;
}

static msc_job *job_new(msc_job_kind kind, size_t data_bytes, msc_error *err) {
  msc_job *j = calloc(1, sizeof *j);
  if (!j) {
    msc_error_set(err, "", "results writer: out of memory");
    return NULL;
  }
  j->kind = kind;
  if (data_bytes) {
    j->data = malloc(data_bytes);
    if (!j->data) {
      free(j);
      msc_error_set(err, "", "results writer: out of memory for %zu bytes", data_bytes);
      return NULL;
    }
  }
  j->bytes = data_bytes + sizeof *j;
  return j;
}

int msc_h5_append_record(msc_h5_writer *w, const msc_record *rec, msc_error *err) {
  if (!w || !rec) return msc_error_set(err, "", "msc_h5_append_record: no writer or record");
  if (msc_wqueue_status(&w->q, err)) return -1;
  /* a record without grain data (n_grains 0) in a file with grains: its grain rows are NaN */
  if (rec->n_grains != w->n_grains && rec->n_grains != 0)
    return msc_error_set(err, "", "results file %s: record %ld has %d grains, the file %d", w->path, rec->seq,
                         rec->n_grains, w->n_grains);
  bool has_grains = rec->n_grains > 0;
  size_t n = (size_t)w->n_grains;
  msc_job *j = job_new(MSC_JOB_RECORD, n ? (1 + 6 * 3) * n * sizeof(double) : 0, err);
  if (!j) return -1;
  msc_record *c = &j->rec;
  *c = *rec;
  c->stage_name[sizeof c->stage_name - 1] = '\0';
  unsigned bad = 0;
  bad |= clean_scalar(&c->time) | clean_scalar(&c->volume_liquid) | clean_scalar(&c->saturation);
  bad |= clean_scalar(&c->water_content) | clean_scalar(&c->suction) | clean_scalar(&c->p_cap);
  bad |= clean_scalar(&c->chi) | clean_scalar(&c->residual) | clean_scalar(&c->max_velocity);
  bad |= clean_scalar(&c->mlups);
  bad |= clean_copy(c->stress_total, rec->stress_total, 9) |
         clean_copy(c->stress_contact, rec->stress_contact, 9);
  bad |= clean_copy(c->stress_capillary, rec->stress_capillary, 9);
  c->n_grains = w->n_grains;
  if (n) {
    double *d = j->data;
    const double *radius = has_grains ? rec->radius : NULL;
    bad |= clean_copy(d, radius, n);
    c->radius = radius ? d : NULL;
    const double *src[6] = {NULL, NULL, NULL, NULL, NULL, NULL};
    if (has_grains) {
      src[0] = rec->position;
      src[1] = rec->velocity;
      src[2] = rec->force;
      src[3] = rec->force_suction;
      src[4] = rec->force_tension;
      src[5] = rec->torque;
    }
    const double **dst[6] = {&c->position,      &c->velocity,      &c->force,
                             &c->force_suction, &c->force_tension, &c->torque};
    for (int s = 0; s < 6; s++) {
      double *p = d + n + (size_t)s * 3 * n;
      bad |= clean_copy(p, src[s], 3 * n);
      *dst[s] = p;
    }
  } else {
    c->radius = c->position = c->velocity = c->force = c->force_suction = c->force_tension = c->torque = NULL;
  }
  if (bad) c->flags |= MSC_RECORD_NONFINITE;
  c->liquid_clusters = c->gas_clusters = NULL; /* the caller's; their rows are copied below */
  if (msc_cluster_rows_copy(&j->clusters, rec, err)) {
    msc_job_free(j);
    return -1;
  }
  j->bytes += (size_t)j->clusters.n * 24 + (size_t)j->clusters.n_refs * 4;
  msc_wqueue_push(&w->q, j);
  return 0;
}

int msc_h5_append_stage(msc_h5_writer *w, const msc_stage_result *res, msc_error *err) {
  if (!w || !res) return msc_error_set(err, "", "msc_h5_append_stage: no writer or stage result");
  if (msc_wqueue_status(&w->q, err)) return -1;
  if (res->n_grains != w->n_grains && res->n_grains != 0)
    return msc_error_set(err, "", "results file %s: stage %d has %d grains, the file %d", w->path, res->index,
                         res->n_grains, w->n_grains);
  bool has_grains = res->n_grains > 0;
  size_t n = (size_t)w->n_grains;
  msc_job *j = job_new(MSC_JOB_STAGE, 12 * n * sizeof(double), err);
  if (!j) return -1;
  msc_stage_result *c = &j->stage;
  *c = *res;
  c->n_grains = w->n_grains;
  c->name[sizeof c->name - 1] = '\0';
  unsigned bad = clean_scalar(&c->time) | clean_scalar(&c->volume_liquid) | clean_scalar(&c->saturation) |
                 clean_scalar(&c->suction);
  if (n) {
    double *d = j->data;
    bad |= clean_copy(d, has_grains ? res->force : NULL, 3 * n) |
           clean_copy(d + 3 * n, has_grains ? res->force_suction : NULL, 3 * n) |
           clean_copy(d + 6 * n, has_grains ? res->force_tension : NULL, 3 * n) |
           clean_copy(d + 9 * n, has_grains ? res->torque : NULL, 3 * n);
    c->force = d;
    c->force_suction = d + 3 * n;
    c->force_tension = d + 6 * n;
    c->torque = d + 9 * n;
  } else {
    c->force = c->force_suction = c->force_tension = c->torque = NULL;
  }
  j->snap_flags = bad ? MSC_RECORD_NONFINITE : 0;
  msc_wqueue_push(&w->q, j);
  return 0;
}

int msc_h5_write_snapshot(msc_h5_writer *w, const msc_snapshot *snap, msc_error *err) {
  if (!w || !snap) return msc_error_set(err, "", "msc_h5_write_snapshot: no writer or snapshot");
  if (msc_wqueue_status(&w->q, err)) return -1;
  size_t cells = 1;
  for (int i = 0; i < 3; i++) {
    if (snap->n[i] <= 0 || (size_t)snap->n[i] > SIZE_MAX / 64 / cells)
      return msc_error_set(err, "", "results file %s: snapshot grid %d x %d x %d is invalid", w->path,
                           snap->n[0], snap->n[1], snap->n[2]);
    cells *= (size_t)snap->n[i];
  }
  if (!(snap->dx > 0) || !isfinite(snap->dx))
    return msc_error_set(err, "", "results file %s: snapshot dx %g is invalid", w->path, snap->dx);
  size_t bytes = 0;
  if (snap->phi) bytes += cells * sizeof(double);
  if (snap->pressure) bytes += cells * sizeof(double);
  if (snap->velocity) bytes += 3 * cells * sizeof(double);
  if (snap->solid) bytes += cells;
  msc_job *j = job_new(MSC_JOB_SNAPSHOT, bytes, err);
  if (!j) return -1;
  msc_snapshot *c = &j->snap;
  *c = *snap;
  unsigned bad = clean_scalar(&c->time);
  char *p = j->data;
  if (snap->phi) {
    bad |= clean_copy((double *)p, snap->phi, cells);
    c->phi = (const double *)p;
    p += cells * sizeof(double);
  }
  if (snap->pressure) {
    bad |= clean_copy((double *)p, snap->pressure, cells);
    c->pressure = (const double *)p;
    p += cells * sizeof(double);
  }
  if (snap->velocity) {
    bad |= clean_copy((double *)p, snap->velocity, 3 * cells);
    c->velocity = (const double *)p;
    p += 3 * cells * sizeof(double);
  }
  if (snap->solid) {
    memcpy(p, snap->solid, cells);
    c->solid = (const uint8_t *)p;
  }
  j->snap_flags = bad ? MSC_RECORD_NONFINITE : 0;
  msc_wqueue_push(&w->q, j);
  return 0;
}

int msc_h5_flush(msc_h5_writer *w, msc_error *err) {
  if (!w) return msc_error_set(err, "", "msc_h5_flush: no writer");
  msc_job *j = job_new(MSC_JOB_FLUSH, 0, err);
  if (!j) return -1;
  long t = msc_wqueue_push(&w->q, j);
  msc_wqueue_wait(&w->q, t);
  return msc_wqueue_status(&w->q, err);
}

int msc_h5_set_outcome(msc_h5_writer *w, const char *status, const char *message, msc_error *err) {
  if (!w) return msc_error_set(err, "", "msc_h5_set_outcome: no writer");
  const char *st = status ? status : "", *msg = message ? message : "";
  const size_t ns = strlen(st) + 1, nm = strlen(msg) + 1;
  msc_job *j = job_new(MSC_JOB_OUTCOME, ns + nm, err);
  if (!j) return -1;
  memcpy(j->data, st, ns);
  memcpy((char *)j->data + ns, msg, nm);
  long t = msc_wqueue_push(&w->q, j);
  msc_wqueue_wait(&w->q, t);
  return msc_wqueue_status(&w->q, err);
}

int msc_h5_close(msc_h5_writer *w, msc_error *err) {
  if (!w) return 0;
  msc_job *j = w->close_job;
  w->close_job = NULL;
  int rc = 0;
  j->kind = MSC_JOB_CLOSE;
  j->bytes = sizeof *j;
  long t = msc_wqueue_push(&w->q, j);
  msc_wqueue_wait(&w->q, t);
  pthread_join(w->thread, NULL);
  rc = msc_wqueue_status(&w->q, err);
  writer_free(w);
  return rc;
}

int msc_h5_sidecar_path(const char *h5path, char *out, size_t size) {
  if (!h5path || !out || !size) return -1;
  size_t len = strlen(h5path);
  static const char *const exts[] = {".h5", ".hdf5", ".hdf"};
  size_t stem = len;
  for (int i = 0; i < 3; i++) {
    size_t el = strlen(exts[i]);
    if (len > el && strcmp(h5path + len - el, exts[i]) == 0) {
      stem = len - el;
      break;
    }
  }
  int n = snprintf(out, size, "%.*s.xdmf", (int)stem, h5path);
  return n < 0 || (size_t)n >= size ? -1 : 0;
}
