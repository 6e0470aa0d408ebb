/* Per-record reductions on the device (the CPU's cpu_reduce): liquid volume, fluid cells, kinetic energy,
 * max speed, phi range and a finiteness flag; then the sphere forces (forces.cu). Only the reduced values
 * cross to the host. */
#include <math.h>

#include "cuda/reduce.cuh"

__global__ void finish_kernel(const double *partial, int nv, unsigned maxmask, double *out) {
  __shared__ double red[MSC_CU_RED_SLOTS][MSC_CU_RED_THREADS];
  for (int i = 0; i < nv; i++) {
    /* each thread folds a fixed stride of partials in order, then the block tree */
    double acc = partial[threadIdx.x * MSC_CU_RED_SLOTS + i];
    for (int blk = threadIdx.x + MSC_CU_RED_THREADS; blk < MSC_CU_RED_BLOCKS; blk += MSC_CU_RED_THREADS) {
      const double o = partial[blk * MSC_CU_RED_SLOTS + i];
      acc = (maxmask >> i) & 1 ? fmax(acc, o) : acc + o;
    }
    red[i][threadIdx.x] = acc;
  }
  __syncthreads();
  for (int half = MSC_CU_RED_THREADS / 2; half > 0; half /= 2) {
    if ((int)threadIdx.x < half)
      for (int i = 0; i < nv; i++) {
        const double o = red[i][threadIdx.x + half];
        red[i][threadIdx.x] = (maxmask >> i) & 1 ? fmax(red[i][threadIdx.x], o) : red[i][threadIdx.x] + o;
      }
    __syncthreads();
  }
  if ((int)threadIdx.x < nv) out[threadIdx.x] = red[threadIdx.x][0];
}

int msc_cu_finish(msc_cu *b, int nv, unsigned maxmask, double *out, msc_error *err) {
  MSC_CU_LAUNCHED("partial reduction");
  double *dout = b->partial + MSC_CU_RED_BLOCKS * MSC_CU_RED_SLOTS;
  finish_kernel<<<1, MSC_CU_RED_THREADS, 0, b->stream>>>(b->partial, nv, maxmask, dout);
  MSC_CU_LAUNCHED("finish_reduction");
  MSC_CU(cudaMemcpyAsync(out, dout, (size_t)nv * sizeof *out, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  return 0;
}

/* slots: 0 volume, 1 cells, 2 kinetic energy, 3 max speed, 4 -min phi, 5 max phi, 6 non-finite flag,
 * 7 the liquid's kinetic energy (weighted by phi clamped to [0, 1]), 8 the fluid volume in the sample region
 */
#define RED_MAXMASK ((1u << 3) | (1u << 4) | (1u << 5) | (1u << 6))
#define RED_VALUES 9

/* the sample region of msc_reduction: the box [lo, hi) per axis in cells, a cell counting with its share
 * (msc_region_axis_weight in meniscus/backend.h, written out for the device) */
struct cu_region {
  double lo[3], hi[3];
};

MSC_DEV double cu_region_axis_weight(double lo, double hi, int i) {
  const double w = (hi < i + 1.0 ? hi : i + 1.0) - (lo > i ? lo : (double)i);
  return w > 0.0 ? w : 0.0;
}

template <int Q, bool TWO>
__global__ void __launch_bounds__(MSC_CU_RED_THREADS)
    reduce_kernel(msc_cu_view v, cu_region reg, double *partial) {
  double val[RED_VALUES] = {0, 0, 0, 0, -INFINITY, -INFINITY, 0, 0, 0};
  for (size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x; c < v.n;
       c += (size_t)gridDim.x * blockDim.x) {
    if (v.kind && v.kind[c] == MSC_CELL_SOLID) continue;
    int x, y, z;
    cu_cell_xyz(v, c, &x, &y, &z);
    cu_cell_state s;
    double phi, grad[3], lap;
    cu_cell_macro<Q, TWO>(v, c, x, y, z, &s, &phi, grad, &lap);
    const double ph = TWO ? phi : 1.0;
    const double u2 = s.u[0] * s.u[0] + s.u[1] * s.u[1] + s.u[2] * s.u[2];
    if (!isfinite(ph) || !isfinite(u2) || !isfinite(s.pstar)) val[6] = 1;
    const double rho = TWO ? v.k.rho_g + ph * v.k.drho : v.k.rho_g;
    val[0] += ph;
    val[1] += 1;
    val[2] += 0.5 * rho * u2;
    val[7] += 0.5 * rho * u2 * fmin(fmax(ph, 0.0), 1.0);
    val[3] = fmax(val[3], sqrt(u2));
    val[4] = fmax(val[4], -ph);
    val[5] = fmax(val[5], ph);
    val[8] += cu_region_axis_weight(reg.lo[0], reg.hi[0], x) *
              cu_region_axis_weight(reg.lo[1], reg.hi[1], y) * cu_region_axis_weight(reg.lo[2], reg.hi[2], z);
  }
  cu_block_reduce<RED_VALUES>(val, RED_MAXMASK, partial);
}

int msc_cu_reduce(msc_cu *b, msc_reduction *out, msc_error *err) {
  if (msc_cu_phi_update(b, err)) return -1;
  const msc_cu_view v = msc_cu_make_view(b);
  cu_region reg;
  for (int a = 0; a < 3; a++) reg.lo[a] = out->region_lo[a], reg.hi[a] = out->region_hi[a];
  if (b->q == 27) {
    if (b->two_phase)
      reduce_kernel<27, true><<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, reg, b->partial);
    else
      reduce_kernel<27, false><<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, reg, b->partial);
  } else {
    if (b->two_phase)
      reduce_kernel<19, true><<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, reg, b->partial);
    else
      reduce_kernel<19, false><<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, reg, b->partial);
  }
  double r[RED_VALUES];
  if (msc_cu_finish(b, RED_VALUES, RED_MAXMASK, r, err)) return -1;
  out->volume_liquid = b->two_phase ? r[0] : r[1];
  out->volume_fluid = r[1];
  out->volume_fluid_region = r[8];
  out->max_speed = fmax(r[3], 0.0);
  out->kinetic_energy = r[2];
  out->kinetic_energy_liquid = r[7];
  out->phi_min = -r[4];
  out->phi_max = r[5];
  out->finite = r[6] == 0 && isfinite(r[0]) && isfinite(r[2]);
  return msc_cu_sphere_forces(b, out, err);
}

/* sum of phi and count of the fluid cells, for the body-force reference (the volume operator's band sum is
 * masked: volume.cu) */
__global__ void __launch_bounds__(MSC_CU_RED_THREADS) sum_kernel(msc_cu_view v, double *partial) {
  double val[2] = {0, 0};
  for (size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x; c < v.n;
       c += (size_t)gridDim.x * blockDim.x) {
    if (v.kind && v.kind[c] == MSC_CELL_SOLID) continue;
    int x, y, z;
    cu_cell_xyz(v, c, &x, &y, &z);
    val[0] += v.phi[cu_pad(v, x, y, z)];
    val[1] += 1;
  }
  cu_block_reduce<2>(val, 0u, partial);
}

int msc_cu_sum_phi(msc_cu *b, double *sum, double *cells, msc_error *err) {
  const msc_cu_view v = msc_cu_make_view(b);
  sum_kernel<<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, b->partial);
  double r[2];
  if (msc_cu_finish(b, 2, 0u, r, err)) return -1;
  *sum = r[0];
  if (cells) *cells = r[1];
  return 0;
}
