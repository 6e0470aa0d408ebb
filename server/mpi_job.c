/* Jobs over MPI ranks (mpi_job.h). The run is a child process group (mpirun and its ranks); its rank 0
 * appends one JSON object a line to events.ndjson (engine/mpi/tool/meniscus_mpi.c), which this file tails. */
#include "mpi_job.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "slurm_job.h"
#include "util.h"

/* meniscus-mpi next to this executable (the build and install put them in one folder) */
void msd_mpi_tool_path(char *out, size_t n) {
  const char *env = getenv("MENISCUS_MPI_TOOL");
  if (env && *env) {
    msd_strlcpy(out, env, n);
    return;
  }
  char self[MSD_PATH - 32]; /* room for "/meniscus-mpi" in out */
  ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
  if (len <= 0) {
    msd_strlcpy(out, "meniscus-mpi", n);
    return;
  }
  self[len] = '\0';
  char *slash = strrchr(self, '/');
  if (slash) *slash = '\0';
  snprintf(out, n, "%s/meniscus-mpi", self);
}

static msc_run_status status_of(const char *name) {
  static const msc_run_status all[] = {MSC_RUN_SUCCEEDED, MSC_RUN_FAILED,    MSC_RUN_DIVERGED,
                                       MSC_RUN_REFUSED,   MSC_RUN_CANCELLED, MSC_RUN_SUSPENDED};
  for (size_t i = 0; i < sizeof all / sizeof all[0]; i++)
    if (name && strcmp(name, msc_run_status_name(all[i])) == 0) return all[i];
  return MSC_RUN_FAILED;
}

/* a stage end, stored as worker.c's on_stage stores it */
static void add_stage(msd_ctx *ctx, msd_job *job, json_t *o) {
  const long index = (long)json_integer_value(json_object_get(o, "index"));
  json_incref(o);
  pthread_mutex_lock(&job->mu);
  json_object_set_new(o, "after_records", json_integer(job->n_recs));
  /* a resumed run (or a Slurm job's events read again) repeats the stage ends after its start: replace */
  size_t n = json_array_size(job->stages);
  while (n > 0 && json_integer_value(json_object_get(json_array_get(job->stages, n - 1), "index")) >= index)
    json_array_remove(job->stages, --n);
  json_array_append_new(job->stages, o);
  msd_job_notify(job);
  pthread_mutex_unlock(&job->mu);
  msd_job_log(ctx, job, "stage %ld '%s' ended at step %lld", index,
              json_string_value(json_object_get(o, "name")) ? json_string_value(json_object_get(o, "name"))
                                                            : "",
              (long long)json_integer_value(json_object_get(o, "step")));
  msd_job_persist(ctx, job);
}

static double num_of(json_t *o, const char *key) {
  json_t *v = json_object_get(o, key);
  return json_is_number(v) ? json_number_value(v) : NAN;
}

/* One events line; returns 1 on the "end" line (status and message filled in). */
static int handle_line(msd_ctx *ctx, msd_job *job, const msc_run_callbacks *cb, const char *line,
                       msc_run_status *status, char *msg, size_t msg_len) {
  json_error_t jerr;
  json_t *ev = json_loads(line, 0, &jerr);
  if (!ev) return 0;
  const char *kind = json_string_value(json_object_get(ev, "event"));
  int end = 0;
  if (!kind) {
  } else if (!strcmp(kind, "record")) {
    json_t *rec = json_object_get(ev, "record");
    if (json_is_object(rec)) {
      json_incref(rec);
      if (msd_job_add_record(ctx, job, (long)json_integer_value(json_object_get(rec, "seq")), rec) != 0)
        msd_log(ctx, job->id, "out of memory storing a record");
    }
  } else if (!strcmp(kind, "stage")) {
    json_t *st = json_object_get(ev, "stage");
    if (json_is_object(st)) add_stage(ctx, job, st);
  } else if (!strcmp(kind, "progress")) {
    if (cb->on_progress) {
      msc_progress p;
      memset(&p, 0, sizeof p);
      p.stage_index = (int)json_integer_value(json_object_get(ev, "stage_index"));
      p.n_stages = (int)json_integer_value(json_object_get(ev, "n_stages"));
      const char *name = json_string_value(json_object_get(ev, "stage"));
      msd_strlcpy(p.stage_name, name ? name : "", sizeof p.stage_name);
      p.step = (long)json_integer_value(json_object_get(ev, "step"));
      p.fraction = num_of(ev, "fraction");
      p.eta_s = num_of(ev, "eta_s");
      p.mlups = num_of(ev, "mlups");
      p.residual = num_of(ev, "residual");
      cb->on_progress(cb->user, &p);
    }
  } else if (!strcmp(kind, "log")) {
    const char *text = json_string_value(json_object_get(ev, "line"));
    if (text && cb->on_log) cb->on_log(cb->user, text);
  } else if (!strcmp(kind, "end")) {
    *status = status_of(json_string_value(json_object_get(ev, "status")));
    const char *m = json_string_value(json_object_get(ev, "message"));
    msd_strlcpy(msg, m ? m : "", msg_len);
    end = 1;
  }
  json_decref(ev);
  return end;
}

/* Reads the complete lines added to fd since the last call; a partial last line waits in buf. */
int msd_mpi_drain(int fd, char *buf, size_t cap, size_t *used, msd_ctx *ctx, msd_job *job,
                  const msc_run_callbacks *cb, msc_run_status *status, char *msg, size_t msg_len) {
  int ended = 0;
  for (;;) {
    if (*used + 1 >= cap) *used = 0; /* a line longer than the buffer is not ours: drop it */
    ssize_t got = read(fd, buf + *used, cap - 1 - *used);
    if (got <= 0) break;
    *used += (size_t)got;
    buf[*used] = '\0';
    char *start = buf, *nl;
    while ((nl = strchr(start, '\n')) != NULL) {
      *nl = '\0';
      ended |= handle_line(ctx, job, cb, start, status, msg, msg_len);
      start = nl + 1;
    }
    *used = (size_t)(buf + *used - start);
    memmove(buf, start, *used);
  }
  return ended;
}

int msd_mpi_argv(int ranks, const char *tool, const char *spec, const char *result, const char *events,
                 const msd_mpi_ckpt *ck, char *np, size_t np_len, char *extra, size_t extra_len, char **argv,
                 int max_args) {
  /* argv: mpirun -np N [MENISCUS_MPIRUN_ARGS] meniscus-mpi spec -o result --events events --quiet
   *       [--checkpoint MANIFEST --checkpoint-every S [--resume]] */
  const char *mpirun = getenv("MENISCUS_MPIRUN");
  if (!mpirun || !*mpirun) mpirun = "mpirun";
  extra[0] = '\0';
  const char *env_args = getenv("MENISCUS_MPIRUN_ARGS");
  if (env_args) msd_strlcpy(extra, env_args, extra_len);
  snprintf(np, np_len, "%d", ranks);
  int argc = 0;
  argv[argc++] = (char *)mpirun;
  argv[argc++] = "-np";
  argv[argc++] = np;
  char *save = NULL;
  for (char *t = strtok_r(extra, " ", &save); t && argc < max_args - 16; t = strtok_r(NULL, " ", &save))
    argv[argc++] = t;
  argv[argc++] = (char *)tool;
  argv[argc++] = (char *)spec;
  argv[argc++] = "-o";
  argv[argc++] = (char *)result;
  argv[argc++] = "--events";
  argv[argc++] = (char *)events;
  argv[argc++] = "--quiet";
  if (ck && ck->manifest) {
    argv[argc++] = "--checkpoint";
    argv[argc++] = (char *)ck->manifest;
    argv[argc++] = "--checkpoint-every";
    argv[argc++] = (char *)ck->every;
    if (ck->resume) argv[argc++] = "--resume";
  }
  argv[argc] = NULL;
  return argc;
}

void msd_mpi_checkpoint_path(const msd_job *job, char *out, size_t n) {
  msd_job_path(job, "checkpoint.set", out, n);
}

void msd_mpi_checkpoint_every(const msd_ctx *ctx, char *out, size_t n) {
  /* --checkpoint-every 0 means at the stop only; meniscus-mpi reads 0 as its default of 300 s */
  snprintf(out, n, "%.9g", ctx->cfg.checkpoint_every_s > 0 ? ctx->cfg.checkpoint_every_s : 1e12);
}

/* The file that the manifest's line "rank K NAME" names (NAME in the manifest's folder); false without one */
static bool member_file(const char *manifest, const char *text, int rank, char *out, size_t n) {
  char want[32];
  snprintf(want, sizeof want, "rank %d ", rank);
  for (const char *line = text; line && *line; line = strchr(line, '\n') ? strchr(line, '\n') + 1 : NULL) {
    if (strncmp(line, want, strlen(want)) != 0) continue;
    const char *name = line + strlen(want);
    size_t len = strcspn(name, "\n");
    const char *slash = strrchr(manifest, '/');
    const int dir_len = slash ? (int)(slash - manifest) + 1 : 0;
    return msd_fmt(out, n, "%.*s%.*s", dir_len, manifest, (int)len, name) && len > 0;
  }
  return false;
}

bool msd_mpi_checkpoint_usable(const char *manifest, int ranks, msc_error *why) {
  char *text = NULL;
  size_t len = 0;
  if (msd_read_file(manifest, 1 << 20, &text, &len) != 0) {
    msc_error_set(why, "", "cannot read %s: %s", manifest, strerror(errno));
    return false;
  }
  int version = 0, set_ranks = 0;
  const char *r = strstr(text, "\nranks ");
  bool ok = sscanf(text, "meniscus-checkpoint-set %d", &version) == 1 && version == 1 && r &&
            sscanf(r, "\nranks %d", &set_ranks) == 1;
  if (!ok) {
    msc_error_set(why, "", "%s is not a checkpoint set manifest of version 1", manifest);
  } else if (set_ranks != ranks) {
    msc_error_set(why, "", "the checkpoint set was written by %d ranks, the job runs on %d", set_ranks,
                  ranks);
    ok = false;
  }
  for (int k = 0; ok && k < ranks; k++) {
    char file[MSD_PATH];
    if (!member_file(manifest, text, k, file, sizeof file)) {
      msc_error_set(why, "", "%s names no file for rank %d", manifest, k);
      ok = false;
    } else if (access(file, R_OK) != 0) {
      msc_error_set(why, "", "rank %d's checkpoint %s: %s", k, file, strerror(errno));
      ok = false;
    } else if (!msc_run_checkpoint_usable(file, why)) {
      ok = false;
    }
  }
  free(text);
  return ok;
}

void msd_mpi_checkpoint_remove(const char *manifest) {
  char *text = NULL, file[MSD_PATH];
  size_t len = 0;
  if (msd_read_file(manifest, 1 << 20, &text, &len) == 0) {
    for (int k = 0; member_file(manifest, text, k, file, sizeof file); k++) unlink(file);
    free(text);
  }
  unlink(manifest);
}

int msd_mpi_run(msd_ctx *ctx, msd_job *job, int ranks, bool resume, const msc_run_callbacks *cb,
                msc_run_status *status, char *msg, size_t msg_len) {
  /* with a Slurm partition configured the same command runs in a batch job (slurm_job.c); a job that an
   * earlier daemon gave to Slurm is followed there again */
  if (ctx->cfg.slurm_partition[0] || (job->resume && msd_slurm_has_job(job)))
    return msd_slurm_run(ctx, job, ranks, resume, cb, status, msg, msg_len);
  *status = MSC_RUN_FAILED;
  msg[0] = '\0';
  char spec[MSD_PATH], result[MSD_PATH], events[MSD_PATH], log[MSD_PATH], pidfile[MSD_PATH], tool[MSD_PATH];
  msd_job_path(job, "spec.json", spec, sizeof spec);
  msd_job_path(job, "result.h5", result, sizeof result);
  msd_job_path(job, "events.ndjson", events, sizeof events);
  msd_job_path(job, "mpi.log", log, sizeof log);
  msd_job_path(job, "mpirun.pid", pidfile, sizeof pidfile);
  msd_mpi_tool_path(tool, sizeof tool);
  unlink(events);
  int efd = open(events, O_RDONLY | O_CREAT | O_CLOEXEC, 0644);
  if (efd < 0) {
    snprintf(msg, msg_len, "cannot create %s: %s", events, strerror(errno));
    return -1;
  }
  char np[16], extra[1024], manifest[MSD_PATH], every[32];
  msd_mpi_checkpoint_path(job, manifest, sizeof manifest);
  msd_mpi_checkpoint_every(ctx, every, sizeof every);
  const msd_mpi_ckpt ck = {.manifest = manifest, .every = every, .resume = resume};
  char *argv[MSD_MPI_MAX_ARGS];
  msd_mpi_argv(ranks, tool, spec, result, events, &ck, np, sizeof np, extra, sizeof extra, argv,
               MSD_MPI_MAX_ARGS);
  const char *env_args = getenv("MENISCUS_MPIRUN_ARGS");
  msd_job_log(ctx, job, "starting %s -np %d %s (%s)%s", argv[0], ranks, tool, env_args ? env_args : "",
              resume ? ", resuming from its checkpoint set" : "");
  pid_t pid = fork();
  if (pid < 0) {
    close(efd);
    snprintf(msg, msg_len, "fork for mpirun failed: %s", strerror(errno));
    return -1;
  }
  if (pid == 0) {
    /* the child: own process group (cancel reaches mpirun alone, which forwards to the ranks) */
    setpgid(0, 0);
    /* the daemon blocks its signals for its signal thread and ignores SIGPIPE: mpirun must get SIGTERM */
    sigset_t none;
    sigemptyset(&none);
    pthread_sigmask(SIG_SETMASK, &none, NULL);
    signal(SIGPIPE, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    signal(SIGINT, SIG_DFL);
    int lfd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (lfd >= 0) {
      dup2(lfd, 1);
      dup2(lfd, 2);
      close(lfd);
    }
    execvp(argv[0], argv);
    dprintf(2, "exec %s: %s\n", argv[0], strerror(errno));
    _exit(127);
  }
  FILE *pf = fopen(pidfile, "w");
  if (pf) {
    fprintf(pf, "%ld\n", (long)pid);
    fclose(pf);
  }
  char buf[1 << 16];
  size_t used = 0;
  int ended = 0, wstatus = 0;
  bool signalled = false, stop_asked = false;
  double stop_at = 0;
  /* the daemon's stop: the ranks checkpoint at the end of their window, which must come before the daemon's
   * own deadline (--shutdown-timeout); past it, SIGTERM, and the job resumes from its previous set */
  const double stop_wait_s = fmax(ctx->cfg.shutdown_timeout_s - 2.0, 0.5);
  for (;;) {
    ended |= msd_mpi_drain(efd, buf, sizeof buf, &used, ctx, job, cb, status, msg, msg_len);
    const bool cancel = atomic_load(&job->cancel_now);
    if (!signalled && !stop_asked && !cancel && atomic_load(&ctx->stopping)) {
      /* SIGUSR1: checkpoint and stop (exit 4); mpirun forwards it to the ranks and, unlike SIGTERM, does not
       * kill them a second later */
      kill(pid, SIGUSR1);
      stop_asked = true;
      stop_at = msd_mono();
      msd_job_log(ctx, job, "daemon stopping: asked the ranks for a checkpoint (SIGUSR1 to mpirun)");
    }
    if (!signalled && (cancel || (stop_asked && msd_mono() - stop_at > stop_wait_s))) {
      if (!cancel) msd_job_log(ctx, job, "no checkpoint within %.0f s: SIGTERM to mpirun", stop_wait_s);
      kill(pid, SIGTERM);
      signalled = true;
    }
    pid_t w = waitpid(pid, &wstatus, WNOHANG);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) break;
    struct timespec ts = {0, 100 * 1000 * 1000};
    nanosleep(&ts, NULL);
  }
  ended |= msd_mpi_drain(efd, buf, sizeof buf, &used, ctx, job, cb, status, msg, msg_len);
  close(efd);
  unlink(pidfile);
  if (!ended) {
    *status = signalled || stop_asked ? MSC_RUN_CANCELLED : MSC_RUN_FAILED;
    if (WIFEXITED(wstatus))
      snprintf(msg, msg_len, "mpirun ended with code %d before the run reported its end (see mpi.log)",
               WEXITSTATUS(wstatus));
    else
      snprintf(msg, msg_len, "mpirun ended by signal %d before the run reported its end (see mpi.log)",
               WIFSIGNALED(wstatus) ? WTERMSIG(wstatus) : -1);
  }
  return 0;
}
