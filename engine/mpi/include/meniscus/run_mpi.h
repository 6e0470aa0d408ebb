/* One run over the ranks of MPI_COMM_WORLD (docs/scale-out.md sections 5-8): every rank runs the same
 * protocol on the CPU backend over ranks (meniscus/backend_mpi.h), so stage decisions agree without extra
 * messages. Rank 0 is the only writer: it writes opt->result_path, with the layout of a single-rank run,
 * and it alone gets the callbacks. The other ranks write to a scratch folder that is removed at the end.
 * opt->cb.control is asked on rank 0 and its answer broadcast, so every rank stops at the same step.
 * Collective: call it on every rank with the same scene. */
#ifndef MENISCUS_RUN_MPI_H
#define MENISCUS_RUN_MPI_H

#include "meniscus/run.h"

#ifdef __cplusplus
extern "C" {
#endif

int msc_run_execute_mpi(const msc_scene *scene, const msc_run_options *opt, msc_run_status *status,
                        msc_error *err);

#ifdef __cplusplus
}
#endif
#endif
