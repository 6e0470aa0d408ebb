/* Condensation / evaporation operator on the device (docs/model.md section 8; the CPU's engine/lbm/volume.c
 * and lbm/subdomain.c): the interface profile is shifted by A cells along its normal, phi -> phi k / (1 - phi
 * + phi k), k = exp(4 A / W), on fluid cells, A estimated from the device-reduced band sum and refined over
 * passes until the total is the requested volume; w_a delta phi is added to each h_a. */
#include <math.h>

#include "cuda/reduce.cuh"

template <int QP>
__global__ void __launch_bounds__(MSC_CU_RED_THREADS)
    apply_kernel(msc_cu_view v, double k, double *h, double *partial) {
  double val[1] = {0};
  for (size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x; c < v.n;
       c += (size_t)gridDim.x * blockDim.x) {
    if (v.kind && v.kind[c] == MSC_CELL_SOLID) continue;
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
  for (int pass = 0; pass < MSC_VOLUME_PASSES; pass++) {
    const double left = dvolume - done;
    if (fabs(left) <= 1e-12 * fmax(fabs(dvolume), 1e-300)) break;
    double band;
    if (msc_cu_sum(b, MSC_CU_SUM_BAND, &band, NULL, err)) return -1;
    if (band <= 1e-14) break;
    const double A = msc_volume_pass_shift(shift, left / band);
    if (A == 0.0) break;
    const double k = exp(A * fw); /* a shift of A cells, |A| <= MSC_VOLUME_SHIFT_MAX (lbm/subdomain.c) */
    shift += A;
    if (b->qp == 7)
      apply_kernel<7>
          <<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, k, b->h[b->cur], b->partial);
    else
      apply_kernel<15>
          <<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, k, b->h[b->cur], b->partial);
    double added;
    if (msc_cu_finish(b, 1, 0u, &added, err)) return -1;
    done += added;
  }
  /* the mean density changed: keep the body-force reference consistent */
  double phisum, cells;
  if (msc_cu_sum(b, MSC_CU_SUM_PHI, &phisum, &cells, err)) return -1;
  if (cells > 0)
    b->rho_ref = b->lat.rho_gas_lat + phisum / cells * (b->lat.rho_liquid_lat - b->lat.rho_gas_lat);
  b->phi_fresh = false;
  if (applied) *applied = done;
  return 0;
}
