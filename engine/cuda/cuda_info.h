/* C-callable extras of the CUDA backend for benchmarks and diagnostics (not part of the backend table):
 * counted bytes per cell, device copy bandwidth. Only present when the engine is built with CUDA. */
#ifndef MSC_CUDA_INFO_H
#define MSC_CUDA_INFO_H

#include <stddef.h>

#include "meniscus/backend.h"

#ifdef __cplusplus
extern "C" {
#endif

/* bytes one time step must move through device memory per cell, as counted from the kernels' loads and stores
 */
size_t msc_cuda_bytes_per_cell_step(const msc_backend *b);
/* bytes a solid cell moves per step (its solid-map byte) */
size_t msc_cuda_bytes_per_solid_cell_step(const msc_backend *b);
/* device memory held per cell by the lattice buffers */
size_t msc_cuda_bytes_per_cell_memory(const msc_backend *b);
/* launch shape of the per-cell kernels: rows = 1 (128 cells along x) or 4 (32 x 4 tiles); returns the one
 * set. Results do not depend on it (each cell is independent). */
int msc_cuda_set_block_rows(msc_backend *b, int rows);
/* runs nsteps steps timing gather, ghosts + halo and sweep with device events: ms[0..2] per step */
int msc_cuda_step_breakdown(msc_backend *b, long nsteps, double ms[3], msc_error *err);
/* device-to-device cudaMemcpy of `bytes`, median of `reps` timed copies; *gbs counts bytes read + written */
int msc_cuda_copy_bandwidth(int device, size_t bytes, int reps, double *gbs, msc_error *err);

#ifdef __cplusplus
}
#endif
#endif
