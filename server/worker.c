/* Worker threads: one per GPU plus --cpu-workers CPU workers. Each takes the next admissible job from the
 * queue, runs it with msc_run_execute and turns the engine's callbacks into records, stage events, progress
 * and state changes that streams wait for. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "daemon.h"
#include "meniscus/backend.h"
#include "meniscus/run.h"
#include "meniscus/scene.h"
#include "mpi_job.h"   /* added (mpi, issue 10) */
#include "slurm_job.h" /* msd_slurm_has_job */
#include "util.h"

#define MSD_GRAIN_ARRAYS_MAX 64 /* per-grain vectors are streamed for at most this many grains */

typedef struct run_state {
  msd_ctx *ctx;
  msd_job *job;
  msd_worker *w;
  double last_t;
  long last_step;
} run_state;

size_t msd_host_memory_available(void) {
  FILE *f = fopen("/proc/meminfo", "re");
  if (!f) return 0;
  char line[256];
  unsigned long long kb = 0;
  while (fgets(line, sizeof line, f))
    if (sscanf(line, "MemAvailable: %llu kB", &kb) == 1) break;
  fclose(f);
  return (size_t)kb * 1024u;
}

static json_t *vec3_array(const double *v, int n) {
  json_t *a = json_array();
  for (int i = 0; i < n && a; i++) {
    json_t *t = json_array();
    for (int k = 0; k < 3; k++) json_array_append_new(t, msd_json_num(v[3 * i + k]));
    json_array_append_new(a, t);
  }
  return a;
}

static json_t *mat9(const double *m) {
  json_t *a = json_array();
  for (int k = 0; k < 9 && a; k++) json_array_append_new(a, msd_json_num(m[k]));
  return a;
}

static json_t *record_json(const msc_record *r) {
  json_t *o = json_object();
  if (!o) return NULL;
  json_object_set_new(o, "seq", json_integer(r->seq));
  json_object_set_new(o, "step", json_integer(r->step));
  json_object_set_new(o, "time", msd_json_num(r->time));
  json_object_set_new(o, "stage_index", json_integer(r->stage_index));
  json_object_set_new(o, "stage", json_string(r->stage_name));
  json_object_set_new(o, "volume_liquid", msd_json_num(r->volume_liquid));
  json_object_set_new(o, "saturation", msd_json_num(r->saturation));
  json_object_set_new(o, "water_content", msd_json_num(r->water_content));
  json_object_set_new(o, "suction", msd_json_num(r->suction));
  json_object_set_new(o, "p_cap", msd_json_num(r->p_cap));
  json_object_set_new(o, "chi", msd_json_num(r->chi));
  json_object_set_new(o, "residual", msd_json_num(r->residual));
  json_object_set_new(o, "max_velocity", msd_json_num(r->max_velocity));
  json_object_set_new(o, "mlups", msd_json_num(r->mlups));
  json_object_set_new(o, "n_liquid_clusters", json_integer(r->n_liquid_clusters));
  json_object_set_new(o, "n_gas_clusters", json_integer(r->n_gas_clusters));
  json_object_set_new(o, "regime", json_string(msc_regime_name(r->regime)));
  json_object_set_new(o, "nonfinite", json_boolean(r->flags & MSC_RECORD_NONFINITE));
  json_object_set_new(o, "n_grains", json_integer(r->n_grains));
  if (r->n_grains > 0 && r->n_grains <= MSD_GRAIN_ARRAYS_MAX) {
    if (r->force) json_object_set_new(o, "force", vec3_array(r->force, r->n_grains));
    if (r->force_suction) json_object_set_new(o, "force_suction", vec3_array(r->force_suction, r->n_grains));
    if (r->force_tension) json_object_set_new(o, "force_tension", vec3_array(r->force_tension, r->n_grains));
    if (r->position) json_object_set_new(o, "position", vec3_array(r->position, r->n_grains));
  }
  if (r->n_grains > 0) {
    json_object_set_new(o, "stress_total", mat9(r->stress_total));
    json_object_set_new(o, "stress_contact", mat9(r->stress_contact));
    json_object_set_new(o, "stress_capillary", mat9(r->stress_capillary));
  }
  return o;
}

static void on_record(void *user, const msc_record *rec) {
  run_state *rs = user;
  /* the record of a window that stopped the run (divergence) comes without a progress report: the job's
   * step follows the records too, so the error names the step the run stopped at */
  pthread_mutex_lock(&rs->job->mu);
  if (rec->step > rs->job->step) rs->job->step = rec->step;
  pthread_mutex_unlock(&rs->job->mu);
  json_t *o = record_json(rec);
  if (!o || msd_job_add_record(rs->ctx, rs->job, rec->seq, o) != 0)
    msd_log(rs->ctx, rs->job->id, "out of memory storing record %ld", rec->seq);
}

static void on_stage(void *user, const msc_stage_result *res) {
  run_state *rs = user;
  msd_job *job = rs->job;
  json_t *o = json_object();
  if (!o) return;
  json_object_set_new(o, "index", json_integer(res->index));
  json_object_set_new(o, "name", json_string(res->name));
  json_object_set_new(o, "step", json_integer(res->step));
  json_object_set_new(o, "time", msd_json_num(res->time));
  json_object_set_new(o, "volume_liquid", msd_json_num(res->volume_liquid));
  json_object_set_new(o, "saturation", msd_json_num(res->saturation));
  json_object_set_new(o, "suction", msd_json_num(res->suction));
  json_object_set_new(o, "regime", json_string(msc_regime_name(res->regime)));
  if (res->n_grains > 0 && res->n_grains <= MSD_GRAIN_ARRAYS_MAX && res->force)
    json_object_set_new(o, "force", vec3_array(res->force, res->n_grains));
  pthread_mutex_lock(&job->mu);
  json_object_set_new(o, "after_records", json_integer(job->n_recs));
  /* a resumed run repeats the stage ends after its checkpoint: replace rather than duplicate */
  size_t n = json_array_size(job->stages);
  while (n > 0) {
    json_t *last = json_array_get(job->stages, n - 1);
    if (json_integer_value(json_object_get(last, "index")) < res->index) break;
    json_array_remove(job->stages, --n);
  }
  json_array_append_new(job->stages, o);
  msd_job_notify(job);
  pthread_mutex_unlock(&job->mu);
  msd_job_log(rs->ctx, job, "stage %d '%s' ended at step %ld (saturation %.4g, suction %.4g Pa)", res->index,
              res->name, res->step, res->saturation, res->suction);
  msd_job_persist(rs->ctx, job);
}

static void on_progress(void *user, const msc_progress *p) {
  run_state *rs = user;
  msd_job *job = rs->job;
  double t = msd_mono();
  pthread_mutex_lock(&job->mu);
  if (rs->last_t > 0 && t > rs->last_t && p->step >= rs->last_step)
    job->steps_per_s = (double)(p->step - rs->last_step) / (t - rs->last_t);
  rs->last_t = t;
  rs->last_step = p->step;
  job->progress = isfinite(p->fraction) ? fmin(fmax(p->fraction, 0), 1) : job->progress;
  job->eta_s = p->eta_s;
  job->mlups = p->mlups;
  job->residual = p->residual;
  job->step = p->step;
  job->stage_index = p->stage_index;
  job->n_stages = p->n_stages;
  msd_strlcpy(job->stage, p->stage_name, sizeof job->stage);
  job->progress_version++;
  msd_job_notify(job);
  pthread_mutex_unlock(&job->mu);
}

static msc_control on_control(void *user) {
  run_state *rs = user;
  if (atomic_load(&rs->job->cancel_now)) return MSC_CONTROL_CANCEL;
  if (atomic_load(&rs->ctx->stopping)) return MSC_CONTROL_CHECKPOINT_AND_STOP;
  return MSC_CONTROL_CONTINUE;
}

static void on_log(void *user, const char *line) {
  run_state *rs = user;
  msd_job_log(rs->ctx, rs->job, "%s", line);
}

/* Moves job to its final (or queued-for-resume) state under both locks, then persists. */
static void finish(msd_ctx *ctx, msd_job *job, msd_worker *w, msd_state st, double run_started) {
  double now = msd_now();
  pthread_mutex_lock(&ctx->mu);
  pthread_mutex_lock(&job->mu);
  job->state = st;
  if (w->kind == MSD_DEV_CUDA && run_started > 0) job->gpu_seconds += now - run_started;
  if (msd_state_finished(st)) {
    job->finished = now;
    job->resume = false;
    if (st == MSD_SUCCEEDED) job->progress = 1.0;
    job->eta_s = st == MSD_SUCCEEDED ? 0 : NAN;
    if (job->series_fp) {
      fclose(job->series_fp);
      job->series_fp = NULL;
    }
  }
  job->state_version++;
  msd_job_notify(job);
  pthread_mutex_unlock(&job->mu);
  job->worker = -1;
  w->job = NULL;
  pthread_mutex_unlock(&ctx->mu);
  msd_job_persist(ctx, job);
}

static void fail(msd_ctx *ctx, msd_job *job, msd_worker *w, const char *kind, const char *msg,
                 const char *ptr, long step, double run_started) {
  pthread_mutex_lock(&job->mu);
  msd_job_set_error(job, kind, msg, ptr, step);
  pthread_mutex_unlock(&job->mu);
  msd_job_log(ctx, job, "failed (%s): %s%s%s", kind, msg, ptr && *ptr ? " at " : "", ptr ? ptr : "");
  finish(ctx, job, w, MSD_FAILED, run_started);
}

static bool contains_ci(const char *hay, const char *needle) {
  size_t n = strlen(needle);
  for (; *hay; hay++)
    if (!strncasecmp(hay, needle, n)) return true;
  return false;
}

static void run_job(msd_worker *w, msd_job *job) {
  msd_ctx *ctx = w->ctx;
  char path[MSD_PATH], result[MSD_PATH], ckpt[MSD_PATH];
  char *spec = NULL;
  size_t len = 0;
  double t0 = msd_now();
  msd_job_path(job, "spec.json", path, sizeof path);
  if (msd_read_file(path, (size_t)ctx->cfg.max_body_bytes + 1, &spec, &len) != 0) {
    fail(ctx, job, w, "io", strerror(errno), "", -1, 0);
    return;
  }
  msc_scene scene;
  msc_scene_init(&scene);
  json_t *errors = NULL;
  if (msd_spec_parse(spec, len, &scene, &errors) != 0) {
    json_t *e0 = json_array_get(errors, 0);
    const char *m = json_string_value(json_object_get(e0, "message"));
    const char *p = json_string_value(json_object_get(e0, "pointer"));
    fail(ctx, job, w, "validation", m ? m : "invalid spec", p ? p : "", -1, 0);
    json_decref(errors);
    free(spec);
    msc_scene_free(&scene);
    return;
  }
  free(spec);
  if (w->kind == MSD_DEV_CUDA) {
    scene.device.kind = MSC_DEVICE_CUDA;
    scene.device.index = w->device;
  } else {
    scene.device.kind = MSC_DEVICE_CPU;
    scene.device.index = -1;
  }
  msd_job_path(job, "result.h5", result, sizeof result);
  msd_job_path(job, "checkpoint.h5", ckpt, sizeof ckpt);
  const int ranks = scene.ranks;
  if (ranks > 1) msd_mpi_checkpoint_path(job, ckpt, sizeof ckpt); /* the manifest of the set over ranks */
  struct stat st;
  bool have_ckpt = stat(ckpt, &st) == 0 && S_ISREG(st.st_mode);
  bool resume = job->resume && have_ckpt;
  char unusable[1024] = "";
  if (resume) { /* a checkpoint of an older daemon, or a damaged one: start over rather than fail the job */
    msc_error why;
    msc_error_clear(&why);
    if (ranks > 1 ? !msd_mpi_checkpoint_usable(ckpt, ranks, &why) : !msc_run_checkpoint_usable(ckpt, &why)) {
      snprintf(unusable, sizeof unusable, "; the checkpoint cannot be resumed (%s), from the start",
               why.message);
      resume = false;
    }
  }
  /* a Slurm job of an earlier daemon may still run (and write its checkpoint set): it is followed again, and
   * the records and stage ends of its events file replace the job's from their first on */
  const bool slurm_follow = ranks > 1 && job->resume && msd_slurm_has_job(job);
  if (!resume && !slurm_follow) {
    /* a stale checkpoint of an earlier attempt must not be resumed later */
    if (ranks > 1)
      msd_mpi_checkpoint_remove(ckpt);
    else
      unlink(ckpt);
    pthread_mutex_lock(&job->mu);
    json_array_clear(job->stages);
    pthread_mutex_unlock(&job->mu);
  }
  if (msd_store_open_series(ctx, job, !resume && !slurm_follow) != 0) {
    fail(ctx, job, w, "io", "cannot open series.ndjson", "", -1, 0);
    msc_scene_free(&scene);
    return;
  }
  msd_job_log(ctx, job, "%s on %s (owner %s, %zu bytes planned)%s", resume ? "resuming" : "starting",
              w->label, job->owner, job->bytes_total,
              job->resume && !have_ckpt ? "; no checkpoint, from the start" : unusable);
  pthread_mutex_lock(&job->mu);
  job->device_note[0] = '\0'; /* a resumed job may land on another worker */
  pthread_mutex_unlock(&job->mu);
  if (job->dev_kind == MSD_DEV_ANY && w->kind == MSD_DEV_CPU) { /* "device": "auto" fell back to the CPU */
    int gpus = 0;
    for (int i = 0; i < ctx->n_workers; i++) gpus += ctx->workers[i].kind == MSD_DEV_CUDA;
    pthread_mutex_lock(&job->mu);
    snprintf(job->device_note, sizeof job->device_note,
             "device \"auto\": %s, so this job runs on the CPU backend (%s)",
             gpus ? "no GPU worker was free" : "this daemon has no GPU", w->label);
    pthread_mutex_unlock(&job->mu);
    msd_job_log(ctx, job, "%s", job->device_note);
  }

  run_state rs = {.ctx = ctx, .job = job, .w = w};
  msc_run_options opt;
  memset(&opt, 0, sizeof opt);
  opt.result_path = result;
  opt.checkpoint_path = ckpt;
  opt.checkpoint_every_s = ctx->cfg.checkpoint_every_s;
  opt.resume = resume;
  opt.device_index = w->kind == MSD_DEV_CUDA ? w->device : -1;
  opt.threads = w->kind == MSD_DEV_CPU ? ctx->cfg.omp_threads : 0;
  opt.cb.user = &rs;
  opt.cb.on_record = on_record;
  opt.cb.on_stage = on_stage;
  opt.cb.on_progress = on_progress;
  opt.cb.control = on_control;
  opt.cb.on_log = on_log;
  msc_run_status status = MSC_RUN_FAILED;
  msc_error err;
  msc_error_clear(&err);
  int rc;
  if (ranks > 1) { /* added (mpi, issue 10): an MPI job of its own processes (mpi_job.c) */
    msc_scene_free(&scene);
    rc = msd_mpi_run(ctx, job, ranks, resume, &opt.cb, &status, err.message, sizeof err.message);
    /* stopped by the daemon without its checkpoint (SIGTERM after the wait for SIGUSR1's): queued again, to
     * resume from its last complete set, or from the start without one */
    if (rc == 0 && status == MSC_RUN_CANCELLED && !atomic_load(&job->cancel_now) &&
        atomic_load(&ctx->stopping))
      status = MSC_RUN_SUSPENDED;
    /* cancelled: with --checkpoint the ranks read the first SIGTERM as checkpoint-and-stop (as `meniscus
     * run` does); the job is cancelled all the same, its set kept with its data */
    if (rc == 0 && status == MSC_RUN_SUSPENDED && atomic_load(&job->cancel_now)) status = MSC_RUN_CANCELLED;
  } else {
    rc = msc_run_execute(&scene, &opt, &status, &err);
    msc_scene_free(&scene);
  }

  pthread_mutex_lock(&job->mu);
  long step = job->step;
  pthread_mutex_unlock(&job->mu);
  if (rc != 0) {
    fail(ctx, job, w, contains_ci(err.message, "memory") ? "out_of_memory" : "engine", err.message, err.path,
         step, t0);
    return;
  }
  switch (status) {
  case MSC_RUN_SUCCEEDED: {
    pthread_mutex_lock(&job->mu);
    long nrec = job->n_recs;
    pthread_mutex_unlock(&job->mu);
    msd_job_log(ctx, job, "succeeded after %.1f s, %ld records", msd_now() - t0, nrec);
    finish(ctx, job, w, MSD_SUCCEEDED, t0);
    break;
  }
  case MSC_RUN_DIVERGED:
    fail(ctx, job, w, "divergence", err.message, err.path, step, t0);
    break;
  case MSC_RUN_REFUSED:
    fail(ctx, job, w, "stability", err.message, err.path, -1, t0);
    break;
  case MSC_RUN_CANCELLED: {
    char msg[128];
    snprintf(msg, sizeof msg, "cancelled by %s", job->cancelled_by[0] ? job->cancelled_by : "the daemon");
    pthread_mutex_lock(&job->mu);
    msd_job_set_error(job, "cancelled", msg, "", step);
    pthread_mutex_unlock(&job->mu);
    msd_job_log(ctx, job, "%s at step %ld (data kept)", msg, step);
    finish(ctx, job, w, MSD_CANCELLED, t0);
    break;
  }
  case MSC_RUN_SUSPENDED:
    pthread_mutex_lock(&ctx->mu);
    job->resume = true;
    pthread_mutex_unlock(&ctx->mu);
    msd_job_log(ctx, job, "checkpointed and stopped at step %ld; queued to resume", step);
    finish(ctx, job, w, MSD_QUEUED, t0);
    break;
  case MSC_RUN_FAILED:
  default:
    fail(ctx, job, w, contains_ci(err.message, "memory") ? "out_of_memory" : "engine",
         err.message[0] ? err.message : "run failed", err.path, step, t0);
    break;
  }
}

static void *worker_main(void *arg) {
  msd_worker *w = arg;
  msd_ctx *ctx = w->ctx;
  pthread_mutex_lock(&ctx->mu);
  while (!atomic_load(&ctx->stopping)) {
    msd_job *job = msd_queue_pick(ctx, w);
    if (!job) {
      struct timespec ts;
      clock_gettime(CLOCK_MONOTONIC, &ts);
      ts.tv_sec += 2; /* re-check admission now and then: free memory changes */
      pthread_cond_timedwait(&ctx->queue_cond, &ctx->mu, &ts);
      continue;
    }
    job->refs++;
    job->worker = w->index;
    w->job = job;
    pthread_mutex_lock(&job->mu);
    job->state = MSD_RUNNING;
    if (!(job->started > 0)) job->started = msd_now();
    msd_strlcpy(job->device, w->label, sizeof job->device);
    job->state_version++;
    msd_job_notify(job);
    pthread_mutex_unlock(&job->mu);
    pthread_mutex_unlock(&ctx->mu);
    msd_job_persist(ctx, job);
    run_job(w, job);
    msd_job_unref(ctx, job);
    pthread_mutex_lock(&ctx->mu);
    pthread_cond_broadcast(&ctx->queue_cond); /* a finished job may let another in */
  }
  ctx->workers_active--;
  pthread_cond_broadcast(&ctx->workers_cond);
  pthread_mutex_unlock(&ctx->mu);
  return NULL;
}

static int add_worker(msd_ctx *ctx, msd_dev_kind kind, int device) {
  msd_worker *nw = realloc(ctx->workers, (size_t)(ctx->n_workers + 1) * sizeof *nw);
  if (!nw) return -1;
  ctx->workers = nw;
  msd_worker *w = &ctx->workers[ctx->n_workers];
  memset(w, 0, sizeof *w);
  w->ctx = ctx;
  w->index = ctx->n_workers;
  w->kind = kind;
  w->device = device;
  if (kind == MSD_DEV_CUDA)
    snprintf(w->label, sizeof w->label, "cuda:%d", device);
  else
    snprintf(w->label, sizeof w->label, "cpu:%d", ctx->n_workers);
  ctx->n_workers++;
  return 0;
}

int msd_workers_start(msd_ctx *ctx) {
  msc_device_info info[64];
  int ndev = msc_cuda_devices(info, 64);
  if (ndev < 0) ndev = 0;
  const char *g = ctx->cfg.gpus;
  if (!strcmp(g, "auto")) {
    for (int i = 0; i < ndev; i++)
      if (add_worker(ctx, MSD_DEV_CUDA, info[i].index) != 0) return -1;
  } else if (strcmp(g, "none") != 0 && *g) {
    char list[256];
    msd_strlcpy(list, g, sizeof list);
    char *save = NULL;
    for (char *t = strtok_r(list, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
      long idx;
      bool found = false;
      if (msd_parse_long(t, &idx))
        for (int i = 0; i < ndev; i++) found |= info[i].index == idx;
      if (!found) {
        msd_log(ctx, NULL, "--gpus: no CUDA device '%s' (%d device(s) present)", t, ndev);
        return -1;
      }
      if (add_worker(ctx, MSD_DEV_CUDA, (int)idx) != 0) return -1;
    }
  }
  for (int i = 0; i < ctx->cfg.cpu_workers; i++)
    if (add_worker(ctx, MSD_DEV_CPU, -1) != 0) return -1;
  /* relabel CPU workers from 0 */
  int c = 0;
  for (int i = 0; i < ctx->n_workers; i++)
    if (ctx->workers[i].kind == MSD_DEV_CPU)
      snprintf(ctx->workers[i].label, sizeof ctx->workers[i].label, "cpu:%d", c++);
  if (ctx->n_workers == 0)
    msd_log(ctx, NULL, "warning: no workers (--cpu-workers 0 and no GPU); jobs will queue");
  for (int i = 0; i < ctx->n_workers; i++) {
    pthread_mutex_lock(&ctx->mu);
    ctx->workers_active++;
    pthread_mutex_unlock(&ctx->mu);
    if (pthread_create(&ctx->workers[i].thread, NULL, worker_main, &ctx->workers[i]) != 0) {
      pthread_mutex_lock(&ctx->mu);
      ctx->workers_active--;
      pthread_mutex_unlock(&ctx->mu);
      return -1;
    }
    ctx->workers[i].started = true;
    msd_log(ctx, NULL, "worker %s started", ctx->workers[i].label);
  }
  return 0;
}

int msd_workers_stop(msd_ctx *ctx, double timeout_s) {
  pthread_mutex_lock(&ctx->mu);
  pthread_cond_broadcast(&ctx->queue_cond);
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  double end = (double)ts.tv_sec + ts.tv_nsec * 1e-9 + timeout_s;
  ts.tv_sec = (time_t)end;
  ts.tv_nsec = (long)((end - (double)ts.tv_sec) * 1e9);
  while (ctx->workers_active > 0)
    if (pthread_cond_timedwait(&ctx->workers_cond, &ctx->mu, &ts) == ETIMEDOUT) break;
  int left = ctx->workers_active;
  pthread_mutex_unlock(&ctx->mu);
  if (left == 0)
    for (int i = 0; i < ctx->n_workers; i++)
      if (ctx->workers[i].started) {
        pthread_join(ctx->workers[i].thread, NULL);
        ctx->workers[i].started = false;
      }
  return left;
}
