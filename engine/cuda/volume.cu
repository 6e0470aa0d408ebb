/* Condensation / evaporation operator on the device (docs/model.md section 8; the CPU's engine/lbm/volume.c
 * and lbm/subdomain.c): the interface profile is shifted by A cells along its normal, phi -> phi k / (1 - phi
 * + phi k), k = exp(4 A / W), on fluid cells, A estimated from the device-reduced band sum and refined over
 * passes until the total is the requested volume; w_a delta phi is added to each h_a. Only cells within 2 W
 * (Chebyshev) of an interface take part: the CPU's rules of lbm/volume_mask.c, so the same cells. */
#include <math.h>

#include "cuda/reduce.cuh"
#include "lbm/volume_mask.h"

/* interface flags (lbm/volume_mask.c): a fluid cell with a fluid face neighbour across phi = 1/2 */
__global__ void interface_kernel(msc_cu_view v, uint8_t *flags) {
  const size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x;
  if (c >= v.n) return;
  flags[c] = 0;
  if (v.kind && v.kind[c] == MSC_CELL_SOLID) return;
  int p[3];
  cu_cell_xyz(v, c, &p[0], &p[1], &p[2]);
  const int n[3] = {v.nx, v.ny, v.nz};
  const bool liquid = v.phi[cu_pad(v, p[0], p[1], p[2])] >= 0.5;
  for (int k = 0; k < 6; k++) {
    int m[3] = {p[0], p[1], p[2]};
    const int d = k >> 1;
    m[d] += (k & 1) ? -1 : 1;
    if (m[d] < 0 || m[d] >= n[d]) {
      if (!v.periodic[d]) continue;
      m[d] = (m[d] + n[d]) % n[d];
    }
    const size_t cm = (size_t)m[0] + (size_t)v.nx * ((size_t)m[1] + (size_t)v.ny * (size_t)m[2]);
    if (v.kind && v.kind[cm] == MSC_CELL_SOLID) continue;
    if ((v.phi[cu_pad(v, m[0], m[1], m[2])] >= 0.5) != liquid) {
      flags[c] = 1;
      return;
    }
  }
}

/* one pass of the Chebyshev dilation by r along axis d (wrapping when periodic, clipped otherwise) */
__global__ void dilate_kernel(msc_cu_view v, int d, int r, const uint8_t *in, uint8_t *out) {
  const size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x;
  if (c >= v.n) return;
  int p[3];
  cu_cell_xyz(v, c, &p[0], &p[1], &p[2]);
  const int len = d == 0 ? v.nx : d == 1 ? v.ny : v.nz;
  const size_t stride = d == 0 ? 1 : d == 1 ? (size_t)v.nx : (size_t)v.nx * v.ny;
  const size_t line = c - (size_t)p[d] * stride;
  uint8_t any = 0;
  if (v.periodic[d] && 2 * r + 1 >= len) {
    for (int i = 0; i < len && !any; i++) any = in[line + (size_t)i * stride];
  } else {
    for (int j = -r; j <= r && !any; j++) {
      int i = p[d] + j;
      if (i < 0 || i >= len) {
        if (!v.periodic[d]) continue;
        i = (i + len) % len;
      }
      any = in[line + (size_t)i * stride];
    }
  }
  out[c] = any != 0;
}

/* sum 4/W phi (1 - phi) over the masked fluid cells (reduce.cu's band sum, masked) */
__global__ void __launch_bounds__(MSC_CU_RED_THREADS)
    band_kernel(msc_cu_view v, double fw, const uint8_t *mask, double *partial) {
  double val[1] = {0};
  for (size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x; c < v.n;
       c += (size_t)gridDim.x * blockDim.x) {
    if ((v.kind && v.kind[c] == MSC_CELL_SOLID) || !mask[c]) continue;
    int x, y, z;
    cu_cell_xyz(v, c, &x, &y, &z);
    const double p = fmin(fmax(v.phi[cu_pad(v, x, y, z)], 0.0), 1.0);
    val[0] += fw * p * (1 - p);
  }
  cu_block_reduce<1>(val, 0u, partial);
}

template <int QP>
__global__ void __launch_bounds__(MSC_CU_RED_THREADS)
    apply_kernel(msc_cu_view v, double k, const uint8_t *mask, double *h, double *partial) {
  double val[1] = {0};
  for (size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x; c < v.n;
       c += (size_t)gridDim.x * blockDim.x) {
    if ((v.kind && v.kind[c] == MSC_CELL_SOLID) || !mask[c]) continue;
    int x, y, z;
    cu_cell_xyz(v, c, &x, &y, &z);
    double *ph = &v.phi[cu_pad(v, x, y, z)];
    const double p = fmin(fmax(*ph, 0.0), 1.0);
    const double target = p * k / (1.0 - p + p * k);
    const double d = target - *ph;
    if (d == 0.0) continue;
#pragma unroll
    for (int a = 0; a < QP; a++) h[(size_t)a * v.n + c] += lat_w(QP, a) * d;
    *ph = target;
    val[0] += d;
  }
  cu_block_reduce<1>(val, 0u, partial);
}

int msc_cu_change_volume(msc_cu *b, double dvolume, double *applied, msc_error *err) {
  if (!b->two_phase)
    return msc_error_set(err, "", "change_volume needs two fluids (the plan has no phase field)");
  if (!isfinite(dvolume)) return msc_error_set(err, "", "change_volume: volume %g is not finite", dvolume);
  if (msc_cu_phi_update(b, err)) return -1;
  const double fw = 4.0 / b->lat.width_lat;
  double done = 0, shift = 0;
  const msc_cu_view v = msc_cu_make_view(b);
  /* the mask (lbm/volume_mask.h) in two bytes a cell of scratch: flags, then x, y, z passes back and forth */
  void *scratch;
  size_t scratch_bytes;
  if (msc_cu_scratch(b, 2 * b->n, &scratch, &scratch_bytes, err)) return -1;
  uint8_t *buf0 = (uint8_t *)scratch, *buf1 = buf0 + b->n;
  const int r = msc_volume_mask_radius(b->lat.width_lat);
  const unsigned blocks = (unsigned)((b->n + 255) / 256);
  interface_kernel<<<blocks, 256, 0, b->stream>>>(v, buf0);
  MSC_CU_LAUNCHED("interface_kernel");
  dilate_kernel<<<blocks, 256, 0, b->stream>>>(v, 0, r, buf0, buf1);
  dilate_kernel<<<blocks, 256, 0, b->stream>>>(v, 1, r, buf1, buf0);
  dilate_kernel<<<blocks, 256, 0, b->stream>>>(v, 2, r, buf0, buf1);
  MSC_CU_LAUNCHED("dilate_kernel");
  const uint8_t *mask = buf1;
  for (int pass = 0; pass < MSC_VOLUME_PASSES; pass++) {
    const double left = dvolume - done;
    if (fabs(left) <= 1e-12 * fmax(fabs(dvolume), 1e-300)) break;
    band_kernel<<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, fw, mask, b->partial);
    double band;
    if (msc_cu_finish(b, 1, 0u, &band, err)) return -1;
    if (band <= 1e-14) break;
    const double A = msc_volume_pass_shift(shift, left / band);
    if (A == 0.0) break;
    const double k = exp(A * fw); /* a shift of A cells, |A| <= MSC_VOLUME_SHIFT_MAX (lbm/subdomain.c) */
    shift += A;
    if (b->qp == 7)
      apply_kernel<7>
          <<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, k, mask, b->h[b->cur], b->partial);
    else
      apply_kernel<15>
          <<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, k, mask, b->h[b->cur], b->partial);
    double added;
    if (msc_cu_finish(b, 1, 0u, &added, err)) return -1;
    done += added;
  }
  /* the mean density changed: keep the body-force reference consistent */
  double phisum, cells;
  if (msc_cu_sum_phi(b, &phisum, &cells, err)) return -1;
  if (cells > 0)
    b->rho_ref = b->lat.rho_gas_lat + phisum / cells * (b->lat.rho_liquid_lat - b->lat.rho_gas_lat);
  b->phi_fresh = false;
  if (applied) *applied = done;
  return 0;
}
