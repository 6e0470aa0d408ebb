/* Jobs whose spec asks for "ranks" > 1 (issue 10, docs/scale-out.md section 8): the worker starts the run as
 * an MPI job on this machine and watches it from its events file. */
#ifndef MSD_MPI_JOB_H
#define MSD_MPI_JOB_H

#include "daemon.h"
#include "meniscus/run.h"

/* Runs `mpirun -np ranks meniscus-mpi spec.json -o result.h5 --events events.ndjson` in the job folder and
 * feeds its log lines, progress, records and stage ends to the job through cb (records and stages straight
 * into the job, with the same JSON as in-process runs). Cancel sends SIGTERM to mpirun, which forwards it to
 * the ranks; they stop at the same step. Returns 0 when the launch and the watch worked (*status says how the
 * run ended, msg why), -1 with msg when mpirun could not be started.
 * Environment: MENISCUS_MPIRUN (default "mpirun"), MENISCUS_MPIRUN_ARGS (extra flags, split on spaces, e.g.
 * "--oversubscribe --allow-run-as-root"), MENISCUS_MPI_TOOL (default: meniscus-mpi next to meniscusd). */
int msd_mpi_run(msd_ctx *ctx, msd_job *job, int ranks, const msc_run_callbacks *cb, msc_run_status *status,
                char *msg, size_t msg_len);

#endif
