/* Deterministic two-stage reductions: a fixed grid of MSC_CU_RED_BLOCKS blocks walks the cells with a grid
 * stride, each block reduces its threads in a fixed tree into partial[block * MSC_CU_RED_SLOTS + slot], and
 * one block reduces the partials (msc_cu_finish). Slots are sums, or maxima where bit slot of maxmask is set
 * (a minimum is the maximum of the negated value). The order is fixed, so the same state gives the same bits.
 */
#ifndef MSC_CUDA_REDUCE_CUH
#define MSC_CUDA_REDUCE_CUH

#include "cuda/cell.cuh"

#define MSC_CU_RED_SLOTS 9 /* the record's reduction (reduce.cu) sums 9 values */

template <int NV> MSC_DEV void cu_block_reduce(double (&val)[NV], unsigned maxmask, double *partial) {
  __shared__ double red[NV][MSC_CU_RED_THREADS];
  for (int i = 0; i < NV; i++) red[i][threadIdx.x] = val[i];
  __syncthreads();
  for (int half = MSC_CU_RED_THREADS / 2; half > 0; half /= 2) {
    if ((int)threadIdx.x < half)
      for (int i = 0; i < NV; i++) {
        const double o = red[i][threadIdx.x + half];
        red[i][threadIdx.x] = (maxmask >> i) & 1 ? fmax(red[i][threadIdx.x], o) : red[i][threadIdx.x] + o;
      }
    __syncthreads();
  }
  if ((int)threadIdx.x < NV) partial[blockIdx.x * MSC_CU_RED_SLOTS + threadIdx.x] = red[threadIdx.x][0];
}

MSC_DEV void cu_cell_xyz(const msc_cu_view &v, size_t c, int *x, int *y, int *z) {
  *x = (int)(c % (size_t)v.nx);
  *y = (int)((c / (size_t)v.nx) % (size_t)v.ny);
  *z = (int)(c / ((size_t)v.nx * (size_t)v.ny));
}

/* reduces the partials of the last kernel into out[0..nv) on the host */
int msc_cu_finish(msc_cu *b, int nv, unsigned maxmask, double *out, msc_error *err);

#endif
