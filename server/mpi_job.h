/* Jobs whose spec asks for "ranks" > 1 (issue 10, docs/scale-out.md section 8): the worker starts the run as
 * an MPI job on this machine and watches it from its events file. */
#ifndef MSD_MPI_JOB_H
#define MSD_MPI_JOB_H

#include "daemon.h"
#include "meniscus/run.h"

/* Runs `mpirun -np ranks meniscus-mpi spec.json -o result.h5 --events events.ndjson --checkpoint ...` (below)
 * in the job folder and feeds its log lines, progress, records and stage ends to the job through cb (records
 * and stages straight into the job, with the same JSON as in-process runs); resume adds --resume. Cancel
 * sends SIGTERM to mpirun, which forwards it to the ranks; they stop at the same step. Returns 0 when the
 * launch and the watch worked (*status says how the run ended, msg why), -1 with msg when mpirun could not be
 * started. Environment: MENISCUS_MPIRUN (default "mpirun"), MENISCUS_MPIRUN_ARGS (extra flags, split on
 * spaces, e.g.
 * "--oversubscribe --allow-run-as-root"), MENISCUS_MPI_TOOL (default: meniscus-mpi next to meniscusd).
 * With --slurm-partition set, the command runs in a Slurm batch job instead (slurm_job.h). */
int msd_mpi_run(msd_ctx *ctx, msd_job *job, int ranks, bool resume, const msc_run_callbacks *cb,
                msc_run_status *status, char *msg, size_t msg_len);

/* Checkpoints of a job over ranks (docs/scale-out.md section 7): meniscus-mpi writes a set, one file per
 * rank, named by the manifest <job>/checkpoint.set, which it switches atomically once a new set is complete.
 * The run gets `--checkpoint <job>/checkpoint.set --checkpoint-every S` (S from --checkpoint-every; 0: at the
 * stop only) and, with resume, `--resume`. A daemon stop sends SIGUSR1 to mpirun (checkpoint and stop, exit
 * 4, status suspended), then SIGTERM if the ranks have not stopped 2 s before --shutdown-timeout ends; a
 * cancel sends SIGTERM. */
void msd_mpi_checkpoint_path(const msd_job *job, char *out, size_t n);
/* True when the manifest names a set of `ranks` files, each present, readable and of this meniscus's layout
 * (msc_run_checkpoint_usable); else why says which file and why. */
bool msd_mpi_checkpoint_usable(const char *manifest, int ranks, msc_error *why);
/* Removes the files the manifest names, then the manifest (a start from step 0). */
void msd_mpi_checkpoint_remove(const char *manifest);

/* Shared with slurm_job.c (which runs the same command in a batch job and tails the same events file). */
#define MSD_MPI_MAX_ARGS 64
/* meniscus-mpi's path: MENISCUS_MPI_TOOL, else next to meniscusd */
void msd_mpi_tool_path(char *out, size_t n);
/* The checkpoint arguments of the command: manifest NULL for none */
typedef struct msd_mpi_ckpt {
  const char *manifest; /* --checkpoint */
  const char *every;    /* --checkpoint-every, seconds as text (msd_mpi_checkpoint_every) */
  bool resume;          /* --resume */
} msd_mpi_ckpt;
/* --checkpoint-every's value for meniscus-mpi from the daemon's --checkpoint-every */
void msd_mpi_checkpoint_every(const msd_ctx *ctx, char *out, size_t n);
/* Fills argv (NULL-terminated, at most max_args entries) with the mpirun command above; its strings point
 * into the arguments, ck, np and extra (a copy of MENISCUS_MPIRUN_ARGS split in place). Returns argc. */
int msd_mpi_argv(int ranks, const char *tool, const char *spec, const char *result, const char *events,
                 const msd_mpi_ckpt *ck, char *np, size_t np_len, char *extra, size_t extra_len, char **argv,
                 int max_args);
/* Handles the complete events lines added to fd since the last call (a partial last line waits in buf,
 * *used bytes of cap); returns 1 once the "end" line was seen (status and msg set from it). */
int msd_mpi_drain(int fd, char *buf, size_t cap, size_t *used, msd_ctx *ctx, msd_job *job,
                  const msc_run_callbacks *cb, msc_run_status *status, char *msg, size_t msg_len);

#endif
