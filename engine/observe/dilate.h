/* Chebyshev dilation of a byte grid (one axis at a time, a sliding count per line): the cells within r cells
 * of a flagged one. Used for the cells near a solid of the clusters' pressure sums (fluid_observables.c) and
 * the cells near an interface of the volume operator (lbm/volume_mask.c). */
#ifndef MSC_OBSERVE_DILATE_H
#define MSC_OBSERVE_DILATE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Dilation by r cells of the flags of a whole grid n[0] x n[1] x n[2] ([z][y][x]): wraps on periodic axes,
 * clips on the others. flags is overwritten (dilated along x and y), tmp holds n[0] n[1] n[2] bytes of
 * scratch; out receives planes [z_lo, z_hi) as 0/1. Returns the number of cells set in out. */
size_t msc_dilate_chebyshev(uint8_t *flags, uint8_t *tmp, const int n[3], const bool periodic[3], int r,
                            int z_lo, int z_hi, uint8_t *out);

#ifdef __cplusplus
}
#endif

#endif
