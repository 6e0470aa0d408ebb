/* Where the condensation / evaporation operator acts (docs/model.md section 8): fluid cells within
 * msc_volume_mask_radius(W) cells (Chebyshev distance) of an interface cell, a fluid cell with a face
 * neighbour of fluid on the other side of phi = 1/2. Farther away the profile shift would only scale the
 * residual phi of the bulk gas by k (and 1 - phi of the bulk liquid by 1/k): over the many increments of a
 * wetting path that grew the haze on the grains into specks of liquid (docs/stability.md item 22). Shared by
 * the CPU backend, its z-slab windows (engine/mpi) and, as the same rules, the CUDA backend (cuda/volume.cu).
 * No MPI here. */
#ifndef MSC_LBM_VOLUME_MASK_H
#define MSC_LBM_VOLUME_MASK_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* 2 W cells: beyond them the equilibrium profile differs from its bulk value by e^-8 = 3.4e-4, so leaving
 * those cells alone changes the shifted profile by less than that */
static inline int msc_volume_mask_radius(double width_lat) {
  return (int)ceil(2.0 * width_lat);
}

struct msc_backend;

/* Interface flags (0/1) of planes [z_lo, z_hi) of a CPU lattice from its phi as it is (update it first),
 * flags[(z - z_lo) nx ny + y nx + x]. A face neighbour outside the lattice on a wall axis, or solid, does
 * not count; on a periodic axis the neighbour wraps. */
void msc_lbm_interface_flags(const struct msc_backend *b, int z_lo, int z_hi, uint8_t *flags);

/* The mask itself is the dilation of these flags by msc_volume_mask_radius: observe/dilate.h. */

#ifdef __cplusplus
}
#endif

#endif
