/* Jobs with "ranks" > 1 on a Slurm cluster (issue 10, docs/scale-out.md section 8): with --slurm-partition
 * set, the worker submits the mpirun command of mpi_job.h as a batch job with sbatch and follows it through
 * squeue (sacct once Slurm has forgotten it) and the events file its rank 0 writes. */
#ifndef MSD_SLURM_JOB_H
#define MSD_SLURM_JOB_H

#include <stdbool.h>

#include "daemon.h"
#include "meniscus/run.h"

/* Writes slurm.sh in the job folder (`exec mpirun -np N ... meniscus-mpi spec.json -o result.h5 --events
 * events.ndjson --quiet --checkpoint checkpoint.set ...`, the command of msd_mpi_argv, with --resume when
 * resume: a job whose Slurm job is gone is submitted again from its checkpoint set), submits it with
 * `sbatch --parsable --partition=P --job-name=meniscus-<id> --ntasks=N --chdir=<job> --output=<job>/mpi.log
 * [--slurm-args] slurm.sh` and keeps the Slurm job id in slurm.jobid. A job queued to resume (a daemon
 * restart) whose slurm.jobid names a job still known to Slurm is followed again instead: its events file is
 * read from the start, whose records and stage ends replace the job's from their first on. Cancel runs
 * `scancel ID`. A daemon stop leaves the Slurm job running and returns with *status MSC_RUN_SUSPENDED (the
 * job is queued to resume, which finds it again). A run that stopped with a checkpoint in Slurm (its "end"
 * line says suspended: SIGUSR1 from Slurm) moves its id from slurm.jobid to slurm.stopped, so that the next
 * run submits it again with --resume. Returns 0 when the submission and the watch worked (*status
 * says how the run ended, msg why), -1 with msg when sbatch failed. */
int msd_slurm_run(msd_ctx *ctx, msd_job *job, int ranks, bool resume, const msc_run_callbacks *cb,
                  msc_run_status *status, char *msg, size_t msg_len);

/* True when the job folder holds a Slurm job id (the job was submitted to Slurm by an earlier run). */
bool msd_slurm_has_job(const msd_job *job);

#endif
