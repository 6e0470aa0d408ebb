/* The job model: allocation, references, the job object of DESIGN 5a, state.json, and the in-memory series.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "daemon.h"
#include "util.h"

static const char *STATE_NAMES[MSD_N_STATES] = {"queued", "running", "succeeded", "failed", "cancelled"};

const char *msd_state_name(msd_state s) {
  return (s >= 0 && s < MSD_N_STATES) ? STATE_NAMES[s] : "unknown";
}

bool msd_state_parse(const char *s, msd_state *out) {
  for (int i = 0; i < MSD_N_STATES; i++)
    if (!strcmp(s, STATE_NAMES[i])) {
      *out = (msd_state)i;
      return true;
    }
  return false;
}

msd_job *msd_job_new(void) {
  msd_job *j = calloc(1, sizeof *j);
  if (!j) return NULL;
  if (pthread_mutex_init(&j->mu, NULL) != 0) {
    free(j);
    return NULL;
  }
  pthread_condattr_t ca;
  pthread_condattr_init(&ca);
  pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
  int rc = pthread_cond_init(&j->cond, &ca);
  pthread_condattr_destroy(&ca);
  if (rc != 0) {
    pthread_mutex_destroy(&j->mu);
    free(j);
    return NULL;
  }
  j->stages = json_array();
  if (!j->stages) {
    pthread_cond_destroy(&j->cond);
    pthread_mutex_destroy(&j->mu);
    free(j);
    return NULL;
  }
  j->refs = 1;
  j->worker = -1;
  j->dev_index = -1;
  j->eta_s = NAN;
  j->mlups = NAN;
  j->steps_per_s = NAN;
  j->residual = NAN;
  j->err_step = -1;
  return j;
}

void msd_job_free(msd_job *j) {
  if (!j) return;
  for (long i = 0; i < j->n_recs; i++) {
    json_decref(j->recs[i].obj);
    free(j->recs[i].line);
  }
  free(j->recs);
  json_decref(j->stages);
  json_decref(j->plan);
  json_decref(j->stability);
  json_decref(j->lattice);
  if (j->series_fp) fclose(j->series_fp);
  if (j->log_fp) fclose(j->log_fp);
  pthread_cond_destroy(&j->cond);
  pthread_mutex_destroy(&j->mu);
  free(j);
}

void msd_job_ref(msd_ctx *ctx, msd_job *job) {
  pthread_mutex_lock(&ctx->mu);
  job->refs++;
  pthread_mutex_unlock(&ctx->mu);
}

void msd_job_unref(msd_ctx *ctx, msd_job *job) {
  if (!job) return;
  pthread_mutex_lock(&ctx->mu);
  int left = --job->refs;
  pthread_mutex_unlock(&ctx->mu);
  if (left == 0) msd_job_free(job);
}

msd_job *msd_job_find(msd_ctx *ctx, const char *id, const msd_identity *who) {
  msd_job *found = NULL;
  pthread_mutex_lock(&ctx->mu);
  for (int i = 0; i < ctx->n_jobs; i++) {
    msd_job *j = ctx->jobs[i];
    if (!strcmp(j->id, id)) {
      if (who->admin || !strcmp(j->owner, who->user)) {
        found = j;
        j->refs++;
      }
      break;
    }
  }
  pthread_mutex_unlock(&ctx->mu);
  return found;
}

int msd_jobs_add(msd_ctx *ctx, msd_job *job) {
  if (ctx->n_jobs == ctx->cap_jobs) {
    int nc = ctx->cap_jobs ? ctx->cap_jobs * 2 : 64;
    msd_job **nj = realloc(ctx->jobs, (size_t)nc * sizeof *nj);
    if (!nj) return -1;
    ctx->jobs = nj;
    ctx->cap_jobs = nc;
  }
  ctx->jobs[ctx->n_jobs++] = job;
  return 0;
}

void msd_jobs_remove(msd_ctx *ctx, msd_job *job) {
  for (int i = 0; i < ctx->n_jobs; i++)
    if (ctx->jobs[i] == job) {
      memmove(&ctx->jobs[i], &ctx->jobs[i + 1], (size_t)(ctx->n_jobs - i - 1) * sizeof *ctx->jobs);
      ctx->n_jobs--;
      return;
    }
}

static void set_str(json_t *o, const char *k, const char *v) {
  json_object_set_new(o, k, v && *v ? json_string(v) : json_null());
}

json_t *msd_job_json(const msd_job *j, bool full) {
  json_t *o = json_object();
  if (!o) return NULL;
  json_object_set_new(o, "id", json_string(j->id));
  set_str(o, "name", j->name);
  json_object_set_new(o, "state", json_string(msd_state_name(j->state)));
  json_object_set_new(o, "owner", json_string(j->owner));
  json_object_set_new(o, "priority", json_integer(j->priority));
  json_object_set_new(o, "created_at", msd_json_time(j->created));
  json_object_set_new(o, "started_at", msd_json_time(j->started));
  json_object_set_new(o, "finished_at", msd_json_time(j->finished));
  json_object_set_new(o, "progress", msd_json_num(j->progress));
  set_str(o, "stage", j->stage);
  json_object_set_new(o, "stage_index", json_integer(j->stage_index));
  json_object_set_new(o, "n_stages", json_integer(j->n_stages));
  json_object_set_new(o, "step", json_integer(j->step));
  json_object_set_new(o, "eta_s", msd_json_num(j->eta_s));
  json_object_set_new(o, "mlups", msd_json_num(j->mlups));
  json_object_set_new(o, "steps_per_s", msd_json_num(j->steps_per_s));
  set_str(o, "device", j->device);
  if (j->device_note[0]) set_str(o, "device_note", j->device_note);
  json_object_set_new(o, "records", json_integer(j->n_recs));
  json_object_set_new(o, "memory_bytes", json_integer((json_int_t)j->bytes_total));
  json_object_set_new(o, "cells", json_integer(j->cells));
  if (j->has_error) {
    json_t *e = json_object();
    json_object_set_new(e, "kind", json_string(j->err_kind));
    json_object_set_new(e, "message", json_string(j->err_message));
    set_str(e, "pointer", j->err_pointer);
    json_object_set_new(e, "step", j->err_step >= 0 ? json_integer(j->err_step) : json_null());
    json_object_set_new(o, "error", e);
  } else {
    json_object_set_new(o, "error", json_null());
  }
  if (full) {
    set_str(o, "backend", j->backend);
    json_object_set_new(o, "plan", j->plan ? json_incref(j->plan) : json_null());
    json_object_set_new(o, "stability", j->stability ? json_incref(j->stability) : json_null());
    json_object_set_new(o, "lattice", j->lattice ? json_incref(j->lattice) : json_null());
    json_object_set_new(o, "stages", json_deep_copy(j->stages));
  }
  char link[128];
  json_t *links = json_object();
  snprintf(link, sizeof link, "/v1/jobs/%s", j->id);
  json_object_set_new(links, "self", json_string(link));
  snprintf(link, sizeof link, "/v1/jobs/%s/events", j->id);
  json_object_set_new(links, "events", json_string(link));
  snprintf(link, sizeof link, "/v1/jobs/%s/series", j->id);
  json_object_set_new(links, "series", json_string(link));
  snprintf(link, sizeof link, "/v1/jobs/%s/result", j->id);
  json_object_set_new(links, "result", json_string(link));
  json_object_set_new(o, "links", links);
  return o;
}

json_t *msd_job_state_json(const msd_job *j) {
  json_t *o = msd_job_json(j, true);
  if (!o) return NULL;
  json_t *in = json_object();
  json_object_set_new(in, "created_unix", json_real(j->created));
  json_object_set_new(in, "started_unix", json_real(j->started));
  json_object_set_new(in, "finished_unix", json_real(j->finished));
  json_object_set_new(in, "idempotency_key", json_string(j->idem_key));
  json_object_set_new(in, "spec_sha256", json_string(j->spec_sha));
  json_object_set_new(in, "resume", json_boolean(j->resume));
  json_object_set_new(in, "gpu_seconds", json_real(isfinite(j->gpu_seconds) ? j->gpu_seconds : 0));
  json_object_set_new(in, "cancelled_by", json_string(j->cancelled_by));
  json_object_set_new(in, "cancel_requested", json_boolean(j->cancel_requested));
  json_object_set_new(in, "dev_kind", json_integer(j->dev_kind));
  json_object_set_new(in, "dev_index", json_integer(j->dev_index));
  json_object_set_new(o, "internal", in);
  return o;
}

int msd_job_persist(msd_ctx *ctx, msd_job *job) {
  pthread_mutex_lock(&job->mu);
  json_t *o = msd_job_state_json(job);
  pthread_mutex_unlock(&job->mu);
  if (!o) return -1;
  char path[MSD_PATH];
  msd_job_path(job, "state.json", path, sizeof path);
  int rc = msd_write_json_atomic(path, o);
  json_decref(o);
  if (rc != 0) msd_log(ctx, job->id, "cannot write %s: %s", path, strerror(errno));
  return rc;
}

void msd_job_set_error(msd_job *job, const char *kind, const char *message, const char *pointer, long step) {
  job->has_error = true;
  msd_strlcpy(job->err_kind, kind, sizeof job->err_kind);
  msd_strlcpy(job->err_message, message ? message : "", sizeof job->err_message);
  msd_strlcpy(job->err_pointer, pointer ? pointer : "", sizeof job->err_pointer);
  job->err_step = step;
}

void msd_job_notify(msd_job *job) {
  job->version++;
  pthread_cond_broadcast(&job->cond);
  msd_waiters_wake(job, INFINITY);
}

void msd_job_truncate_records(msd_job *job, long keep) {
  if (keep < 0) keep = 0;
  if (keep >= job->n_recs) return;
  long off = job->recs[keep].offset;
  for (long i = keep; i < job->n_recs; i++) {
    json_decref(job->recs[i].obj);
    free(job->recs[i].line);
  }
  job->n_recs = keep;
  if (job->series_fp) {
    fflush(job->series_fp);
    if (ftruncate(fileno(job->series_fp), off) != 0) { /* the next open truncates again */
    }
    fseek(job->series_fp, 0, SEEK_END);
  }
}

int msd_job_add_record(msd_ctx *ctx, msd_job *job, long seq, json_t *obj) {
  char *text = json_dumps(obj, JSON_COMPACT | JSON_PRESERVE_ORDER);
  if (!text) {
    json_decref(obj);
    return -1;
  }
  size_t n = strlen(text);
  char *line = realloc(text, n + 2);
  if (!line) {
    free(text);
    json_decref(obj);
    return -1;
  }
  line[n] = '\n';
  line[n + 1] = '\0';
  pthread_mutex_lock(&job->mu);
  if (seq < job->n_recs) {
    /* a resumed run repeats records after its checkpoint: drop ours from there, so no duplicates */
    msd_job_truncate_records(job, seq);
  } else if (seq > job->n_recs) {
    msd_log(ctx, job->id, "series gap: expected record %ld, engine sent %ld", job->n_recs, seq);
  }
  if (job->n_recs == job->cap_recs) {
    long nc = job->cap_recs ? job->cap_recs * 2 : 256;
    msd_rec *nr = realloc(job->recs, (size_t)nc * sizeof *nr);
    if (!nr) {
      pthread_mutex_unlock(&job->mu);
      free(line);
      json_decref(obj);
      return -1;
    }
    job->recs = nr;
    job->cap_recs = nc;
  }
  long off = 0;
  if (job->n_recs > 0) off = job->recs[job->n_recs - 1].offset + (long)job->recs[job->n_recs - 1].line_len;
  msd_rec *r = &job->recs[job->n_recs++];
  r->obj = obj;
  r->line = line;
  r->line_len = n + 1;
  r->offset = off;
  if (job->series_fp) {
    if (fwrite(line, 1, n + 1, job->series_fp) != n + 1 || fflush(job->series_fp) != 0)
      msd_log(ctx, job->id, "cannot append to series.ndjson: %s", strerror(errno));
  }
  msd_job_notify(job);
  pthread_mutex_unlock(&job->mu);
  atomic_fetch_add(&ctx->metrics.records_total, 1);
  return 0;
}
