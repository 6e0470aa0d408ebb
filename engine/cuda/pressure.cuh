/* The lattice pressure of a cell, p = p* rho(phi) / 3 from the pre-collision moments: one definition for the
 * PRESSURE field (fields.cu) and the clusters' pressure sums (clusters.cu), so the sums add exactly the
 * values a fetched field holds (the CPU's cpu_fetch_field expression by expression). */
#ifndef MSC_CUDA_PRESSURE_CUH
#define MSC_CUDA_PRESSURE_CUH

#include "cuda/cell.cuh"

template <bool TWO> MSC_DEV double cu_pressure(const msc_cu_view &v, double pstar, int x, int y, int z) {
  const double ph = TWO ? v.phi[cu_pad(v, x, y, z)] : 1.0;
  return pstar * (TWO ? v.k.rho_g + ph * v.k.drho : v.k.rho_g) / 3.0;
}

/* of a fluid cell */
template <int Q, bool TWO>
MSC_DEV double cu_cell_pressure(const msc_cu_view &v, size_t c, int x, int y, int z) {
  cu_cell_state s;
  s.pstar = 0;
  s.u[0] = s.u[1] = s.u[2] = 0;
  double phi = 0, grad[3], lap;
  cu_cell_macro<Q, TWO>(v, c, x, y, z, &s, &phi, grad, &lap);
  return cu_pressure<TWO>(v, s.pstar, x, y, z);
}

#endif
