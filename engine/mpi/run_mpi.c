/* msc_run_execute over MPI ranks (meniscus/run_mpi.h). */
#include "meniscus/run_mpi.h"

#include <dirent.h>
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "meniscus/backend_mpi.h"
#include "mpi/checkpoint_set.h"

typedef struct mpi_run_state {
  const msc_run_options *user; /* the caller's options (callbacks used on rank 0 only) */
  MPI_Comm comm;
  int rank;
  double checkpoint_every_s; /* rank 0's checkpoint timer (the protocol's own is off on every rank) */
  double last_checkpoint;    /* MPI_Wtime of the start or of the last checkpoint asked for */
  bool at_window;            /* a record was just emitted: the next control call is the window's */
  long last_step;            /* rank 0: the step of the last record (the step of a window's checkpoint) */
  /* the checkpoint set (checkpoint_set.h), ranks > 1 with a checkpoint path only */
  bool ckset;              /* on */
  int ranks;               /* the communicator's size */
  const char *ck_manifest; /* the caller's checkpoint path: the manifest */
  long ck_generation;      /* the generation the manifest names, -1: none (or a legacy set) */
  char ck_committed[4200]; /* this rank's file of the set the manifest names ("" none) */
  char *ck_file;           /* the path the protocol reads (resume) and writes: o.checkpoint_path */
  size_t ck_file_len;      /* its buffer's size */
  bool ck_restoring;       /* ck_file still names the set being resumed: switch at the first control */
  bool ck_asked;           /* the last control answer asked for a checkpoint: commit at the next call */
} mpi_run_state;

/* The next generation's file of this rank into s->ck_file, where the protocol writes its next checkpoint. A
 * file of that name is left from an attempt that stopped before its commit: removed, so that only what this
 * run writes can be committed. */
static void ckset_next(mpi_run_state *s) {
  msc_ckset_generation_file(s->ck_manifest, s->ck_generation + 1, s->rank, s->ck_file, s->ck_file_len);
  char tmp[4300];
  snprintf(tmp, sizeof tmp, "%s.tmp", s->ck_file);
  unlink(s->ck_file);
  unlink(tmp);
}

/* Collective, after a control answer that asked for a checkpoint: when every rank has its file of the next
 * generation (the protocol wrote it after that answer), rank 0 switches the manifest to it and then each rank
 * removes its file of the previous set. Returns 1 committed, 0 when not every rank wrote (nothing to commit:
 * the answer came inside a window, where the protocol does not checkpoint; the files written are removed),
 * -1 with err when the manifest could not be written (the previous set stays the manifest's). */
static int ckset_commit(mpi_run_state *s, msc_error *err) {
  int have = access(s->ck_file, R_OK) == 0, all = 0;
  if (MPI_Allreduce(&have, &all, 1, MPI_INT, MPI_LAND, s->comm) != MPI_SUCCESS) all = 0;
  if (!all) {
    unlink(s->ck_file);
    return 0;
  }
  msc_error werr;
  msc_error_clear(&werr);
  int ok = 1;
  if (s->rank == 0)
    ok = msc_ckset_write(s->ck_manifest, s->ranks, s->ck_generation + 1, s->last_step, &werr) == 0;
  MPI_Bcast(&ok, 1, MPI_INT, 0, s->comm);
  if (!ok) {
    unlink(s->ck_file);
    if (s->rank != 0)
      return msc_error_set(err, "", "checkpoint set %s: rank 0 could not write it", s->ck_manifest);
    *err = werr;
    return -1;
  }
  /* a legacy set's rank 0 file was the manifest's own path, now replaced */
  if (s->ck_committed[0] && strcmp(s->ck_committed, s->ck_manifest) != 0) unlink(s->ck_committed);
  snprintf(s->ck_committed, sizeof s->ck_committed, "%s", s->ck_file);
  s->ck_generation++;
  if (s->rank == 0 && s->user->cb.on_log) {
    char line[4400];
    snprintf(line, sizeof line, "checkpoint set %s: generation %ld of %d ranks at step %ld", s->ck_manifest,
             s->ck_generation, s->ranks, s->last_step);
    s->user->cb.on_log(s->user->cb.user, line);
  }
  ckset_next(s);
  return 1;
}

/* Collective: rank 0 reads the manifest at the checkpoint path (at most MSC_CKSET_MAX_BYTES; *len -1: no
 * file) and every rank gets its bytes, so all ranks decide from the same text. */
static void read_manifest(mpi_run_state *s, char **text, long *len) {
  *text = NULL;
  *len = -1;
  if (s->rank == 0) {
    FILE *f = fopen(s->ck_manifest, "rb");
    if (f) {
      *text = malloc(MSC_CKSET_MAX_BYTES);
      *len = *text ? (long)fread(*text, 1, MSC_CKSET_MAX_BYTES, f) : 0;
      fclose(f);
    }
  }
  MPI_Bcast(len, 1, MPI_LONG, 0, s->comm);
  if (*len <= 0) return;
  if (s->rank != 0) *text = malloc((size_t)*len);
  int have = *text != NULL, all = 0;
  MPI_Allreduce(&have, &all, 1, MPI_INT, MPI_LAND, s->comm);
  if (!all) { /* out of memory for a manifest: read as invalid, on every rank */
    *len = 0;
    return;
  }
  MPI_Bcast(*text, (int)*len, MPI_CHAR, 0, s->comm);
}

/* After the run, on every rank that got here: a stop's checkpoint (status suspended) is only resumable once
 * the manifest names it, so commit it, and say so when that failed; any other end leaves a checkpoint of its
 * last window that no manifest will name: removed. */
static void ckset_finish(mpi_run_state *s, msc_run_status *status, msc_error *err) {
  if (*status == MSC_RUN_SUSPENDED && s->ck_asked) {
    s->ck_asked = false;
    msc_error e;
    msc_error_clear(&e);
    const int c = ckset_commit(s, &e);
    if (c == 1) return;
    *status = MSC_RUN_FAILED;
    if (c == 0)
      msc_error_set(err, "", "checkpoint set %s: a rank's file of the stop is missing", s->ck_manifest);
    else
      *err = e;
    return;
  }
  if (s->ck_asked) unlink(s->ck_file);
}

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
  if (s->ckset) {
    /* every rank passes here at the same calls with the same ctl, so the commit's collectives match */
    if (s->ck_restoring) {
      s->ck_restoring = false;
      ckset_next(s);
    }
    if (s->ck_asked) {
      s->ck_asked = false;
      msc_error e;
      msc_error_clear(&e);
      if (ckset_commit(s, &e) < 0 && s->rank == 0 && s->user->cb.on_log)
        s->user->cb.on_log(s->user->cb.user, e.message);
    }
    s->ck_asked = ctl == MSC_CONTROL_CHECKPOINT || ctl == MSC_CONTROL_CHECKPOINT_AND_STOP;
  }
  return (msc_control)ctl;
}

static void fwd_record(void *u, const msc_record *rec) {
  mpi_run_state *s = u;
  s->at_window = true;
  s->last_step = rec->step;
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
      const int len = snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
      if (len > 0 && (size_t)len < sizeof path) unlink(path);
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
  /* Checkpoints (docs/scale-out.md section 7): each rank writes its own file, with its slab of the lattice,
   * the DEM state and the protocol cursor, as a generation of the set that the manifest at the path asked
   * for names (checkpoint_set.h); bcast_control switches the manifest once every rank's file is complete. A
   * rank other than 0 keeps its (unused) copy of the results in PATH.rank<k>.h5, which a resume reopens as
   * rank 0 does its file. The wall-clock timer is rank 0's, asked at windows (bcast_control). */
  char ck_file[4200] = "", rank_result[4200] = "";
  char *ck_text = NULL;
  long ck_len = -1;
  msc_ckset set;
  memset(&set, 0, sizeof set);
  char set_why[512] = "";
  s.checkpoint_every_s = ranks > 1 && opt->checkpoint_path ? opt->checkpoint_every_s : 0;
  s.last_checkpoint = MPI_Wtime();
  s.last_step = -1;
  if (ranks > 1 && opt->checkpoint_path) {
    o.checkpoint_every_s = 0;
    if (s.rank != 0) {
      snprintf(rank_result, sizeof rank_result, "%s.rank%d.h5", opt->checkpoint_path, s.rank);
      o.result_path = rank_result;
    }
    s.ckset = true;
    s.ranks = ranks;
    s.ck_manifest = opt->checkpoint_path;
    s.ck_file = ck_file;
    s.ck_file_len = sizeof ck_file;
    /* the protocol reads and writes o.checkpoint_path; its buffer is ck_file, which bcast_control points at
     * the next generation (the protocol reads the path at each use, and only after a control answer) */
    o.checkpoint_path = ck_file;
    read_manifest(&s, &ck_text, &ck_len);
    msc_ckset_parse(ck_text, ck_len > 0 ? (size_t)ck_len : 0, ck_len >= 0, &set, set_why, sizeof set_why);
    s.ck_generation = set.kind == MSC_CKSET_MANIFEST ? set.generation : -1;
    if (set.kind == MSC_CKSET_MANIFEST || set.kind == MSC_CKSET_LEGACY)
      if (!msc_ckset_member(opt->checkpoint_path, ck_text, (size_t)ck_len, &set, s.rank, s.ck_committed,
                            sizeof s.ck_committed))
        s.ck_committed[0] = '\0';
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
  /* a resume needs the set of the same rank count: every rank's file, and none of a rank beyond the last
   * (every rank decides from the same manifest text and the same reductions, so all refuse or none) */
  char refused[1024] = "";
  if (s.ckset && opt->resume) {
    int have = s.ck_committed[0] && access(s.ck_committed, R_OK) == 0, all_have = 0, extra = 0;
    MPI_Allreduce(&have, &all_have, 1, MPI_INT, MPI_LAND, s.comm);
    if (set.kind == MSC_CKSET_LEGACY && s.rank == 0) {
      char next[4200];
      snprintf(next, sizeof next, "%s.rank%d", opt->checkpoint_path, ranks);
      extra = access(next, F_OK) == 0;
    }
    MPI_Bcast(&extra, 1, MPI_INT, 0, s.comm);
    if (set.kind == MSC_CKSET_NONE)
      snprintf(refused, sizeof refused, "resume over %d ranks: no checkpoint set at %s", ranks,
               opt->checkpoint_path);
    else if (set.kind == MSC_CKSET_INVALID)
      snprintf(refused, sizeof refused, "resume over %d ranks: %s is %s", ranks, opt->checkpoint_path,
               set_why);
    else if (set.kind == MSC_CKSET_MANIFEST && set.ranks != ranks)
      snprintf(
          refused, sizeof refused,
          "resume over %d ranks: the checkpoint set %s was written by %d ranks; restart on the rank count "
          "that wrote it",
          ranks, opt->checkpoint_path, set.ranks);
    else if (!all_have || extra)
      snprintf(refused, sizeof refused,
               "resume over %d ranks: the checkpoint set %s was not written by %d ranks (%s); restart on the "
               "rank count that wrote it",
               ranks, opt->checkpoint_path, ranks,
               extra ? "it has a file of a further rank" : "a rank's file is missing");
    if (!refused[0]) {
      snprintf(ck_file, sizeof ck_file, "%s", s.ck_committed);
      s.ck_restoring = true;
    }
  } else if (s.ckset) {
    ckset_next(&s);
  }
  free(ck_text);
  int rc;
  if (!all_ok) {
    rc = msc_error_set(err, "", "msc_run_execute_mpi: a rank could not make its scratch folder in TMPDIR");
  } else if (refused[0]) {
    rc = msc_error_set(err, "", "%s", refused);
  } else {
    rc = msc_run_execute(scene, &o, status, err);
    if (rc == 0 && s.ckset) ckset_finish(&s, status, err);
  }
  if (scratch[0]) remove_scratch(scratch);
  MPI_Comm_free(&s.comm);
  return rc;
}
