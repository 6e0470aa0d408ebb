/* C-callable extras of the CUDA backend for benchmarks and diagnostics (not part of the backend table):
 * counted bytes per cell, device copy bandwidth. Only present when the engine is built with CUDA. */
#ifndef MSC_CUDA_INFO_H
#define MSC_CUDA_INFO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "meniscus/backend.h"
#include "meniscus/observe.h"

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
/* streaming: inplace = 1 (the default) keeps one copy of each population set (AA pattern, engine/cuda/
 * inplace.cu), 0 two copies (A/B, the CPU's scheme; for comparison). Results are bit-identical. Callable at
 * any time (the state is kept); switching to A/B allocates the second copies. */
int msc_cuda_set_streaming(msc_backend *b, int inplace, msc_error *err);
int msc_cuda_streaming_inplace(const msc_backend *b);
/* runs nsteps steps timing gather, ghosts + halo and sweep with device events: ms[0..2] per step */
int msc_cuda_step_breakdown(msc_backend *b, long nsteps, double ms[3], msc_error *err);
/* Connected components of the liquid (phi > 0.5) or gas phase on the device (engine/cuda/clusters.cu): the
 * table of msc_clusters_find (6-connected, periodic-aware, spans, faces, touched grains = spheres with index
 * < n_grains) with the same cluster numbering; volumes are summed in another order (a few ulp). Only
 * per-cluster values cross to the host; labels = true also fills out->label (n int32), else it is NULL.
 * Free with msc_clusters_free. */
int msc_cuda_clusters(msc_backend *b, bool liquid, int n_grains, bool labels, msc_clusters *out,
                      msc_error *err);
/* The backend's cluster_sums op (backend.h): msc_cuda_clusters without labels, plus the clusters' pressure
 * sums of msc_fluid_cluster_sums computed on the device. */
int msc_cuda_cluster_sums(msc_backend *b, bool liquid, int n_grains, msc_clusters *out,
                          msc_cluster_sums *sums, msc_error *err);
/* the device's solid owner map (sphere index, n_spheres + plane index, -1 fluid) into host[n] */
int msc_cuda_fetch_owner(msc_backend *b, int32_t *host, msc_error *err);
/* device-to-device cudaMemcpy of `bytes`, median of `reps` timed copies; *gbs counts bytes read + written */
int msc_cuda_copy_bandwidth(int device, size_t bytes, int reps, double *gbs, msc_error *err);

#ifdef __cplusplus
}
#endif
#endif
