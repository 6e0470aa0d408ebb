/* Collective helpers of a decomposed run (docs/scale-out.md sections 5-6): per-record reductions over all
 * ranks, and gathering a field's owned boxes onto one rank for snapshots and fetch_field. */
#ifndef MENISCUS_MPI_COLLECT_H
#define MENISCUS_MPI_COLLECT_H

#include <mpi.h>

#include "meniscus/backend.h"
#include "meniscus/decomp.h"
#include "meniscus/error.h"

#ifdef __cplusplus
extern "C" {
#endif

/* In place, on every rank: sums (volumes, kinetic energy, the per-sphere force, torque and coupling arrays
 * when not NULL, which must be NULL on all ranks or none), maxima (max_speed, phi_max), minimum (phi_min) and
 * the logical and of `finite`. Every rank ends with bit-identical values, so stage decisions taken from them
 * agree: the scalars are gathered and summed in rank order, the arrays reduced to rank 0 and broadcast. */
int msc_mpi_reduce_record(msc_reduction *r, int n_spheres, MPI_Comm comm, msc_error *err);
/* The same, but the arrays are summed on rank 0 only (MPI_Reduce, no broadcast: the writer is the one rank
 * that reads them); the other ranks' arrays keep their own partials. The scalars reach every rank as above.
 */
int msc_mpi_reduce_record_root(msc_reduction *r, int n_spheres, MPI_Comm comm, msc_error *err);

/* Gathers the owned cells of `local` (a padded field of d's subdomain of this rank, ncomp interleaved
 * doubles per cell: local[ncomp * msc_padded_idx(...) + k]) into `global` on rank `root`: ncomp doubles per
 * cell, cells in [z][y][x] order of the whole lattice (as fetch_field returns). `global` is used on root
 * only. Collective over comm (d's rank count). */
int msc_mpi_gather_field(const msc_decomp *d, MPI_Comm comm, int root, int pad, int ncomp,
                         const double *local, double *global, msc_error *err);

#ifdef __cplusplus
}
#endif
#endif
