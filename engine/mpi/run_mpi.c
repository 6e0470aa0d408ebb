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
  double checkpoint_every_s; /* rank 0's checkpoint timer (the protocol's own is off on every rank) */
  double last_checkpoint;    /* MPI_Wtime of the start or of the last checkpoint asked for */
  bool at_window;            /* a record was just emitted: the next control call is the window's */
} mpi_run_state;

/* Asked on every rank at the same points of the protocol; rank 0's answer counts. The checkpoint timer runs
 * on rank 0 only and is asked at the end of a window (after its record), where the protocol acts on
 * MSC_CONTROL_CHECKPOINT, so every rank writes at the same step (docs/scale-out.md section 7). */
static msc_control bcast_control(void *u) {
  mpi_run_state *s = u;
  int ctl = MSC_CONTROL_CONTINUE;
  if (s->rank == 0) {
    if (s->user->cb.control) ctl = (int)s->user->cb.control(s->user->cb.user);
    if (s->at_window && ctl == MSC_CONTROL_CONTINUE && s->checkpoint_every_s > 0 &&
        MPI_Wtime() - s->last_checkpoint >= s->checkpoint_every_s)
      ctl = MSC_CONTROL_CHECKPOINT;
    if (s->at_window && (ctl == MSC_CONTROL_CHECKPOINT || ctl == MSC_CONTROL_CHECKPOINT_AND_STOP))
      s->last_checkpoint = MPI_Wtime();
    s->at_window = false;
  }
  if (MPI_Bcast(&ctl, 1, MPI_INT, 0, s->comm) != MPI_SUCCESS) return MSC_CONTROL_CANCEL;
  return (msc_control)ctl;
}

static void fwd_record(void *u, const msc_record *rec) {
  mpi_run_state *s = u;
  s->at_window = true;
  if (s->user->cb.on_record) s->user->cb.on_record(s->user->cb.user, rec);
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
  mpi_run_state s = {.user = opt, .comm = MPI_COMM_NULL, .rank = 0, .at_window = false};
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
  o.cb.on_record = s.rank == 0 ? fwd_record : NULL;
  o.cb.on_stage = s.rank == 0 && opt->cb.on_stage ? fwd_stage : NULL;
  o.cb.on_progress = s.rank == 0 && opt->cb.on_progress ? fwd_progress : NULL;
  o.cb.on_log = s.rank == 0 && opt->cb.on_log ? fwd_log : NULL;
  /* Checkpoints (docs/scale-out.md section 7): each rank writes its own file, rank 0 the path asked for,
   * rank k PATH.rank<k>, with its slab of the lattice, the DEM state and the protocol cursor. A rank other
   * than 0 then keeps its (unused) copy of the results in PATH.rank<k>.h5, which a resume reopens as rank 0
   * does its file. The wall-clock timer is rank 0's, asked at windows (bcast_control). */
  char rank_checkpoint[4200] = "", rank_result[4200] = "";
  s.checkpoint_every_s = ranks > 1 && opt->checkpoint_path ? opt->checkpoint_every_s : 0;
  s.last_checkpoint = MPI_Wtime();
  if (ranks > 1 && opt->checkpoint_path) {
    o.checkpoint_every_s = 0;
    if (s.rank != 0) {
      snprintf(rank_checkpoint, sizeof rank_checkpoint, "%s.rank%d", opt->checkpoint_path, s.rank);
      snprintf(rank_result, sizeof rank_result, "%s.rank%d.h5", opt->checkpoint_path, s.rank);
      o.checkpoint_path = rank_checkpoint;
      o.result_path = rank_result;
    }
  }
  char scratch[4096] = "", scratch_result[4200];
  int setup_ok = 1;
  if (s.rank != 0 && !rank_result[0]) {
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
  /* a resume needs the set of the same rank count: every rank's file, and none of a rank beyond the last */
  int have = 1, all_have = 1, extra = 0;
  if (ranks > 1 && opt->resume && opt->checkpoint_path) {
    have = access(o.checkpoint_path, R_OK) == 0;
    MPI_Allreduce(&have, &all_have, 1, MPI_INT, MPI_LAND, s.comm);
    if (s.rank == 0) {
      char next[4200];
      snprintf(next, sizeof next, "%s.rank%d", opt->checkpoint_path, ranks);
      extra = access(next, F_OK) == 0;
    }
    MPI_Bcast(&extra, 1, MPI_INT, 0, s.comm);
  }
  int rc;
  if (!all_ok) {
    rc = msc_error_set(err, "", "msc_run_execute_mpi: a rank could not make its scratch folder in TMPDIR");
  } else if (!all_have || extra) {
    rc = msc_error_set(err, "",
                       "resume over %d ranks: the checkpoint set %s%s was not written by %d ranks (%s); "
                       "restart on the rank count that wrote it",
                       ranks, opt->checkpoint_path, ranks > 1 ? "[.rank<k>]" : "", ranks,
                       extra ? "it has a file of a further rank" : "a rank's file is missing");
  } else {
    rc = msc_run_execute(scene, &o, status, err);
  }
  if (scratch[0]) remove_scratch(scratch);
  MPI_Comm_free(&s.comm);
  return rc;
}
