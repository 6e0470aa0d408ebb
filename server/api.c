/* The /v1 job endpoints and the small read-only ones (healthz, devices, scenes, schema). */
#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "meniscus/backend.h"
#include "meniscus/scene.h"
#include "meniscus/version.h"
#include "router.h"
#include "sha256.h"
#include "util.h"

msd_result msd_h_healthz(msd_req *r) {
  msd_ctx *ctx = r->ctx;
  bool stopping = atomic_load(&ctx->stopping);
  json_t *o = json_object();
  json_object_set_new(o, "status", json_string(stopping ? "stopping" : "ok"));
  json_object_set_new(o, "version", json_string(MSC_VERSION));
  json_object_set_new(o, "commit", json_string(MSC_GIT_COMMIT));
  json_object_set_new(o, "uptime_s", json_real(msd_now() - ctx->started_at));
  json_object_set_new(o, "auth", json_boolean(ctx->auth));
  json_object_set_new(o, "workers", json_integer(ctx->n_workers));
  return msd_reply_json(r, stopping ? 503 : 200, o);
}

msd_result msd_h_devices(msd_req *r) {
  msd_ctx *ctx = r->ctx;
  json_t *o = json_object(), *devs = json_array(), *workers = json_array();
  json_t *cpu = json_object();
  json_object_set_new(cpu, "kind", json_string("cpu"));
  json_object_set_new(cpu, "name", json_string("host"));
  json_object_set_new(cpu, "memory_free", json_integer((json_int_t)msd_host_memory_available()));
  json_array_append_new(devs, cpu);
  msc_device_info info[64];
  int n = msc_cuda_devices(info, 64);
  for (int i = 0; i < n; i++) {
    json_t *d = json_object();
    json_object_set_new(d, "kind", json_string("cuda"));
    json_object_set_new(d, "index", json_integer(info[i].index));
    json_object_set_new(d, "name", json_string(info[i].name));
    json_object_set_new(d, "memory_total", json_integer((json_int_t)info[i].memory_total));
    json_object_set_new(d, "memory_free", json_integer((json_int_t)info[i].memory_free));
    json_array_append_new(devs, d);
  }
  pthread_mutex_lock(&ctx->mu);
  for (int i = 0; i < ctx->n_workers; i++) {
    msd_worker *w = &ctx->workers[i];
    json_t *wo = json_object();
    json_object_set_new(wo, "device", json_string(w->label));
    json_object_set_new(wo, "busy", json_boolean(w->job != NULL));
    bool show = w->job && (r->who.admin || !strcmp(w->job->owner, r->who.user));
    json_object_set_new(wo, "job", show ? json_string(w->job->id) : json_null());
    json_array_append_new(workers, wo);
  }
  pthread_mutex_unlock(&ctx->mu);
  json_object_set_new(o, "devices", devs);
  json_object_set_new(o, "workers", workers);
  return msd_reply_json(r, 200, o);
}

static bool safe_name(const char *s) {
  if (!*s || *s == '.' || strlen(s) > 128) return false;
  for (; *s; s++)
    if (!isalnum((unsigned char)*s) && *s != '-' && *s != '_' && *s != '.') return false;
  return true;
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}

static json_t *load_json_file(msd_ctx *ctx, const char *path) {
  char *text = NULL, err[256];
  size_t len;
  if (msd_read_file(path, (size_t)ctx->cfg.max_body_bytes, &text, &len) != 0) return NULL;
  json_t *v = msd_json_parse_strict(text, len, 256, err, sizeof err);
  free(text);
  return v;
}

msd_result msd_h_scenes(msd_req *r) {
  msd_ctx *ctx = r->ctx;
  json_t *list = json_array();
  DIR *d = opendir(ctx->cfg.examples_dir);
  char *names[512];
  int n = 0;
  if (d) {
    struct dirent *e;
    while ((e = readdir(d)) != NULL && n < 512) {
      size_t l = strlen(e->d_name);
      if (l > 5 && !strcmp(e->d_name + l - 5, ".json") && safe_name(e->d_name)) {
        names[n] = strdup(e->d_name);
        if (names[n]) n++;
      }
    }
    closedir(d);
  }
  qsort(names, (size_t)n, sizeof *names, cmp_str);
  for (int i = 0; i < n; i++) {
    char path[MSD_PATH];
    if (msd_fmt(path, sizeof path, "%s/%s", ctx->cfg.examples_dir, names[i])) {
      json_t *spec = load_json_file(ctx, path);
      if (spec) {
        json_t *o = json_object();
        names[i][strlen(names[i]) - 5] = '\0';
        json_object_set_new(o, "name", json_string(names[i]));
        json_t *title = json_object_get(spec, "name");
        json_object_set_new(o, "title", json_is_string(title) ? json_incref(title) : json_string(names[i]));
        json_object_set_new(o, "spec", spec);
        json_array_append_new(list, o);
      }
    }
    free(names[i]);
  }
  json_t *o = json_object();
  json_object_set_new(o, "scenes", list);
  return msd_reply_json(r, 200, o);
}

msd_result msd_h_scene(msd_req *r) {
  msd_ctx *ctx = r->ctx;
  const char *name = r->params[0];
  char path[MSD_PATH];
  if (!safe_name(name) || !msd_fmt(path, sizeof path, "%s/%s.json", ctx->cfg.examples_dir, name))
    return msd_problem(r, 404, "not-found", "no such scene", NULL);
  json_t *spec = load_json_file(ctx, path);
  if (!spec) return msd_problemf(r, 404, "not-found", "no scene '%s'", name);
  return msd_reply_json(r, 200, spec);
}

msd_result msd_h_schema(msd_req *r) {
  char *text = NULL;
  size_t len;
  if (msd_read_file(r->ctx->cfg.schema_path, 16u << 20, &text, &len) != 0)
    return msd_problemf(r, 404, "not-found", "schema file %s is not available", r->ctx->cfg.schema_path);
  return msd_reply(r, 200, "application/schema+json", text, len);
}

/* ---- jobs ---- */

static msd_job *find_idem(msd_ctx *ctx, const char *owner, const char *key) {
  for (int i = 0; i < ctx->n_jobs; i++)
    if (ctx->jobs[i]->idem_key[0] && !strcmp(ctx->jobs[i]->owner, owner) &&
        !strcmp(ctx->jobs[i]->idem_key, key))
      return ctx->jobs[i];
  return NULL;
}

static bool id_taken(msd_ctx *ctx, const char *id) {
  for (int i = 0; i < ctx->n_jobs; i++)
    if (!strcmp(ctx->jobs[i]->id, id)) return true;
  return false;
}

static msd_result reply_job(msd_req *r, unsigned status, msd_job *job, bool location) {
  pthread_mutex_lock(&job->mu);
  json_t *o = msd_job_json(job, true);
  pthread_mutex_unlock(&job->mu);
  if (!o) return msd_problem(r, 500, "out-of-memory", "could not build the reply", NULL);
  char *text = json_dumps(o, JSON_COMPACT | JSON_PRESERVE_ORDER);
  json_decref(o);
  if (!text) return msd_problem(r, 500, "out-of-memory", "could not encode the reply", NULL);
  struct MHD_Response *resp = MHD_create_response_from_buffer(strlen(text), text, MHD_RESPMEM_MUST_FREE);
  if (!resp) {
    free(text);
    return MHD_NO;
  }
  MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, "application/json");
  MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
  if (location) {
    char loc[64];
    snprintf(loc, sizeof loc, "/v1/jobs/%s", job->id);
    MHD_add_response_header(resp, MHD_HTTP_HEADER_LOCATION, loc);
  }
  return msd_reply_response(r, status, resp);
}

/* The answer to a dry run: what the submit would have planned, without a job id. */
static msd_result reply_dry_run(msd_req *r, const msd_job *job) {
  json_t *o = json_object();
  if (!o) return msd_problem(r, 500, "out-of-memory", "could not build the reply", NULL);
  json_object_set_new(o, "dry_run", json_true());
  json_object_set_new(o, "accepted", json_true());
  json_object_set_new(o, "name", json_string(job->name));
  json_object_set_new(o, "backend", json_string(job->backend));
  json_object_set_new(o, "cells", json_integer(job->cells));
  json_object_set_new(o, "bytes_total", json_integer((json_int_t)job->bytes_total));
  if (job->plan) json_object_set(o, "plan", job->plan);
  if (job->stability) json_object_set(o, "stability", job->stability);
  if (job->lattice) json_object_set(o, "lattice", job->lattice);
  return msd_reply_json(r, 200, o);
}

static bool valid_idem_key(const char *k) {
  size_t n = strlen(k);
  if (n == 0 || n > 128) return false;
  for (; *k; k++)
    if (*k < 0x21 || *k > 0x7e) return false;
  return true;
}

static msd_dev_kind dev_kind_of(const msc_scene *s) {
  if (s->device.kind == MSC_DEVICE_CPU) return MSD_DEV_CPU;
  if (s->device.kind == MSC_DEVICE_CUDA) return MSD_DEV_CUDA;
  return MSD_DEV_ANY;
}

/* Can any worker ever run this job? Fills why otherwise. */
static bool placeable(msd_ctx *ctx, const msd_job *job, char *why, size_t n) {
  size_t best = 0;
  bool any = false;
  msc_device_info info[64];
  int nd = msc_cuda_devices(info, 64);
  for (int i = 0; i < ctx->n_workers; i++) {
    const msd_worker *w = &ctx->workers[i];
    if (job->dev_kind == MSD_DEV_CPU && w->kind != MSD_DEV_CPU) continue;
    if (job->dev_kind == MSD_DEV_CUDA &&
        (w->kind != MSD_DEV_CUDA || (job->dev_index >= 0 && job->dev_index != w->device)))
      continue;
    any = true;
    size_t total = 0;
    if (w->kind == MSD_DEV_CPU) {
      total = msd_host_memory_available();
    } else {
      for (int k = 0; k < nd; k++)
        if (info[k].index == w->device) total = info[k].memory_total;
    }
    if (total > best) best = total;
  }
  if (!any) {
    snprintf(why, n, "no worker of this daemon can run a job with device %s",
             job->dev_kind == MSD_DEV_CPU    ? "\"cpu\""
             : job->dev_kind == MSD_DEV_CUDA ? "\"cuda\""
                                             : "\"auto\"");
    return false;
  }
  if (job->bytes_total > best) {
    snprintf(why, n, "the plan needs %zu bytes; the largest device it may use has %zu", job->bytes_total,
             best);
    return false;
  }
  return true;
}

msd_result msd_h_jobs_submit(msd_req *r) {
  msd_ctx *ctx = r->ctx;
  if (atomic_load(&ctx->stopping))
    return msd_problem(r, 503, "stopping", "the daemon is shutting down; retry later", NULL);
  const char *ct = msd_header(r, MHD_HTTP_HEADER_CONTENT_TYPE);
  if (ct && strncasecmp(ct, "multipart/", 10) == 0)
    return msd_problem(r, 415, "unsupported-media-type", "send the job spec as a JSON body", NULL);
  if (!r->body || r->body_len == 0)
    return msd_problem(r, 400, "empty-body", "the job spec (JSON) is missing", NULL);
  char err[512];
  json_t *doc = msd_json_parse_strict(r->body, r->body_len, ctx->cfg.max_json_depth, err, sizeof err);
  if (!doc) {
    json_t *errors = json_array();
    json_t *e = json_object();
    json_object_set_new(e, "pointer", json_string(""));
    json_object_set_new(e, "message", json_string(err));
    json_array_append_new(errors, e);
    return msd_problem(r, 400, "invalid-json", err, errors);
  }
  bool is_obj = json_is_object(doc);
  json_decref(doc);
  if (!is_obj) return msd_problem(r, 400, "invalid-spec", "the job spec must be a JSON object", NULL);

  const char *key = msd_header(r, "Idempotency-Key");
  if (key && !valid_idem_key(key))
    return msd_problem(r, 400, "invalid-idempotency-key",
                       "Idempotency-Key must be 1-128 visible ASCII characters", NULL);
  char sha[65];
  msd_sha256_hex(r->body, r->body_len, sha);
  if (key) {
    pthread_mutex_lock(&ctx->mu);
    msd_job *prev = find_idem(ctx, r->who.user, key);
    if (prev) prev->refs++;
    pthread_mutex_unlock(&ctx->mu);
    if (prev) {
      bool same = !strcmp(prev->spec_sha, sha);
      msd_result rc = same ? reply_job(r, 200, prev, true)
                           : msd_problem(r, 409, "idempotency-key-reused",
                                         "this Idempotency-Key was used for a different spec", NULL);
      msd_job_unref(ctx, prev);
      return rc;
    }
  }
  long priority = 0;
  const char *pq = msd_query(r, "priority");
  if (pq && (!msd_parse_long(pq, &priority) || priority < -10 || priority > 10))
    return msd_problem(r, 400, "invalid-parameter", "priority must be an integer in [-10, 10]", NULL);
  if (priority > 0 && !r->who.admin)
    return msd_problem(r, 403, "priority-forbidden", "only an admin may submit with priority > 0", NULL);
  /* ?dry_run=1: every check a submit makes that does not depend on the queue, then the report; nothing is
   * stored and no job is made (docs/api.md) */
  bool dry_run = false;
  const char *pd = msd_query(r, "dry_run");
  if (pd) {
    if (!strcmp(pd, "1") || !strcmp(pd, "true"))
      dry_run = true;
    else if (strcmp(pd, "0") && strcmp(pd, "false"))
      return msd_problem(r, 400, "invalid-parameter", "dry_run must be 1, true, 0 or false", NULL);
  }

  msc_scene scene;
  json_t *errors = NULL;
  if (msd_spec_parse(r->body, r->body_len, &scene, &errors) != 0) {
    json_t *e0 = json_array_get(errors, 0);
    char detail[1024];
    snprintf(
        detail, sizeof detail, "the job spec is invalid: %s: %s",
        json_string_value(json_object_get(e0, "pointer")) ? json_string_value(json_object_get(e0, "pointer"))
                                                          : "",
        json_string_value(json_object_get(e0, "message")) ? json_string_value(json_object_get(e0, "message"))
                                                          : "");
    return msd_problem(r, 400, "invalid-spec", detail, errors);
  }
  msd_job *job = msd_job_new();
  if (!job) {
    msc_scene_free(&scene);
    return msd_problem(r, 500, "out-of-memory", "cannot allocate the job", NULL);
  }
  msd_strlcpy(job->owner, r->who.user, sizeof job->owner);
  msd_strlcpy(job->name, scene.name, sizeof job->name);
  msd_strlcpy(job->spec_sha, sha, sizeof job->spec_sha);
  if (key) msd_strlcpy(job->idem_key, key, sizeof job->idem_key);
  job->priority = (int)priority;
  job->dev_kind = dev_kind_of(&scene);
  job->dev_index = scene.device.kind == MSC_DEVICE_CUDA ? scene.device.index : -1;
  job->n_stages = scene.n_stages;
  int prep = msd_spec_prepare(&scene, job, &errors);
  msc_scene_free(&scene);
  if (prep != 0) {
    msd_job_free(job);
    return msd_problem(r, 422, "not-runnable", "the scene cannot run (see errors)", errors);
  }
  if (ctx->cfg.quota_cells > 0 && job->cells > ctx->cfg.quota_cells) {
    msd_result rc =
        msd_problemf(r, 422, "quota-cells", "the job has %ld lattice cells; the quota is %ld per job",
                     job->cells, ctx->cfg.quota_cells);
    msd_job_free(job);
    return rc;
  }
  char why[256];
  pthread_mutex_lock(&ctx->mu);
  bool ok = placeable(ctx, job, why, sizeof why);
  pthread_mutex_unlock(&ctx->mu);
  if (!ok) {
    msd_job_free(job);
    return msd_problem(r, 422, "not-placeable", why, NULL);
  }
  if (dry_run) {
    msd_result rc = reply_dry_run(r, job);
    msd_job_free(job);
    return rc;
  }

  pthread_mutex_lock(&ctx->mu);
  /* checks that depend on the registry, done again under the lock so racing submits cannot both pass */
  msd_job *prev = key ? find_idem(ctx, r->who.user, key) : NULL;
  if (prev) {
    prev->refs++;
    pthread_mutex_unlock(&ctx->mu);
    msd_job_free(job);
    msd_result rc = !strcmp(prev->spec_sha, sha)
                        ? reply_job(r, 200, prev, true)
                        : msd_problem(r, 409, "idempotency-key-reused",
                                      "this Idempotency-Key was used for a different spec", NULL);
    msd_job_unref(ctx, prev);
    return rc;
  }
  int active = msd_user_active_jobs(ctx, r->who.user);
  if (ctx->cfg.quota_jobs > 0 && active >= ctx->cfg.quota_jobs) {
    pthread_mutex_unlock(&ctx->mu);
    msd_job_free(job);
    return msd_problemf(r, 429, "quota-jobs", "%s has %d queued or running jobs; the quota is %d",
                        r->who.user, active, ctx->cfg.quota_jobs);
  }
  if (ctx->cfg.quota_gpu_hours > 0 && job->dev_kind != MSD_DEV_CPU) {
    double used = msd_user_gpu_hours(ctx, r->who.user);
    bool any_gpu = false;
    for (int i = 0; i < ctx->n_workers; i++) any_gpu |= ctx->workers[i].kind == MSD_DEV_CUDA;
    if (any_gpu && used >= ctx->cfg.quota_gpu_hours) {
      pthread_mutex_unlock(&ctx->mu);
      msd_job_free(job);
      return msd_problemf(r, 429, "quota-gpu-hours", "%s has used %.2f GPU hours; the quota is %.2f",
                          r->who.user, used, ctx->cfg.quota_gpu_hours);
    }
  }
  do {
    if (msd_random_hex(job->id, 8) != 0) {
      pthread_mutex_unlock(&ctx->mu);
      msd_job_free(job);
      return msd_problem(r, 500, "no-entropy", "cannot read /dev/urandom", NULL);
    }
  } while (id_taken(ctx, job->id));
  job->created = msd_now();
  job->state = MSD_QUEUED;
  if (msd_store_create(ctx, job, r->body, r->body_len, err, sizeof err) != 0 || msd_jobs_add(ctx, job) != 0) {
    pthread_mutex_unlock(&ctx->mu);
    msd_log(ctx, job->id, "submit failed: %s", err);
    msd_job_free(job);
    return msd_problem(r, 500, "storage", "cannot store the job", NULL);
  }
  job->refs++;
  pthread_cond_broadcast(&ctx->queue_cond);
  pthread_mutex_unlock(&ctx->mu);
  atomic_fetch_add(&ctx->metrics.jobs_submitted, 1);
  msd_job_log(ctx, job, "submitted by %s (%ld cells, %zu bytes planned, priority %d)", job->owner, job->cells,
              job->bytes_total, job->priority);
  msd_result rc = reply_job(r, 201, job, true);
  msd_job_unref(ctx, job);
  return rc;
}

static long long created_us(const msd_job *j) {
  return llround(j->created * 1e6);
}

/* newest first; ties by id */
static int cmp_jobs(const void *a, const void *b) {
  const msd_job *x = *(msd_job *const *)a, *y = *(msd_job *const *)b;
  long long cx = created_us(x), cy = created_us(y);
  if (cx != cy) return cx > cy ? -1 : 1;
  return -strcmp(x->id, y->id);
}

msd_result msd_h_jobs_list(msd_req *r) {
  msd_ctx *ctx = r->ctx;
  bool want[MSD_N_STATES];
  bool filter_state = false;
  const char *sq = msd_query(r, "state");
  if (sq && *sq) {
    filter_state = true;
    memset(want, 0, sizeof want);
    char buf[128];
    if (strlen(sq) >= sizeof buf) return msd_problem(r, 400, "invalid-parameter", "state: too long", NULL);
    msd_strlcpy(buf, sq, sizeof buf);
    char *save = NULL;
    for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
      msd_state s;
      if (!msd_state_parse(t, &s))
        return msd_problemf(r, 400, "invalid-parameter",
                            "state: '%.32s' is not one of queued, running, succeeded, failed, cancelled", t);
      want[s] = true;
    }
  }
  const char *owner = msd_query(r, "owner");
  if (owner && !*owner) owner = NULL;
  long limit = 50;
  const char *lq = msd_query(r, "limit");
  if (lq && (!msd_parse_long(lq, &limit) || limit < 1 || limit > 500))
    return msd_problem(r, 400, "invalid-parameter", "limit must be an integer in [1, 500]", NULL);
  long long cur_us = 0;
  char cur_id[17] = "";
  const char *cq = msd_query(r, "cursor");
  bool have_cursor = false;
  if (cq && *cq) {
    char buf[64];
    const char *us = strchr(cq, '_');
    long v;
    if (strlen(cq) >= sizeof buf || !us || strlen(us + 1) != 16)
      return msd_problem(r, 400, "invalid-parameter", "cursor: not a cursor this daemon returned", NULL);
    memcpy(buf, cq, (size_t)(us - cq));
    buf[us - cq] = '\0';
    if (!msd_parse_long(buf, &v) || v < 0)
      return msd_problem(r, 400, "invalid-parameter", "cursor: not a cursor this daemon returned", NULL);
    cur_us = v;
    msd_strlcpy(cur_id, us + 1, sizeof cur_id);
    have_cursor = true;
  }
  pthread_mutex_lock(&ctx->mu);
  msd_job **sel = malloc(sizeof *sel * (size_t)(ctx->n_jobs + 1));
  if (!sel) {
    pthread_mutex_unlock(&ctx->mu);
    return msd_problem(r, 500, "out-of-memory", "cannot list", NULL);
  }
  int n = 0;
  for (int i = 0; i < ctx->n_jobs; i++) {
    msd_job *j = ctx->jobs[i];
    if (!r->who.admin && strcmp(j->owner, r->who.user) != 0) continue;
    if (owner && strcmp(j->owner, owner) != 0) continue;
    if (filter_state && !want[j->state]) continue;
    if (have_cursor) {
      long long c = created_us(j);
      if (c > cur_us || (c == cur_us && strcmp(j->id, cur_id) >= 0)) continue;
    }
    sel[n++] = j;
  }
  qsort(sel, (size_t)n, sizeof *sel, cmp_jobs);
  json_t *arr = json_array();
  int shown = n < limit ? n : (int)limit;
  for (int i = 0; i < shown; i++) {
    pthread_mutex_lock(&sel[i]->mu);
    json_array_append_new(arr, msd_job_json(sel[i], false));
    pthread_mutex_unlock(&sel[i]->mu);
  }
  char next[64] = "";
  if (n > limit) snprintf(next, sizeof next, "%lld_%s", created_us(sel[shown - 1]), sel[shown - 1]->id);
  pthread_mutex_unlock(&ctx->mu);
  free(sel);
  json_t *o = json_object();
  json_object_set_new(o, "jobs", arr);
  json_object_set_new(o, "next_cursor", next[0] ? json_string(next) : json_null());
  return msd_reply_json(r, 200, o);
}

static msd_job *visible_job(msd_req *r) {
  return msd_job_find(r->ctx, r->params[0], &r->who);
}

msd_result msd_h_job_get(msd_req *r) {
  msd_job *job = visible_job(r);
  if (!job) return msd_problem(r, 404, "not-found", "no such job", NULL);
  msd_result rc = reply_job(r, 200, job, false);
  msd_job_unref(r->ctx, job);
  return rc;
}

msd_result msd_h_job_cancel(msd_req *r) {
  msd_ctx *ctx = r->ctx;
  msd_job *job = visible_job(r);
  if (!job) return msd_problem(r, 404, "not-found", "no such job", NULL);
  pthread_mutex_lock(&ctx->mu);
  msd_state st = job->state;
  unsigned status = 202;
  bool persist = false;
  if (msd_state_finished(st)) {
    pthread_mutex_unlock(&ctx->mu);
    msd_result rc = msd_problemf(r, 409, "already-finished", "the job is already %s", msd_state_name(st));
    msd_job_unref(ctx, job);
    return rc;
  }
  job->cancel_requested = true;
  msd_strlcpy(job->cancelled_by, r->who.user, sizeof job->cancelled_by);
  if (st == MSD_QUEUED && job->worker < 0) {
    pthread_mutex_lock(&job->mu);
    job->state = MSD_CANCELLED;
    job->finished = msd_now();
    job->resume = false;
    char msg[128];
    snprintf(msg, sizeof msg, "cancelled by %s", r->who.user);
    msd_job_set_error(job, "cancelled", msg, "", job->step > 0 ? job->step : -1);
    job->state_version++;
    if (job->series_fp) {
      fclose(job->series_fp);
      job->series_fp = NULL;
    }
    msd_job_notify(job);
    pthread_mutex_unlock(&job->mu);
    status = 200;
    persist = true;
  } else {
    atomic_store(&job->cancel_now, true);
    persist = true; /* a restart before the worker stops must not resume it */
  }
  pthread_mutex_unlock(&ctx->mu);
  if (persist) msd_job_persist(ctx, job);
  msd_job_log(ctx, job, "cancel requested by %s (%s)", r->who.user,
              status == 200 ? "was queued" : "stopping");
  msd_result rc = reply_job(r, status, job, false);
  msd_job_unref(ctx, job);
  return rc;
}

msd_result msd_h_job_delete(msd_req *r) {
  msd_ctx *ctx = r->ctx;
  msd_job *job = visible_job(r);
  if (!job) return msd_problem(r, 404, "not-found", "no such job", NULL);
  pthread_mutex_lock(&ctx->mu);
  if (!msd_state_finished(job->state) || job->worker >= 0) {
    msd_state st = job->state;
    pthread_mutex_unlock(&ctx->mu);
    msd_job_unref(ctx, job);
    return msd_problemf(r, 409, "not-finished", "the job is %s; cancel it first, then delete",
                        msd_state_name(st));
  }
  msd_jobs_remove(ctx, job);
  job->deleted = true;
  job->refs--; /* the registry's reference; ours keeps it alive */
  pthread_mutex_unlock(&ctx->mu);
  pthread_mutex_lock(&job->mu);
  msd_job_notify(job);
  pthread_mutex_unlock(&job->mu);
  int rc = msd_store_delete(ctx, job);
  msd_log(ctx, job->id, "deleted by %s%s", r->who.user, rc ? " (some files could not be removed)" : "");
  msd_job_unref(ctx, job);
  return msd_reply(r, 204, NULL, NULL, 0);
}
