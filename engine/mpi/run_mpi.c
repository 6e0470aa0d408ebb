/* msc_run_execute over MPI ranks (meniscus/run_mpi.h). */
#include "meniscus/run_mpi.h"

#include <dirent.h>
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "meniscus/backend_mpi.h"

typedef struct mpi_run_state {
  const msc_run_options *user; /* the caller's options (callbacks used on rank 0 only) */
  MPI_Comm comm;
  int rank;
} mpi_run_state;

/* Asked on every rank at the same points of the protocol; rank 0's answer counts. */
static msc_control bcast_control(void *u) {
  mpi_run_state *s = u;
  int ctl = MSC_CONTROL_CONTINUE;
  if (s->rank == 0 && s->user->cb.control) ctl = (int)s->user->cb.control(s->user->cb.user);
  if (MPI_Bcast(&ctl, 1, MPI_INT, 0, s->comm) != MPI_SUCCESS) return MSC_CONTROL_CANCEL;
  return (msc_control)ctl;
}

static void fwd_record(void *u, const msc_record *rec) {
  const mpi_run_state *s = u;
  s->user->cb.on_record(s->user->cb.user, rec);
}
static void fwd_stage(void *u, const msc_stage_result *res) {
  const mpi_run_state *s = u;
  s->user->cb.on_stage(s->user->cb.user, res);
}
static void fwd_progress(void *u, const msc_progress *p) {
  const mpi_run_state *s = u;
  s->user->cb.on_progress(s->user->cb.user, p);
}
static void fwd_log(void *u, const char *line) {
  const mpi_run_state *s = u;
  s->user->cb.on_log(s->user->cb.user, line);
}

/* Removes the files of a scratch folder (only plain names, no subfolders are made there), then the folder. */
static void remove_scratch(const char *dir) {
  DIR *d = opendir(dir);
  if (d) {
    struct dirent *e;
    char path[4096];
    while ((e = readdir(d)) != NULL) {
      if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
      snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
      unlink(path);
    }
    closedir(d);
  }
  rmdir(dir);
}

int msc_run_execute_mpi(const msc_scene *scene, const msc_run_options *opt, msc_run_status *status,
                        msc_error *err) {
  msc_run_status local_status = MSC_RUN_FAILED;
  if (!status) status = &local_status;
  *status = MSC_RUN_FAILED;
  if (!opt || !opt->result_path) return msc_error_set(err, "", "no result path given");
  int inited = 0;
  MPI_Initialized(&inited);
  if (!inited) return msc_error_set(err, "", "msc_run_execute_mpi: MPI is not initialised");
  mpi_run_state s = {.user = opt, .comm = MPI_COMM_NULL, .rank = 0};
  if (MPI_Comm_dup(MPI_COMM_WORLD, &s.comm) != MPI_SUCCESS)
    return msc_error_set(err, "", "msc_run_execute_mpi: MPI_Comm_dup failed");
  MPI_Comm_rank(s.comm, &s.rank);
  int ranks = 1;
  MPI_Comm_size(s.comm, &ranks);

  /* all callbacks go through s: rank 0 forwards them to the caller's, the others drop them */
  msc_run_options o = *opt;
  o.backend = &msc_backend_mpi_cpu;
  o.cb.user = &s;
  o.cb.control = bcast_control;
  o.cb.on_record = s.rank == 0 && opt->cb.on_record ? fwd_record : NULL;
  o.cb.on_stage = s.rank == 0 && opt->cb.on_stage ? fwd_stage : NULL;
  o.cb.on_progress = s.rank == 0 && opt->cb.on_progress ? fwd_progress : NULL;
  o.cb.on_log = s.rank == 0 && opt->cb.on_log ? fwd_log : NULL;
  /* per-rank checkpoints and their manifest are owed (docs/scale-out.md section 7) */
  if (ranks > 1) {
    o.checkpoint_path = NULL;
    o.resume = false;
  }
  char scratch[4096] = "", scratch_result[4200];
  int setup_ok = 1;
  if (s.rank != 0) {
    const char *tmp = getenv("TMPDIR");
    snprintf(scratch, sizeof scratch, "%s/meniscus-rank%d-XXXXXX", tmp && tmp[0] ? tmp : "/tmp", s.rank);
    if (!mkdtemp(scratch)) {
      setup_ok = 0;
      scratch[0] = '\0';
    } else {
      snprintf(scratch_result, sizeof scratch_result, "%s/result.h5", scratch);
      o.result_path = scratch_result;
    }
  }
  int all_ok = 0;
  MPI_Allreduce(&setup_ok, &all_ok, 1, MPI_INT, MPI_LAND, s.comm);
  int rc;
  if (!all_ok) {
    rc = msc_error_set(err, "", "msc_run_execute_mpi: a rank could not make its scratch folder in TMPDIR");
  } else {
    rc = msc_run_execute(scene, &o, status, err);
  }
  if (scratch[0]) remove_scratch(scratch);
  MPI_Comm_free(&s.comm);
  return rc;
}
