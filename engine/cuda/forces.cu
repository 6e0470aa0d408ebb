/* Fluid force and torque on each sphere (docs/model.md section 7; the CPU's engine/lbm/forces.c): momentum
 * exchange on every boundary link plus the Korteweg capillary stress on the same links, with the pressure and
 * viscous parts by the same link quadrature. One block per sphere; each thread sums a strided share of the
 * sphere's links and the block reduces in a fixed tree order, so the result is deterministic. Only 18 doubles
 * per sphere cross to the host: force, pressure and viscous parts, torque, coupling force and torque (the
 * exchange part not extrapolated, backend.h). The reported force extrapolates every link term but the viscous
 * flux of the exchange to the wall point, as the CPU's does. */
#include "cuda/cell.cuh"
#include "cuda/forces.cuh"

#define FORCE_THREADS 128

typedef struct force_consts {
  double rho_g_lat, rho_l_lat, nu_g_lat, nu_l_lat, beta, kappa;
  int harmonic, two_phase;
} force_consts;

typedef struct link_terms {
  double total[3], exchange[3], pressure[3], viscous[3];
  double flux[3]; /* the viscous flux of the exchange (the CPU's forces.c): taken at the node */
} link_terms;

/* the link quantities of direction a evaluated with the state of fluid cell c (the CPU's terms_at) */
template <int Q, bool TWO>
MSC_DEV void terms_at(const msc_cu_view &v, const force_consts &fc, size_t c, const double e[3], double w,
                      int a, const double uw[3], link_terms *t) {
  const int x = (int)(c % (size_t)v.nx), y = (int)((c / (size_t)v.nx) % (size_t)v.ny),
            z = (int)(c / ((size_t)v.nx * (size_t)v.ny));
  cu_cell_state st;
  double phi, grad[3], lap;
  cu_cell_macro<Q, TWO>(v, c, x, y, z, &st, &phi, grad, &lap);
  const double cs2 = 1.0 / 3.0;
  const double rho = fc.rho_g_lat + phi * (fc.rho_l_lat - fc.rho_g_lat);
  const double wq = 2.0 * w / cs2;
  const double g_out = v.gs[(size_t)a * v.n + c];
  const double g_in = g_out - wq * (e[0] * uw[0] + e[1] * uw[1] + e[2] * uw[2]);
  const double p = st.pstar * rho * cs2;
  const double pc = fmin(fmax(phi, 0.0), 1.0);
  double nu = fc.nu_l_lat;
  if (TWO) {
    const double mu_l = fc.rho_l_lat * fc.nu_l_lat, mu_g = fc.rho_g_lat * fc.nu_g_lat;
    const double mu = fc.harmonic ? 1.0 / ((1 - pc) / mu_g + pc / mu_l) : mu_g + pc * (mu_l - mu_g);
    nu = mu / rho;
  }
  const double omega = 1.0 / (3.0 * nu + 0.5);
  const double sv = -rho * (1.0 - 0.5 * omega);
  const double *pn = st.pneq;
  const double sig[3][3] = {{sv * pn[0], sv * pn[3], sv * pn[4]},
                            {sv * pn[3], sv * pn[1], sv * pn[5]},
                            {sv * pn[4], sv * pn[5], sv * pn[2]}};
  const double g2 = grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2];
  const double psi = TWO ? fc.beta * phi * phi * (1 - phi) * (1 - phi) + 0.5 * fc.kappa * g2 : 0.0;
  const double ge = grad[0] * e[0] + grad[1] * e[1] + grad[2] * e[2];
  /* the viscous flux: slip e.(u - u_w), and the non-equilibrium second moment of the post-collision
   * populations themselves (the CPU's terms_at) */
  const double eu = e[0] * (st.u[0] - uw[0]) + e[1] * (st.u[1] - uw[1]) + e[2] * (st.u[2] - uw[2]);
  double p0 = 0, m1[3] = {0, 0, 0}, m2[6] = {0, 0, 0, 0, 0, 0}; /* m2: xx yy zz xy xz yz */
#pragma unroll
  for (int q = 0; q < Q; q++) {
    const double gq = v.gs[(size_t)q * v.n + c];
    const double ex = lat_e(Q, q, 0), ey = lat_e(Q, q, 1), ez = lat_e(Q, q, 2);
    p0 += gq;
    m1[0] += ex * gq, m1[1] += ey * gq, m1[2] += ez * gq;
    m2[0] += ex * ex * gq, m2[1] += ey * ey * gq, m2[2] += ez * ez * gq;
    m2[3] += ex * ey * gq, m2[4] += ex * ez * gq, m2[5] += ey * ez * gq;
  }
  const double an[6] = {m2[0] - p0 * cs2 - m1[0] * m1[0],
                        m2[1] - p0 * cs2 - m1[1] * m1[1],
                        m2[2] - p0 * cs2 - m1[2] * m1[2],
                        m2[3] - m1[0] * m1[1],
                        m2[4] - m1[0] * m1[2],
                        m2[5] - m1[1] * m1[2]};
  const double eAe = e[0] * e[0] * an[0] + e[1] * e[1] * an[1] + e[2] * e[2] * an[2] +
                     2.0 * (e[0] * e[1] * an[3] + e[0] * e[2] * an[4] + e[1] * e[2] * an[5]);
  const double qneq = eAe - cs2 * (an[0] + an[1] + an[2]);
  const double kf = rho * (wq * eu + w / (cs2 * cs2) * qneq);
  for (int d = 0; d < 3; d++) {
    const double me = rho * ((g_out + g_in) * e[d] - (g_out - g_in) * uw[d]);
    t->flux[d] = kf * e[d];
    const double cap = wq * (fc.kappa * grad[d] * ge - psi * e[d]);
    t->total[d] = me + cap;
    t->exchange[d] = me;
    t->pressure[d] = wq * p * e[d];
    t->viscous[d] = -wq * (sig[d][0] * e[0] + sig[d][1] * e[1] + sig[d][2] * e[2]);
  }
}

template <int Q, bool TWO>
__global__ void __launch_bounds__(FORCE_THREADS)
    sphere_force_kernel(msc_cu_view v, force_consts fc, const int64_t *start, const int32_t *lcell,
                        const int8_t *ldir, double *out) {
  const int s = blockIdx.x;
  const msc_solid_sphere *sp = &v.spheres[s];
  double acc[MSC_CU_SPHERE_OUT];
  for (int i = 0; i < MSC_CU_SPHERE_OUT; i++) acc[i] = 0;
  for (int64_t k = start[s] + threadIdx.x; k < start[s + 1]; k += FORCE_THREADS) {
    const size_t c = (size_t)lcell[k];
    const int a = ldir[k];
    const int x = (int)(c % (size_t)v.nx), y = (int)((c / (size_t)v.nx) % (size_t)v.ny),
              z = (int)(c / ((size_t)v.nx * (size_t)v.ny));
    double e[3] = {0, 0, 0}, w = 0;
    int ie[3] = {0, 0, 0};
#pragma unroll
    for (int q = 1; q < Q; q++)
      if (q == a) {
        ie[0] = lat_e(Q, q, 0), ie[1] = lat_e(Q, q, 1), ie[2] = lat_e(Q, q, 2);
        w = lat_w(Q, q);
      }
    for (int d = 0; d < 3; d++) e[d] = ie[d];
    const double xb[3] = {x + 0.5 + 0.5 * e[0], y + 0.5 + 0.5 * e[1], z + 0.5 + 0.5 * e[2]};
    double uw[3];
    cu_wall_velocity(v, s, xb, uw);
    link_terms t0, t1, lt;
    terms_at<Q, TWO>(v, fc, c, e, w, a, uw, &t0);
    lt = t0;
    /* the coupling force: the exchange part at the fluid node, not extrapolated (the CPU's lc) */
    double lc[3] = {t0.total[0], t0.total[1], t0.total[2]};
    /* linear extrapolation to the wall point along the link: 3/2 L(x_f) - 1/2 L(x_f - e_a) */
    const int bx = cu_wrap(v, 0, x - ie[0]), by = cu_wrap(v, 1, y - ie[1]), bz = cu_wrap(v, 2, z - ie[2]);
    if (bx >= 0 && by >= 0 && bz >= 0) {
      const size_t cb = (size_t)bx + (size_t)v.nx * ((size_t)by + (size_t)v.ny * (size_t)bz);
      if (v.kind[cb] != MSC_CELL_SOLID) {
        terms_at<Q, TWO>(v, fc, cb, e, w, a, uw, &t1);
        for (int d = 0; d < 3; d++) {
          lt.pressure[d] = 1.5 * t0.pressure[d] - 0.5 * t1.pressure[d];
          lt.viscous[d] = 1.5 * t0.viscous[d] - 0.5 * t1.viscous[d];
          /* the capillary stress extrapolated; the exchange at the fluid node (the coupling force) */
          const double cap0 = t0.total[d] - t0.exchange[d], cap1 = t1.total[d] - t1.exchange[d];
          lc[d] = t0.exchange[d] + 1.5 * cap0 - 0.5 * cap1;
          /* reported: every link term extrapolated except the viscous flux of the exchange, taken at the
           * node (the CPU's forces.c says why; docs/stability.md item 15) */
          lt.total[d] = 1.5 * t0.total[d] - 0.5 * t1.total[d] - 0.5 * (t0.flux[d] - t1.flux[d]);
        }
      }
    }
    for (int d = 0; d < 3; d++) {
      acc[d] += lt.total[d];
      acc[3 + d] += lt.pressure[d];
      acc[6 + d] += lt.viscous[d];
      acc[12 + d] += lc[d];
    }
    double r[3];
    for (int d = 0; d < 3; d++) r[d] = cu_min_image(v, d, xb[d] - sp->center[d]);
    acc[9] += r[1] * lt.total[2] - r[2] * lt.total[1];
    acc[10] += r[2] * lt.total[0] - r[0] * lt.total[2];
    acc[11] += r[0] * lt.total[1] - r[1] * lt.total[0];
    acc[15] += r[1] * lc[2] - r[2] * lc[1];
    acc[16] += r[2] * lc[0] - r[0] * lc[2];
    acc[17] += r[0] * lc[1] - r[1] * lc[0];
  }
  __shared__ double red[MSC_CU_SPHERE_OUT][FORCE_THREADS];
  for (int i = 0; i < MSC_CU_SPHERE_OUT; i++) red[i][threadIdx.x] = acc[i];
  __syncthreads();
  for (int half = FORCE_THREADS / 2; half > 0; half /= 2) {
    if ((int)threadIdx.x < half)
      for (int i = 0; i < MSC_CU_SPHERE_OUT; i++) red[i][threadIdx.x] += red[i][threadIdx.x + half];
    __syncthreads();
  }
  if (threadIdx.x < MSC_CU_SPHERE_OUT) out[MSC_CU_SPHERE_OUT * s + threadIdx.x] = red[threadIdx.x][0];
}

int msc_cu_sphere_forces(msc_cu *b, msc_reduction *out, msc_error *err) {
  const int ns = b->n_spheres;
  if (!ns || !out->force) return 0;
  const msc_cu_view v = msc_cu_make_view(b);
  const msc_lattice_params *l = &b->lat;
  const force_consts fc = {l->rho_gas_lat,
                           l->rho_liquid_lat,
                           l->nu_gas_lat,
                           l->nu_liquid_lat,
                           l->beta_lat,
                           l->kappa_lat,
                           l->viscosity_interpolation == MSC_VISC_HARMONIC,
                           b->two_phase};
  if (b->q == 27) {
    if (b->two_phase)
      sphere_force_kernel<27, true>
          <<<ns, FORCE_THREADS, 0, b->stream>>>(v, fc, b->link_start, b->link_cell, b->link_a, b->sphere_out);
    else
      sphere_force_kernel<27, false>
          <<<ns, FORCE_THREADS, 0, b->stream>>>(v, fc, b->link_start, b->link_cell, b->link_a, b->sphere_out);
  } else {
    if (b->two_phase)
      sphere_force_kernel<19, true>
          <<<ns, FORCE_THREADS, 0, b->stream>>>(v, fc, b->link_start, b->link_cell, b->link_a, b->sphere_out);
    else
      sphere_force_kernel<19, false>
          <<<ns, FORCE_THREADS, 0, b->stream>>>(v, fc, b->link_start, b->link_cell, b->link_a, b->sphere_out);
  }
  MSC_CU_LAUNCHED("sphere_forces");
  double *host = (double *)malloc((size_t)ns * MSC_CU_SPHERE_OUT * sizeof *host);
  if (!host) return msc_error_set(err, "", "out of host memory for %d sphere forces", ns);
  cudaError_t e = cudaMemcpyAsync(host, b->sphere_out, (size_t)ns * MSC_CU_SPHERE_OUT * sizeof *host,
                                  cudaMemcpyDeviceToHost, b->stream);
  if (e == cudaSuccess) e = cudaStreamSynchronize(b->stream);
  if (e != cudaSuccess) {
    free(host);
    return msc_cu_fail(err, e, "sphere forces", __FILE__, __LINE__);
  }
  for (int s = 0; s < ns; s++)
    for (int d = 0; d < 3; d++) {
      const double *h = host + MSC_CU_SPHERE_OUT * s;
      out->force[3 * s + d] = h[d];
      if (out->force_pressure) out->force_pressure[3 * s + d] = h[3 + d];
      if (out->force_viscous) out->force_viscous[3 * s + d] = h[6 + d];
      if (out->torque) out->torque[3 * s + d] = h[9 + d];
      if (out->force_coupling) out->force_coupling[3 * s + d] = h[12 + d];
      if (out->torque_coupling) out->torque_coupling[3 * s + d] = h[15 + d];
    }
  free(host);
  return 0;
}
