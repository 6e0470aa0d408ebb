/* Jobs over MPI ranks in Slurm (slurm_job.h). Slurm's own commands are the interface (sbatch, squeue,
 * sacct, scancel): the daemon needs no Slurm library, and the job keeps running in Slurm while the daemon is
 * down. What the run reports comes from the events file that rank 0 appends to (mpi_job.c reads it). */
#include "slurm_job.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "mpi_job.h"
#include "util.h"

#define MSD_SLURM_CMD_TIMEOUT_S 60.0 /* one sbatch/squeue/scancel; Slurm's own MessageTimeout is 10 s */
#define MSD_SLURM_END_GRACE_S 30.0   /* after the run's "end" line, how long Slurm may take to finish it */
#define MSD_SLURM_TAIL_GRACE_S 5.0   /* after Slurm says finished, how long the events file may lag (NFS) */

typedef enum { SLURM_ACTIVE, SLURM_FINISHED, SLURM_UNKNOWN, SLURM_QUERY_FAILED } slurm_phase;

static void sleep_s(double s) {
  struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
  nanosleep(&ts, NULL);
}

/* A Slurm command: --slurm-bin/NAME, or NAME looked up in PATH */
static void slurm_cmd(const msd_ctx *ctx, const char *name, char *out, size_t n) {
  if (!ctx->cfg.slurm_bin[0] || !msd_fmt(out, n, "%s/%s", ctx->cfg.slurm_bin, name))
    msd_strlcpy(out, name, n);
}

/* Appends what is readable on fd to out (kept terminated, excess dropped); returns false at EOF or error. */
static bool read_some(int fd, char *out, size_t n, size_t *used) {
  char tmp[4096];
  ssize_t got = read(fd, tmp, sizeof tmp);
  if (got < 0 && (errno == EINTR || errno == EAGAIN)) return true;
  if (got <= 0) return false;
  size_t room = n - 1 - *used, take = (size_t)got < room ? (size_t)got : room;
  memcpy(out + *used, tmp, take);
  *used += take;
  out[*used] = '\0';
  return true;
}

/* Runs argv (no shell) and collects its stdout and stderr. Returns the exit status, or -1 with err set when
 * it could not be started, was killed, or ran past MSD_SLURM_CMD_TIMEOUT_S (a controller that does not
 * answer must not hold the worker forever). */
static int run_capture(char *const argv[], char *out, size_t out_n, char *err, size_t err_n) {
  out[0] = err[0] = '\0';
  int po[2], pe[2];
  if (pipe(po) != 0) {
    snprintf(err, err_n, "pipe: %s", strerror(errno));
    return -1;
  }
  if (pipe(pe) != 0) {
    snprintf(err, err_n, "pipe: %s", strerror(errno));
    close(po[0]);
    close(po[1]);
    return -1;
  }
  for (int i = 0; i < 2; i++) {
    fcntl(po[i], F_SETFD, FD_CLOEXEC);
    fcntl(pe[i], F_SETFD, FD_CLOEXEC);
  }
  pid_t pid = fork();
  if (pid < 0) {
    snprintf(err, err_n, "fork for %s: %s", argv[0], strerror(errno));
    close(po[0]);
    close(po[1]);
    close(pe[0]);
    close(pe[1]);
    return -1;
  }
  if (pid == 0) {
    /* the daemon blocks its signals for its signal thread: the command gets the default mask */
    sigset_t none;
    sigemptyset(&none);
    pthread_sigmask(SIG_SETMASK, &none, NULL);
    signal(SIGPIPE, SIG_DFL);
    int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    dup2(po[1], 1);
    dup2(pe[1], 2);
    execvp(argv[0], argv);
    dprintf(2, "exec %s: %s", argv[0], strerror(errno));
    _exit(127);
  }
  close(po[1]);
  close(pe[1]);
  size_t n_out = 0, n_err = 0;
  bool open_out = true, open_err = true, timed_out = false;
  const double deadline = msd_mono() + MSD_SLURM_CMD_TIMEOUT_S;
  while (open_out || open_err) {
    struct pollfd fds[2] = {{.fd = open_out ? po[0] : -1, .events = POLLIN},
                            {.fd = open_err ? pe[0] : -1, .events = POLLIN}};
    int r = poll(fds, 2, 200);
    if (r < 0 && errno != EINTR) break;
    if (r > 0) {
      if (fds[0].revents && !read_some(po[0], out, out_n, &n_out)) open_out = false;
      if (fds[1].revents && !read_some(pe[0], err, err_n, &n_err)) open_err = false;
    }
    if (msd_mono() > deadline) {
      timed_out = true;
      kill(pid, SIGKILL);
      break;
    }
  }
  close(po[0]);
  close(pe[0]);
  int ws = 0;
  while (waitpid(pid, &ws, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    snprintf(err, err_n, "%s did not answer within %.0f s", argv[0], MSD_SLURM_CMD_TIMEOUT_S);
    return -1;
  }
  if (!WIFEXITED(ws)) {
    snprintf(err, err_n, "%s ended by signal %d", argv[0], WIFSIGNALED(ws) ? WTERMSIG(ws) : -1);
    return -1;
  }
  return WEXITSTATUS(ws);
}

/* The first whitespace-delimited word of s into out (Slurm prints one value a line). */
static void first_word(const char *s, char *out, size_t n) {
  while (*s && isspace((unsigned char)*s)) s++;
  size_t k = 0;
  while (s[k] && !isspace((unsigned char)s[k]) && k + 1 < n) {
    out[k] = s[k];
    k++;
  }
  out[k] = '\0';
}

/* The last line of a command's message, for the job log (Slurm's errors are one line each) */
static void last_line(char *s) {
  size_t n = strlen(s);
  while (n > 0 && (s[n - 1] == '\n' || s[n - 1] == ' ')) s[--n] = '\0';
  char *nl = strrchr(s, '\n');
  if (nl) memmove(s, nl + 1, strlen(nl + 1) + 1);
}

/* Slurm's final job states (squeue's %T, sacct's State); any other named state is still in progress */
static bool state_finished(const char *state) {
  static const char *const done[] = {"COMPLETED", "CANCELLED", "FAILED",        "TIMEOUT",  "NODE_FAIL",
                                     "PREEMPTED", "BOOT_FAIL", "OUT_OF_MEMORY", "DEADLINE", "REVOKED"};
  for (size_t i = 0; i < sizeof done / sizeof done[0]; i++)
    if (!strcmp(state, done[i])) return true;
  return false;
}

/* The Slurm job's state: squeue while slurmctld still holds it (-t all: finished ones too, for MinJobAge),
 * else sacct (accounting, if the cluster has it). */
static slurm_phase slurm_state(const msd_ctx *ctx, const char *jobid, char *state, size_t n, char *err,
                               size_t err_n) {
  char cmd[MSD_PATH], out[1024];
  state[0] = '\0';
  slurm_cmd(ctx, "squeue", cmd, sizeof cmd);
  char *sq[] = {cmd, "-h", "-t", "all", "-j", (char *)jobid, "-o", "%T", NULL};
  int rc = run_capture(sq, out, sizeof out, err, err_n);
  if (rc < 0) return SLURM_QUERY_FAILED;
  if (rc == 0) first_word(out, state, n);
  /* an id slurmctld no longer holds: "Invalid job id specified" (exit 1) or, in some versions, no line */
  if (rc != 0 && !strstr(err, "nvalid job id")) {
    last_line(err);
    return SLURM_QUERY_FAILED;
  }
  if (state[0]) return state_finished(state) ? SLURM_FINISHED : SLURM_ACTIVE;
  slurm_cmd(ctx, "sacct", cmd, sizeof cmd);
  char *sa[] = {cmd, "-n", "-X", "-P", "-j", (char *)jobid, "-o", "State", NULL};
  char sa_err[512];
  if (run_capture(sa, out, sizeof out, sa_err, sizeof sa_err) == 0) first_word(out, state, n);
  if (!state[0]) return SLURM_UNKNOWN; /* "CANCELLED by 0" -> CANCELLED */
  return state_finished(state) ? SLURM_FINISHED : SLURM_ACTIVE;
}

/* A job submitted by an earlier run whose id never reached slurm.jobid (the daemon died inside sbatch):
 * found by its name, meniscus-<id>. */
static void find_by_name(const msd_ctx *ctx, const msd_job *job, char *jobid, size_t n) {
  char cmd[MSD_PATH], name[64], out[1024], err[512];
  slurm_cmd(ctx, "squeue", cmd, sizeof cmd);
  snprintf(name, sizeof name, "meniscus-%s", job->id);
  char *sq[] = {cmd, "-h", "-t", "all", "-n", name, "-o", "%i", NULL};
  jobid[0] = '\0';
  if (run_capture(sq, out, sizeof out, err, sizeof err) == 0) first_word(out, jobid, n);
}

bool msd_slurm_has_job(const msd_job *job) {
  char idfile[MSD_PATH];
  msd_job_path(job, "slurm.jobid", idfile, sizeof idfile);
  return access(idfile, F_OK) == 0;
}

static void read_jobid(const msd_job *job, char *jobid, size_t n) {
  char idfile[MSD_PATH], *text = NULL;
  size_t len = 0;
  jobid[0] = '\0';
  msd_job_path(job, "slurm.jobid", idfile, sizeof idfile);
  if (msd_read_file(idfile, 256, &text, &len) != 0) return;
  first_word(text, jobid, n);
  free(text);
}

/* s in single quotes for sh ('\'' for a quote inside) */
static void sh_quote(msd_buf *b, const char *s) {
  msd_buf_adds(b, "'");
  for (; *s; s++) {
    if (*s == '\'')
      msd_buf_adds(b, "'\\''");
    else
      msd_buf_add(b, s, 1);
  }
  msd_buf_adds(b, "'");
}

/* slurm.sh: the mpirun command of a local MPI job, run by Slurm in the job folder dir (absolute: the batch
 * job does not start in the daemon's working directory) */
static int write_script(const msd_ctx *ctx, const msd_job *job, const char *dir, int ranks, bool resume,
                        const char *path, char *msg, size_t msg_len) {
  char spec[MSD_PATH], result[MSD_PATH], events[MSD_PATH], manifest[MSD_PATH], every[32], tool[MSD_PATH],
      abs_tool[PATH_MAX], np[16], extra[1024];
  if (!msd_fmt(spec, sizeof spec, "%s/spec.json", dir) ||
      !msd_fmt(result, sizeof result, "%s/result.h5", dir) ||
      !msd_fmt(events, sizeof events, "%s/events.ndjson", dir) ||
      !msd_fmt(manifest, sizeof manifest, "%s/checkpoint.set", dir)) {
    snprintf(msg, msg_len, "job folder path too long");
    return -1;
  }
  msd_mpi_tool_path(tool, sizeof tool);
  /* a relative MENISCUS_MPI_TOOL means the daemon's working directory; a bare name stays a PATH lookup */
  if (strchr(tool, '/') && tool[0] != '/' && realpath(tool, abs_tool) && strlen(abs_tool) < sizeof tool)
    msd_strlcpy(tool, abs_tool, sizeof tool);
  /* checkpoints as for a local job: a job submitted again after Slurm lost it resumes from its set */
  msd_mpi_checkpoint_every(ctx, every, sizeof every);
  const msd_mpi_ckpt ck = {.manifest = manifest, .every = every, .resume = resume};
  char *argv[MSD_MPI_MAX_ARGS];
  int argc = msd_mpi_argv(ranks, tool, spec, result, events, &ck, np, sizeof np, extra, sizeof extra, argv,
                          MSD_MPI_MAX_ARGS);
  msd_buf b = {0};
  msd_buf_printf(&b,
                 "#!/bin/sh\n# meniscusd job %s (server/slurm_job.c): rank 0 appends to events.ndjson, "
                 "which the daemon tails\ncd ",
                 job->id);
  sh_quote(&b, dir);
  msd_buf_adds(&b, " || exit 1\nexec");
  for (int i = 0; i < argc; i++) {
    msd_buf_adds(&b, " ");
    sh_quote(&b, argv[i]);
  }
  msd_buf_adds(&b, "\n");
  int rc = -1;
  if (b.failed)
    snprintf(msg, msg_len, "out of memory writing %s", path);
  else if (msd_write_atomic(path, b.data, b.len) != 0)
    snprintf(msg, msg_len, "cannot write %s: %s", path, strerror(errno));
  else if (chmod(path, 0755) != 0)
    snprintf(msg, msg_len, "cannot make %s executable: %s", path, strerror(errno));
  else
    rc = 0;
  msd_buf_free(&b);
  return rc;
}

/* sbatch slurm.sh; the Slurm job id into jobid and slurm.jobid */
static int submit(msd_ctx *ctx, msd_job *job, int ranks, bool resume, char *jobid, size_t n, char *msg,
                  size_t msg_len) {
  char dir[PATH_MAX], script[MSD_PATH], log[MSD_PATH], idfile[MSD_PATH], cmd[MSD_PATH];
  msd_job_path(job, "slurm.jobid", idfile, sizeof idfile);
  if (!ctx->cfg.slurm_partition[0]) {
    snprintf(msg, msg_len, "the job was in Slurm and is gone; no --slurm-partition to submit it again");
    return -1;
  }
  if (!realpath(job->dir, dir)) {
    snprintf(msg, msg_len, "cannot resolve %s: %s", job->dir, strerror(errno));
    return -1;
  }
  if (!msd_fmt(script, sizeof script, "%s/slurm.sh", dir) || !msd_fmt(log, sizeof log, "%s/mpi.log", dir)) {
    snprintf(msg, msg_len, "job folder path too long");
    return -1;
  }
  if (write_script(ctx, job, dir, ranks, resume, script, msg, msg_len) != 0) return -1;
  char partition[160], name[64], ntasks[32], chdir_arg[MSD_PATH + 16], output[MSD_PATH + 16], extra[1024];
  snprintf(partition, sizeof partition, "--partition=%s", ctx->cfg.slurm_partition);
  snprintf(name, sizeof name, "--job-name=meniscus-%s", job->id);
  snprintf(ntasks, sizeof ntasks, "--ntasks=%d", ranks);
  msd_fmt(chdir_arg, sizeof chdir_arg, "--chdir=%s", dir);
  snprintf(output, sizeof output, "--output=%s", log);
  msd_strlcpy(extra, ctx->cfg.slurm_args, sizeof extra);
  slurm_cmd(ctx, "sbatch", cmd, sizeof cmd);
  char *argv[MSD_MPI_MAX_ARGS];
  int argc = 0;
  argv[argc++] = cmd;
  argv[argc++] = "--parsable";
  argv[argc++] = partition;
  argv[argc++] = name;
  argv[argc++] = ntasks;
  argv[argc++] = chdir_arg;
  argv[argc++] = output;
  char *save = NULL;
  for (char *t = strtok_r(extra, " ", &save); t && argc < MSD_MPI_MAX_ARGS - 2;
       t = strtok_r(NULL, " ", &save))
    argv[argc++] = t;
  argv[argc++] = script;
  argv[argc] = NULL;
  char out[1024], err[1024];
  int rc = run_capture(argv, out, sizeof out, err, sizeof err);
  /* --parsable prints "ID" or "ID;CLUSTER" */
  char word[64];
  first_word(out, word, sizeof word);
  char *semi = strchr(word, ';');
  if (semi) *semi = '\0';
  long id_num;
  if (rc != 0 || !msd_parse_long(word, &id_num)) {
    last_line(err);
    snprintf(msg, msg_len, "sbatch failed%s%s", err[0] ? ": " : "", err[0] ? err : "");
    return -1;
  }
  msd_strlcpy(jobid, word, n);
  char line[80];
  snprintf(line, sizeof line, "%s\n", jobid);
  if (msd_write_atomic(idfile, line, strlen(line)) != 0)
    msd_job_log(ctx, job, "cannot write %s (%s): a daemon restart finds the job by its name", idfile,
                strerror(errno));
  msd_job_log(ctx, job, "submitted to Slurm partition %s as job %s (%d tasks): %s", ctx->cfg.slurm_partition,
              jobid, ranks, script);
  return 0;
}

/* true when scancel took the request */
static bool scancel(msd_ctx *ctx, msd_job *job, const char *jobid) {
  char cmd[MSD_PATH], out[512], err[512];
  slurm_cmd(ctx, "scancel", cmd, sizeof cmd);
  char *argv[] = {cmd, (char *)jobid, NULL};
  int rc = run_capture(argv, out, sizeof out, err, sizeof err);
  last_line(err);
  if (rc == 0)
    msd_job_log(ctx, job, "scancel %s", jobid);
  else
    msd_job_log(ctx, job, "scancel %s failed (%d): %s; trying again", jobid, rc, err);
  return rc == 0;
}

/* the job object's "device" names the Slurm job (the worker had put its own label there) */
static void show_device(msd_job *job, const char *jobid) {
  pthread_mutex_lock(&job->mu);
  snprintf(job->device, sizeof job->device, "slurm:%.24s", jobid);
  msd_job_notify(job);
  pthread_mutex_unlock(&job->mu);
}

int msd_slurm_run(msd_ctx *ctx, msd_job *job, int ranks, bool resume, const msc_run_callbacks *cb,
                  msc_run_status *status, char *msg, size_t msg_len) {
  *status = MSC_RUN_FAILED;
  msg[0] = '\0';
  char events[MSD_PATH], idfile[MSD_PATH], stopped[MSD_PATH], jobid[64] = "", state[64] = "", err[1024];
  msd_job_path(job, "events.ndjson", events, sizeof events);
  msd_job_path(job, "slurm.jobid", idfile, sizeof idfile);
  msd_job_path(job, "slurm.stopped", stopped, sizeof stopped);
  /* a job queued to resume may still be in Slurm (daemon restart): follow it rather than submit again; one
   * whose run stopped with a checkpoint (slurm.stopped) is submitted again, not found again by its name */
  if (job->resume && access(stopped, F_OK) != 0) {
    read_jobid(job, jobid, sizeof jobid);
    if (!jobid[0]) find_by_name(ctx, job, jobid, sizeof jobid);
  } else {
    unlink(idfile);
  }
  int efd;
  if (jobid[0]) {
    slurm_phase ph = slurm_state(ctx, jobid, state, sizeof state, err, sizeof err);
    msd_job_log(ctx, job, "following Slurm job %s again after a daemon restart (%s)", jobid,
                ph == SLURM_QUERY_FAILED ? err
                : ph == SLURM_UNKNOWN    ? "no longer known to Slurm"
                                         : state);
    /* read again from its start: its records and stage ends replace the job's from their first on */
    efd = open(events, O_RDONLY | O_CREAT | O_CLOEXEC, 0644);
  } else {
    unlink(events);
    efd = open(events, O_RDONLY | O_CREAT | O_CLOEXEC, 0644);
    if (efd >= 0 && submit(ctx, job, ranks, resume, jobid, sizeof jobid, msg, msg_len) != 0) {
      close(efd);
      return -1;
    }
    if (efd >= 0) unlink(stopped); /* submitted: the new slurm.jobid is followed from now on */
  }
  if (efd < 0) {
    snprintf(msg, msg_len, "cannot open %s: %s", events, strerror(errno));
    return -1;
  }
  show_device(job, jobid);
  char buf[1 << 16];
  size_t used = 0;
  int ended = 0;
  bool scancelled = false, query_failing = false;
  double next_poll = 0, ended_at = 0, finished_at = 0, next_scancel = 0;
  slurm_phase ph = SLURM_ACTIVE;
  char last_state[64] = "";
  for (;;) {
    ended |= msd_mpi_drain(efd, buf, sizeof buf, &used, ctx, job, cb, status, msg, msg_len);
    const double now = msd_mono();
    if (ended && !(ended_at > 0)) ended_at = now;
    const bool cancel = atomic_load(&job->cancel_now);
    if (cancel && !scancelled && now >= next_scancel) {
      scancelled = scancel(ctx, job, jobid);
      next_scancel = now + (ctx->cfg.slurm_poll_s > 5 ? ctx->cfg.slurm_poll_s : 5);
      next_poll = 0;
    } else if (!cancel && !ended && atomic_load(&ctx->stopping)) {
      msd_job_log(ctx, job, "daemon stopping: Slurm job %s keeps running; the next daemon follows it again",
                  jobid);
      close(efd);
      *status = MSC_RUN_SUSPENDED;
      return 0;
    }
    if (finished_at > 0) {
      /* Slurm says the job is over: give the events file a moment to show its last lines (a shared
       * filesystem may lag), unless nothing more is wanted: cancelled, or gone from Slurm long ago */
      if (ended || scancelled || ph == SLURM_UNKNOWN || now - finished_at > MSD_SLURM_TAIL_GRACE_S) break;
    } else if (now >= next_poll) {
      next_poll = now + ctx->cfg.slurm_poll_s;
      ph = slurm_state(ctx, jobid, state, sizeof state, err, sizeof err);
      if (ph == SLURM_QUERY_FAILED) {
        if (!query_failing) msd_job_log(ctx, job, "cannot read the state of Slurm job %s: %s", jobid, err);
        query_failing = true;
      } else {
        if (query_failing) msd_job_log(ctx, job, "Slurm answers again");
        query_failing = false;
        if (strcmp(state, last_state) != 0 && state[0])
          msd_job_log(ctx, job, "Slurm job %s: %s", jobid, state);
        msd_strlcpy(last_state, state, sizeof last_state);
        if (ph != SLURM_ACTIVE) finished_at = now;
      }
    }
    /* the run reported its end but Slurm has not finished the job yet: do not wait forever */
    if (ended && finished_at <= 0 && now - ended_at > MSD_SLURM_END_GRACE_S) break;
    sleep_s(0.1);
  }
  ended |= msd_mpi_drain(efd, buf, sizeof buf, &used, ctx, job, cb, status, msg, msg_len);
  close(efd);
  if (ended && *status == MSC_RUN_SUSPENDED && !atomic_load(&job->cancel_now)) {
    /* the ranks checkpointed and stopped (SIGUSR1 from Slurm or a person): the job is queued to resume, and
     * the next run submits it again with --resume instead of following this finished Slurm job */
    char line[80];
    snprintf(line, sizeof line, "%s\n", jobid);
    if (msd_write_atomic(stopped, line, strlen(line)) != 0)
      msd_job_log(ctx, job, "cannot write %s: %s", stopped, strerror(errno));
    unlink(idfile);
    msd_job_log(ctx, job, "Slurm job %s stopped with a checkpoint; it is submitted again to resume", jobid);
  }
  if (!ended) {
    if (scancelled || !strcmp(state, "CANCELLED")) {
      *status = MSC_RUN_CANCELLED;
      snprintf(msg, msg_len, "Slurm job %s cancelled before the run reported its end", jobid);
    } else if (ph == SLURM_UNKNOWN) {
      *status = MSC_RUN_FAILED;
      snprintf(msg, msg_len,
               "Slurm job %s is no longer known to Slurm (squeue, sacct) and the run did not report its end "
               "(see mpi.log)",
               jobid);
    } else {
      *status = MSC_RUN_FAILED;
      snprintf(msg, msg_len, "Slurm job %s ended %s before the run reported its end (see mpi.log)", jobid,
               state[0] ? state : "in an unknown state");
    }
  }
  return 0;
}
