/* The CPU backend over the ranks of MPI_COMM_WORLD, one z slab per rank (docs/scale-out.md section 3).
 * It has the msc_backend_ops interface, so the protocol (engine/protocol) runs unchanged on every rank:
 * every call is collective and must be made on all ranks in the same order, which holds because the
 * protocol's decisions come from values that are identical on all ranks (reductions, gathered fields).
 *
 * Each rank runs an ordinary CPU lattice on its slab plus ghost planes (2 of g, 5 of h) that the
 * neighbouring ranks overwrite before every step. Nothing else of the step is changed, so every owned cell
 * is computed exactly as on one rank (the window computes the solids' geometry in whole-lattice
 * coordinates): fields are bit-identical on 1, 2, 4 ... ranks, and so are the record's cell sums, which are
 * added in a chain over the ranks in z order. Force sums over ranks are added in rank order (within
 * round-off of one rank). fetch_field gives every rank the whole field. Checkpoints are refused on more than
 * one rank (owed, docs/scale-out.md section 7). */
#ifndef MENISCUS_BACKEND_MPI_H
#define MENISCUS_BACKEND_MPI_H

#include "meniscus/backend.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Ghost planes of each distribution set held and exchanged per side (docs/scale-out.md section 3):
 * g: pull streaming reads 1 plane, and the force extrapolation evaluates the moments at x_f - e_a, 1 more;
 * h: phi = sum of pulled h (1) at the planes the gradient stencil (1) and the wetting probes of the ghost
 * solid cells of that plane (up to 3) read. */
#define MSC_MPI_GHOST_G 2
#define MSC_MPI_GHOST_H 5

extern const msc_backend_ops msc_backend_mpi_cpu;

#ifdef __cplusplus
}
#endif
#endif
