/* The CPU backend over the ranks of MPI_COMM_WORLD, one z slab per rank (docs/scale-out.md section 3).
 * It has the msc_backend_ops interface, so the protocol (engine/protocol) runs unchanged on every rank:
 * every call is collective and must be made on all ranks in the same order, which holds because the
 * protocol's decisions come from values that are identical on all ranks (reductions, gathered fields).
 *
 * Each rank runs the CPU kernels on its slab only. Per step it exchanges with each neighbour the
 * populations of g and h that cross the face (one plane) and phi to the depth its stencils and the wetting
 * ghosts next to the face need, overlapped with the interior planes (backend_mpi.c). Every owned cell is
 * computed exactly as on one rank (the window computes the solids' geometry in whole-lattice coordinates):
 * fields are bit-identical on 1, 2, 4 ... ranks, and so are the record's cell sums, which are added in a
 * chain over the ranks in z order. Force sums over ranks are added in rank order (within round-off of one
 * rank). fetch_field gives every rank the whole field. save_state / load_state hold one rank's slab:
 * restart on the same rank count (docs/scale-out.md section 7). */
#ifndef MENISCUS_BACKEND_MPI_H
#define MENISCUS_BACKEND_MPI_H

#include "meniscus/backend.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Planes stored beyond each slab face that has a neighbour (docs/scale-out.md section 2): the record's force
 * sums read g and phi 2 planes out, and phi is exchanged as deep as the wetting ghosts of the plane next to
 * the face read (2 planes for spheres of 3 cells radius and more, 3 below); a deeper need is refused. A slab
 * must be at least this thick. */
#define MSC_MPI_GHOST_PLANES 4

/* What the exchange of one rank costs (msc_backend_mpi_halo_stats). */
typedef struct msc_mpi_halo_stats {
  int ghost_planes;        /* MSC_MPI_GHOST_PLANES on more than one rank, else 0 */
  int depth_phi;           /* planes of phi exchanged per step (agreed by all ranks at each set_solids) */
  size_t bytes_sent_step;  /* bytes this rank sent in its last step, both faces (the step's two messages) */
  size_t bytes_sent_total; /* bytes sent by the steps since create */
  double step_seconds;     /* wall time in the steps since create (MPI_Wtime) */
  double wait_seconds;     /* of which waiting for the step's messages (MPI_Waitall): the part not hidden */
  long steps;              /* steps since create, on more than one rank */
  size_t mask_bytes_sent;  /* bytes of interface flags this rank sent for the last change_volume's mask */
  size_t coupling_bytes_sent; /* bytes of grain force partials this rank sent to owners, last coupling step */
  size_t coupling_bytes_dense; /* what every grain's partials to its owner would have been (session 6) */
} msc_mpi_halo_stats;

extern const msc_backend_ops msc_backend_mpi_cpu;
/* The exchange counters of a backend made by msc_backend_mpi_cpu.create (local, no communication). */
int msc_backend_mpi_halo_stats(const msc_backend *b, msc_mpi_halo_stats *out);

#ifdef __cplusplus
}
#endif
#endif
