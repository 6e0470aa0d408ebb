/* Persistence: one folder per job under DATA/jobs/<id>/ holding spec.json, state.json (both written
 * atomically via tmp + fsync + rename), series.ndjson (one record per line, appended live), result.h5 and
 * checkpoint.h5 (written by the engine) and job.log. */
#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "daemon.h"
#include "slurm_job.h"
#include "util.h"

void msd_job_path(const msd_job *job, const char *file, char *out, size_t n) {
  if (!msd_fmt(out, n, "%s/%s", job->dir, file)) out[0] = '\0';
}

int msd_store_create(msd_ctx *ctx, msd_job *job, const char *spec, size_t spec_len, char *err, size_t errn) {
  char tmpdir[MSD_PATH], final[MSD_PATH], path[MSD_PATH];
  if (!msd_fmt(tmpdir, sizeof tmpdir, "%s/.new-%s", ctx->jobs_dir, job->id) ||
      !msd_fmt(final, sizeof final, "%s/%s", ctx->jobs_dir, job->id)) {
    snprintf(err, errn, "data directory path too long");
    return -1;
  }
  if (mkdir(tmpdir, 0750) != 0) {
    snprintf(err, errn, "cannot create %s: %s", tmpdir, strerror(errno));
    return -1;
  }
  msd_fmt(path, sizeof path, "%s/spec.json", tmpdir);
  if (msd_write_atomic(path, spec, spec_len) != 0) {
    snprintf(err, errn, "cannot write %s: %s", path, strerror(errno));
    msd_remove_tree(tmpdir);
    return -1;
  }
  msd_strlcpy(job->dir, final, sizeof job->dir);
  json_t *st = msd_job_state_json(job);
  msd_fmt(path, sizeof path, "%s/state.json", tmpdir);
  if (!st || msd_write_json_atomic(path, st) != 0) {
    snprintf(err, errn, "cannot write %s: %s", path, strerror(errno));
    json_decref(st);
    msd_remove_tree(tmpdir);
    return -1;
  }
  json_decref(st);
  if (rename(tmpdir, final) != 0) {
    snprintf(err, errn, "cannot rename %s: %s", tmpdir, strerror(errno));
    msd_remove_tree(tmpdir);
    return -1;
  }
  if (msd_fsync_dir(ctx->jobs_dir) != 0) {
    snprintf(err, errn, "cannot sync %s: %s", ctx->jobs_dir, strerror(errno));
    return -1;
  }
  return 0;
}

int msd_store_open_series(msd_ctx *ctx, msd_job *job, bool truncate_all) {
  char path[MSD_PATH];
  msd_job_path(job, "series.ndjson", path, sizeof path);
  pthread_mutex_lock(&job->mu);
  if (truncate_all) msd_job_truncate_records(job, 0);
  if (!job->series_fp) job->series_fp = fopen(path, "ae");
  int rc = 0;
  if (!job->series_fp) {
    msd_log(ctx, job->id, "cannot open %s: %s", path, strerror(errno));
    rc = -1;
  } else {
    long want =
        job->n_recs ? job->recs[job->n_recs - 1].offset + (long)job->recs[job->n_recs - 1].line_len : 0;
    fflush(job->series_fp);
    if (ftruncate(fileno(job->series_fp), want) != 0) rc = -1;
    fseek(job->series_fp, 0, SEEK_END);
  }
  pthread_mutex_unlock(&job->mu);
  return rc;
}

int msd_store_load_series(msd_ctx *ctx, msd_job *job) {
  char path[MSD_PATH];
  msd_job_path(job, "series.ndjson", path, sizeof path);
  FILE *f = fopen(path, "re");
  if (!f) return errno == ENOENT ? 0 : -1;
  char *line = NULL;
  size_t cap = 0;
  ssize_t n;
  long off = 0, good_end = 0;
  bool bad = false;
  while ((n = getline(&line, &cap, f)) > 0) {
    if (line[n - 1] != '\n') { /* torn last line after a kill -9 */
      bad = true;
      break;
    }
    json_error_t je;
    json_t *obj = json_loadb(line, (size_t)n - 1, 0, &je);
    json_t *seq = obj ? json_object_get(obj, "seq") : NULL;
    if (!obj || !json_is_integer(seq) || json_integer_value(seq) != job->n_recs) {
      json_decref(obj);
      bad = true;
      break;
    }
    if (job->n_recs == job->cap_recs) {
      long nc = job->cap_recs ? job->cap_recs * 2 : 256;
      msd_rec *nr = realloc(job->recs, (size_t)nc * sizeof *nr);
      if (!nr) {
        json_decref(obj);
        bad = true;
        break;
      }
      job->recs = nr;
      job->cap_recs = nc;
    }
    char *copy = malloc((size_t)n + 1);
    if (!copy) {
      json_decref(obj);
      bad = true;
      break;
    }
    memcpy(copy, line, (size_t)n + 1);
    msd_rec *r = &job->recs[job->n_recs++];
    r->obj = obj;
    r->line = copy;
    r->line_len = (size_t)n;
    r->offset = off;
    off += n;
    good_end = off;
  }
  free(line);
  fclose(f);
  if (bad) {
    msd_log(ctx, job->id, "series.ndjson: dropping a torn or invalid tail after record %ld", job->n_recs);
    if (truncate(path, good_end) != 0) return -1;
  }
  return 0;
}

static double num(json_t *o, const char *k, double dflt) {
  json_t *v = json_object_get(o, k);
  return json_is_number(v) ? json_number_value(v) : dflt;
}

static void str(json_t *o, const char *k, char *dst, size_t n) {
  json_t *v = json_object_get(o, k);
  msd_strlcpy(dst, json_is_string(v) ? json_string_value(v) : "", n);
}

static bool hex_id(const char *s) {
  if (strlen(s) != 16) return false;
  for (; *s; s++)
    if (!isxdigit((unsigned char)*s) || isupper((unsigned char)*s)) return false;
  return true;
}

static msd_job *load_job(msd_ctx *ctx, const char *id) {
  msd_job *job = msd_job_new();
  if (!job) return NULL;
  msd_strlcpy(job->id, id, sizeof job->id);
  if (!msd_fmt(job->dir, sizeof job->dir, "%s/%s", ctx->jobs_dir, id)) {
    msd_job_free(job);
    return NULL;
  }
  char path[MSD_PATH], *text = NULL, err[256];
  size_t len;
  msd_job_path(job, "state.json", path, sizeof path);
  if (msd_read_file(path, 64u << 20, &text, &len) != 0) {
    msd_log(ctx, id, "skipping job folder: cannot read state.json: %s", strerror(errno));
    msd_job_free(job);
    return NULL;
  }
  json_t *st = msd_json_parse_strict(text, len, 256, err, sizeof err);
  free(text);
  if (!json_is_object(st)) {
    msd_log(ctx, id, "skipping job folder: state.json: %s", err);
    json_decref(st);
    msd_job_free(job);
    return NULL;
  }
  json_t *in = json_object_get(st, "internal");
  str(st, "owner", job->owner, sizeof job->owner);
  str(st, "name", job->name, sizeof job->name);
  job->priority = (int)num(st, "priority", 0);
  char sname[32];
  str(st, "state", sname, sizeof sname);
  if (!msd_state_parse(sname, &job->state)) job->state = MSD_QUEUED;
  job->progress = num(st, "progress", 0);
  str(st, "stage", job->stage, sizeof job->stage);
  job->stage_index = (int)num(st, "stage_index", 0);
  job->n_stages = (int)num(st, "n_stages", 0);
  job->step = (long)num(st, "step", 0);
  job->eta_s = num(st, "eta_s", NAN);
  job->mlups = num(st, "mlups", NAN);
  str(st, "device", job->device, sizeof job->device);
  str(st, "device_note", job->device_note, sizeof job->device_note);
  job->bytes_total = (size_t)num(st, "memory_bytes", 0);
  job->cells = (long)num(st, "cells", 0);
  str(st, "backend", job->backend, sizeof job->backend);
  json_t *e = json_object_get(st, "error");
  if (json_is_object(e)) {
    char kind[32], msg[768], ptr[256];
    str(e, "kind", kind, sizeof kind);
    str(e, "message", msg, sizeof msg);
    str(e, "pointer", ptr, sizeof ptr);
    msd_job_set_error(job, kind, msg, ptr, (long)num(e, "step", -1));
  }
  json_t *v;
  if ((v = json_object_get(st, "plan")) && !json_is_null(v)) job->plan = json_incref(v);
  if ((v = json_object_get(st, "stability")) && !json_is_null(v)) job->stability = json_incref(v);
  if ((v = json_object_get(st, "lattice")) && !json_is_null(v)) job->lattice = json_incref(v);
  if ((v = json_object_get(st, "stages")) && json_is_array(v)) {
    json_decref(job->stages);
    job->stages = json_incref(v);
  }
  if (json_is_object(in)) {
    job->created = num(in, "created_unix", 0);
    job->started = num(in, "started_unix", 0);
    job->finished = num(in, "finished_unix", 0);
    str(in, "idempotency_key", job->idem_key, sizeof job->idem_key);
    str(in, "spec_sha256", job->spec_sha, sizeof job->spec_sha);
    job->resume = json_is_true(json_object_get(in, "resume"));
    job->gpu_seconds = num(in, "gpu_seconds", 0);
    str(in, "cancelled_by", job->cancelled_by, sizeof job->cancelled_by);
    job->cancel_requested = json_is_true(json_object_get(in, "cancel_requested"));
    job->dev_kind = (msd_dev_kind)num(in, "dev_kind", 0);
    job->dev_index = (int)num(in, "dev_index", -1);
  }
  json_decref(st);
  if (!job->owner[0]) {
    msd_log(ctx, id, "skipping job folder: state.json has no owner");
    msd_job_free(job);
    return NULL;
  }
  if (msd_store_load_series(ctx, job) != 0)
    msd_log(ctx, id, "cannot read series.ndjson: %s", strerror(errno));
  const bool in_slurm = msd_slurm_has_job(job);
  if (!msd_state_finished(job->state) && job->cancel_requested && !in_slurm) {
    /* cancelled while the daemon went down: honour it rather than resume */
    char msg[128];
    snprintf(msg, sizeof msg, "cancelled by %s", job->cancelled_by[0] ? job->cancelled_by : "the daemon");
    job->state = MSD_CANCELLED;
    job->finished = msd_now();
    job->resume = false;
    msd_job_set_error(job, "cancelled", msg, "", job->step > 0 ? job->step : -1);
    msd_job_log(ctx, job, "%s (while the daemon was stopped)", msg);
    msd_job_persist(ctx, job);
  } else if (job->state == MSD_RUNNING) {
    /* a job that lives in Slurm keeps running there while the daemon is down: a cancel saved before the
     * worker could run scancel is carried out by the follower the worker starts again (slurm_job.c) */
    if (in_slurm && job->cancel_requested) atomic_store(&job->cancel_now, true);
    job->state = MSD_QUEUED;
    job->resume = true;
    msd_job_log(ctx, job,
                "was running when the daemon stopped: queued to resume from its checkpoint "
                "(%ld records kept)",
                job->n_recs);
    msd_job_persist(ctx, job);
  }
  return job;
}

int msd_store_rescan(msd_ctx *ctx) {
  DIR *d = opendir(ctx->jobs_dir);
  if (!d) return -1;
  struct dirent *e;
  int n = 0;
  while ((e = readdir(d)) != NULL) {
    if (e->d_name[0] == '.') {
      if (!strncmp(e->d_name, ".new-", 5) || !strncmp(e->d_name, ".del-", 5)) { /* unfinished submit/delete */
        char p[MSD_PATH];
        if (msd_fmt(p, sizeof p, "%s/%s", ctx->jobs_dir, e->d_name)) msd_remove_tree(p);
      }
      continue;
    }
    if (!hex_id(e->d_name)) continue;
    msd_job *job = load_job(ctx, e->d_name);
    if (!job) continue;
    pthread_mutex_lock(&ctx->mu);
    int rc = msd_jobs_add(ctx, job);
    pthread_mutex_unlock(&ctx->mu);
    if (rc != 0) {
      msd_job_free(job);
      closedir(d);
      return -1;
    }
    n++;
  }
  closedir(d);
  msd_log(ctx, NULL, "data directory %s: %d job(s) found", ctx->jobs_dir, n);
  return n;
}

int msd_store_delete(msd_ctx *ctx, msd_job *job) {
  pthread_mutex_lock(&job->mu);
  if (job->series_fp) {
    fclose(job->series_fp);
    job->series_fp = NULL;
  }
  if (job->log_fp) {
    fclose(job->log_fp);
    job->log_fp = NULL;
  }
  pthread_mutex_unlock(&job->mu);
  /* rename first so a crash mid-delete leaves a hidden folder that the next rescan ignores */
  char gone[MSD_PATH];
  if (!msd_fmt(gone, sizeof gone, "%s/.del-%s", ctx->jobs_dir, job->id)) return -1;
  if (rename(job->dir, gone) != 0) return -1;
  msd_fsync_dir(ctx->jobs_dir);
  return msd_remove_tree(gone);
}
