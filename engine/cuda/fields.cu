/* Field snapshots (the CPU's cpu_fetch_field): computed on the device into the idle population buffer (A/B)
 * or, in place, into a scratch of at most 64 MiB in chunks of cells, then copied to the host. Only snapshots
 * move fields across the bus. */
#include "cuda/pressure.cuh"
#include "cuda/reduce.cuh"

/* cells c0 .. c1 - 1 into out[c - c0] (velocity: out[3 (c - c0) + d]) */
template <int Q, bool TWO>
__global__ void field_kernel(msc_cu_view v, int which, size_t c0, size_t c1, double *out) {
  for (size_t c = c0 + (size_t)blockIdx.x * blockDim.x + threadIdx.x; c < c1;
       c += (size_t)gridDim.x * blockDim.x) {
    const size_t o = c - c0;
    int x, y, z;
    cu_cell_xyz(v, c, &x, &y, &z);
    const bool solid = v.kind && v.kind[c] == MSC_CELL_SOLID;
    if (which == MSC_FIELD_SOLID) {
      out[o] = solid ? 1.0 : 0.0;
    } else if (which == MSC_FIELD_PHI) {
      out[o] = v.phi[cu_pad(v, x, y, z)];
    } else {
      cu_cell_state s;
      s.pstar = 0;
      s.u[0] = s.u[1] = s.u[2] = 0;
      double phi = 0, grad[3], lap;
      if (!solid) cu_cell_macro<Q, TWO>(v, c, x, y, z, &s, &phi, grad, &lap);
      if (which == MSC_FIELD_PRESSURE) {
        out[o] = cu_pressure<TWO>(v, s.pstar, x, y, z);
      } else {
        for (int d = 0; d < 3; d++) out[3 * o + d] = s.u[d];
      }
    }
  }
}

int msc_cu_fetch_field(msc_cu *b, msc_field_bits which, double *host, msc_error *err) {
  if (which == MSC_FIELD_PHI && !b->two_phase)
    return msc_error_set(err, "", "fetch_field: no phase field (one fluid)");
  if (which != MSC_FIELD_PHI && which != MSC_FIELD_PRESSURE && which != MSC_FIELD_VELOCITY &&
      which != MSC_FIELD_SOLID)
    return msc_error_set(err, "", "fetch_field: unknown field %u", (unsigned)which);
  if (msc_cu_phi_update(b, err)) return -1;
  const size_t per = which == MSC_FIELD_VELOCITY ? 3 : 1; /* doubles per cell */
  size_t want = per * b->n * sizeof(double);
  const size_t cap = (size_t)64 << 20;
  if (b->inplace && want > cap) want = cap;
  void *buf;
  size_t bytes;
  if (msc_cu_scratch(b, want, &buf, &bytes, err)) return -1;
  double *out = (double *)buf;
  const size_t chunk = want / (per * sizeof(double));
  const msc_cu_view v = msc_cu_make_view(b);
  for (size_t c0 = 0; c0 < b->n; c0 += chunk) {
    const size_t c1 = c0 + chunk < b->n ? c0 + chunk : b->n;
    const size_t cells = c1 - c0;
    const unsigned nb = (unsigned)((cells + 255) / 256 < 65535 ? (cells + 255) / 256 : 65535);
    if (b->q == 27) {
      if (b->two_phase)
        field_kernel<27, true><<<nb, 256, 0, b->stream>>>(v, (int)which, c0, c1, out);
      else
        field_kernel<27, false><<<nb, 256, 0, b->stream>>>(v, (int)which, c0, c1, out);
    } else {
      if (b->two_phase)
        field_kernel<19, true><<<nb, 256, 0, b->stream>>>(v, (int)which, c0, c1, out);
      else
        field_kernel<19, false><<<nb, 256, 0, b->stream>>>(v, (int)which, c0, c1, out);
    }
    MSC_CU_LAUNCHED("fetch_field");
    MSC_CU(
        cudaMemcpyAsync(host + per * c0, out, per * cells * sizeof *host, cudaMemcpyDeviceToHost, b->stream));
    MSC_CU(cudaStreamSynchronize(b->stream)); /* the next chunk reuses the scratch */
  }
  return 0;
}
