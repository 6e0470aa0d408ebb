/* Per-cell device functions shared by the step, reduction, field and force kernels. Each one mirrors the
 * function of the same role in engine/lbm/step.c expression by expression (same operands, same order), and
 * the library is compiled with --fmad=false, so a cell rounds as on the CPU: the two backends then differ
 * only by the summation order of reductions and by libm's exp/log (1 ulp) in the wetting ghosts. */
#ifndef MSC_CUDA_CELL_CUH
#define MSC_CUDA_CELL_CUH

#include "cuda/lattice.cuh"
#include "cuda/state.cuh"

MSC_DEV size_t cu_pad(const msc_cu_view &v, int x, int y, int z) {
  return (size_t)(x + 1) + v.spx * (size_t)(y + 1) + v.spy * (size_t)(z + 1);
}

/* i + e along axis d: wrapped on periodic axes, -1 beyond a wall face (the CPU's neighbour tables) */
MSC_DEV int cu_wrap(const msc_cu_view &v, int d, int i) {
  const int nd = d == 0 ? v.nx : d == 1 ? v.ny : v.nz;
  if (i < 0) return v.periodic[d] ? i + nd : -1;
  if (i >= nd) return v.periodic[d] ? i - nd : -1;
  return i;
}

MSC_DEV double cu_min_image(const msc_cu_view &v, int d, double dx) {
  const int nd = d == 0 ? v.nx : d == 1 ? v.ny : v.nz;
  if (v.periodic[d]) dx -= nd * round(dx / nd);
  return dx;
}

MSC_DEV void cu_wall_velocity(const msc_cu_view &v, int owner, const double xb[3], double uw[3]) {
  uw[0] = uw[1] = uw[2] = 0.0;
  if (owner < 0) return;
  if (owner < v.ns) {
    const msc_solid_sphere *s = &v.spheres[owner];
    double r[3];
    for (int d = 0; d < 3; d++) r[d] = cu_min_image(v, d, xb[d] - s->center[d]);
    const double *w = s->angular_velocity;
    uw[0] = s->velocity[0] + w[1] * r[2] - w[2] * r[1];
    uw[1] = s->velocity[1] + w[2] * r[0] - w[0] * r[2];
    uw[2] = s->velocity[2] + w[0] * r[1] - w[1] * r[0];
  } else if (owner - v.ns < v.np) {
    const msc_solid_plane *p = &v.planes[owner - v.ns];
    for (int d = 0; d < 3; d++) uw[d] = p->velocity[d];
  }
}

/* How a cell pulls: FAST interior cell with no solid and no wall among its 26 neighbours (plain offsets);
 * WRAP periodic wrap and wall faces, solids looked up in the solid map (cells at the domain faces without
 * solids, and the per-record kernels); MASK the links to solid or wall cells read from the cell's link mask
 * (the sweep and gather with solids: one coalesced 4-byte load, then Q independent population loads, instead
 * of a solid-map load and a branch before each population load); MASK_IN the same for a warp whose cells all
 * lie one cell or more inside every face (in-place sweep only): neighbour indices by offsets, as FAST, no
 * wrap. */
enum { CU_PULL_FAST = 0, CU_PULL_WRAP = 1, CU_PULL_MASK = 2, CU_PULL_MASK_IN = 3 };

/* D3Q27 index of direction a of set Q: D3Q7 and D3Q19 are prefixes of D3Q27, D3Q15's corners are 19..26 */
MSC_DEV int lat_idx27(const int Q, int a) {
  return Q == 15 && a >= 7 ? a + 12 : a;
}

/* the moving-wall term 2 w_a e_a.u_w / cs2 of a bounce-back from solid cell s (docs/model.md section 5) */
template <int Q>
MSC_DEV double cu_moving_wall_term(const msc_cu_view &v, size_t s, int a, int x, int y, int z) {
  const int ex = lat_e(Q, a, 0), ey = lat_e(Q, a, 1), ez = lat_e(Q, a, 2);
  const double xb[3] = {x + 0.5 - 0.5 * ex, y + 0.5 - 0.5 * ey, z + 0.5 - 0.5 * ez};
  double uw[3];
  cu_wall_velocity(v, v.owner[s], xb, uw);
  return 2.0 * lat_w(Q, a) * (ex * uw[0] + ey * uw[1] + ez * uw[2]) / lat_cs2(Q);
}

/* Pulls the Q populations arriving at fluid cell c: periodic wrap, halfway bounce-back at wall faces and at
 * solid cells, with the moving-wall correction for hydro populations (the CPU's pull_slow). With fixed bodies
 * (v.moving == 0) the correction is exactly +0 and is skipped. */
template <int Q, bool HYDRO, int MODE>
MSC_DEV void cu_pull(const msc_cu_view &v, const double *__restrict__ src, size_t c, int x, int y, int z,
                     double *f) {
  const size_t n = v.n;
  if constexpr (MODE == CU_PULL_FAST) {
    const ptrdiff_t sy = v.nx, sz = (ptrdiff_t)v.nx * v.ny;
#pragma unroll
    for (int a = 0; a < Q; a++) {
      const ptrdiff_t off = lat_e(Q, a, 0) + lat_e(Q, a, 1) * sy + lat_e(Q, a, 2) * sz;
      f[a] = __ldg(&src[(size_t)a * n + (size_t)((ptrdiff_t)c - off)]);
    }
  } else if constexpr (MODE == CU_PULL_MASK) {
    const uint32_t m = v.mask[c];
    size_t idx[Q];
#pragma unroll
    for (int a = 0; a < Q; a++) {
      if ((m >> lat_idx27(Q, a)) & 1u) {
        idx[a] = (size_t)lat_opp(a) * n + c;
      } else {
        const int sx = cu_wrap(v, 0, x - lat_e(Q, a, 0)), sy = cu_wrap(v, 1, y - lat_e(Q, a, 1)),
                  sz = cu_wrap(v, 2, z - lat_e(Q, a, 2));
        idx[a] = (size_t)a * n + (size_t)sx + (size_t)v.nx * ((size_t)sy + (size_t)v.ny * (size_t)sz);
      }
    }
#pragma unroll
    for (int a = 0; a < Q; a++) f[a] = __ldg(&src[idx[a]]);
    if constexpr (HYDRO) {
      if (v.moving && m) {
#pragma unroll
        for (int a = 1; a < Q; a++) {
          if (!((m >> lat_idx27(Q, a)) & 1u)) continue;
          const int sx = cu_wrap(v, 0, x - lat_e(Q, a, 0)), sy = cu_wrap(v, 1, y - lat_e(Q, a, 1)),
                    sz = cu_wrap(v, 2, z - lat_e(Q, a, 2));
          if (sx < 0 || sy < 0 || sz < 0) continue; /* a wall face: static */
          const size_t s = (size_t)sx + (size_t)v.nx * ((size_t)sy + (size_t)v.ny * (size_t)sz);
          f[a] += cu_moving_wall_term<Q>(v, s, a, x, y, z);
        }
      }
    }
  } else {
#pragma unroll
    for (int a = 0; a < Q; a++) {
      const int ex = lat_e(Q, a, 0), ey = lat_e(Q, a, 1), ez = lat_e(Q, a, 2);
      const int sx = cu_wrap(v, 0, x - ex), sy = cu_wrap(v, 1, y - ey), sz = cu_wrap(v, 2, z - ez);
      const int ao = lat_opp(a);
      if (sx < 0 || sy < 0 || sz < 0) {
        f[a] = src[(size_t)ao * n + c];
        continue;
      }
      const size_t s = (size_t)sx + (size_t)v.nx * ((size_t)sy + (size_t)v.ny * (size_t)sz);
      if (v.kind && v.kind[s] == MSC_CELL_SOLID) {
        double val = src[(size_t)ao * n + c];
        if constexpr (HYDRO) {
          if (v.moving) val += cu_moving_wall_term<Q>(v, s, a, x, y, z);
        }
        f[a] = val;
      } else {
        f[a] = src[(size_t)a * n + s];
      }
    }
  }
}

/* Isotropic gradient and Laplacian of phi on the hydro stencil; the 18 (26) neighbours come through L1. */
template <int Q> MSC_DEV void cu_grad_lap(const msc_cu_view &v, size_t pc, double grad[3], double *lap) {
  const double *__restrict__ phi = v.phi;
  const double p0 = __ldg(&phi[pc]);
  double gx = 0, gy = 0, gz = 0, l = 0;
#pragma unroll
  for (int a = 1; a < Q; a++) {
    const ptrdiff_t off =
        lat_e(Q, a, 0) + lat_e(Q, a, 1) * (ptrdiff_t)v.spx + lat_e(Q, a, 2) * (ptrdiff_t)v.spy;
    const double pa = __ldg(&phi[(size_t)((ptrdiff_t)pc + off)]);
    const double w = lat_w(Q, a);
    gx += w * lat_e(Q, a, 0) * pa;
    gy += w * lat_e(Q, a, 1) * pa;
    gz += w * lat_e(Q, a, 2) * pa;
    l += w * (pa - p0);
  }
  grad[0] = 3.0 * gx;
  grad[1] = 3.0 * gy;
  grad[2] = 3.0 * gz;
  *lap = 6.0 * l;
}

typedef struct cu_cell_state {
  double pstar, rho, u[3], F[3], omega, pneq[6]; /* pneq: xx yy zz xy xz yz */
} cu_cell_state;

/* moments and forces of one cell (docs/model.md section 3): p*, u, F, omega, m2 - m2eq(u) */
template <int Q, bool TWO>
MSC_DEV void cu_hydro_moments(const msc_cu_kparams &k, const double *g, double phi, const double grad[3],
                              double lap, cu_cell_state *s) {
  double p = 0, j[3] = {0, 0, 0}, m2[6] = {0, 0, 0, 0, 0, 0};
#pragma unroll
  for (int a = 0; a < Q; a++) {
    const double ga = g[a];
    const int ex = lat_e(Q, a, 0), ey = lat_e(Q, a, 1), ez = lat_e(Q, a, 2);
    p += ga;
    j[0] += ex * ga;
    j[1] += ey * ga;
    j[2] += ez * ga;
    m2[0] += ex * ex * ga;
    m2[1] += ey * ey * ga;
    m2[2] += ez * ez * ga;
    m2[3] += ex * ey * ga;
    m2[4] += ex * ez * ga;
    m2[5] += ey * ez * ga;
  }
  const double cs2 = 1.0 / 3.0;
  double rho, F0[3], gr[3] = {0, 0, 0}, nu;
  if constexpr (TWO) {
    rho = k.rho_g + phi * k.drho;
    const double mu = 4.0 * k.beta * phi * (phi - 1.0) * (phi - 0.5) - k.kappa * lap;
    const double pc = fmin(fmax(phi, 0.0), 1.0);
    /* the dynamic viscosity is interpolated (docs/model.md 3.1): mu = rho nu enters the stress */
    const double mu_visc =
        k.harmonic ? 1.0 / ((1.0 - pc) * k.inv_mu_g + pc * k.inv_mu_l) : k.mu_g + pc * (k.mu_l - k.mu_g);
    nu = mu_visc / rho;
    /* F0 = F_s + F_b + F_ext (+ F_p unless the link force, added by cu_forces_moments, is on) */
    for (int d = 0; d < 3; d++) {
      F0[d] = mu * grad[d] + (rho - k.rho_ref) * k.grav[d] + k.fext[d];
      if (!k.link_force) {
        gr[d] = k.drho * grad[d];
        F0[d] -= p * cs2 * gr[d];
      }
    }
  } else {
    rho = k.rho_g;
    nu = k.nu_l;
    for (int d = 0; d < 3; d++) F0[d] = k.fext[d];
  }
  const double tau = nu / cs2 + 0.5;
  const double omega = 1.0 / tau;
  const double h2r = 0.5 / rho;
  double u[3] = {j[0] + F0[0] * h2r, j[1] + F0[1] * h2r, j[2] + F0[2] * h2r};
  double F[3] = {F0[0], F0[1], F0[2]};
  if (TWO && !k.link_force) {
    /* viscous correction F_mu = -((tau - 1/2)/tau) Pi_neq . grad rho, with u not yet including it */
    const double pn[6] = {m2[0] - p * cs2 - u[0] * u[0], m2[1] - p * cs2 - u[1] * u[1],
                          m2[2] - p * cs2 - u[2] * u[2], m2[3] - u[0] * u[1],
                          m2[4] - u[0] * u[2],           m2[5] - u[1] * u[2]};
    const double c = -(tau - 0.5) / tau;
    const double Fm[3] = {c * (pn[0] * gr[0] + pn[3] * gr[1] + pn[4] * gr[2]),
                          c * (pn[3] * gr[0] + pn[1] * gr[1] + pn[5] * gr[2]),
                          c * (pn[4] * gr[0] + pn[5] * gr[1] + pn[2] * gr[2])};
    for (int d = 0; d < 3; d++) {
      F[d] += Fm[d];
      u[d] += Fm[d] * h2r;
    }
  }
  s->pstar = p;
  s->rho = rho;
  s->omega = omega;
  for (int d = 0; d < 3; d++) {
    s->u[d] = u[d];
    s->F[d] = F[d];
  }
  s->pneq[0] = m2[0] - p * cs2 - u[0] * u[0];
  s->pneq[1] = m2[1] - p * cs2 - u[1] * u[1];
  s->pneq[2] = m2[2] - p * cs2 - u[2] * u[2];
  s->pneq[3] = m2[3] - u[0] * u[1];
  s->pneq[4] = m2[4] - u[0] * u[2];
  s->pneq[5] = m2[5] - u[1] * u[2];
}

/* Regularised collision (second moments at omega, higher ones at rate 1, forcing at second order) or BGK with
 * Guo forcing; the post-collision population of direction a is handed to store(a, value). */
template <int Q, class Store>
MSC_DEV void cu_hydro_collide(bool mrt, const double *g, const cu_cell_state &s, Store store) {
  const double p = s.pstar, om = s.omega, ir = 1.0 / s.rho;
  const double *u = s.u, *F = s.F;
  if (mrt) {
    const double m1[3] = {u[0] + 0.5 * F[0] * ir, u[1] + 0.5 * F[1] * ir, u[2] + 0.5 * F[2] * ir};
    const double r = 1.0 - om, fo = (1.0 - 0.5 * om) * ir;
    const double A[6] = {u[0] * u[0] + r * s.pneq[0] + fo * 2.0 * u[0] * F[0],
                         u[1] * u[1] + r * s.pneq[1] + fo * 2.0 * u[1] * F[1],
                         u[2] * u[2] + r * s.pneq[2] + fo * 2.0 * u[2] * F[2],
                         u[0] * u[1] + r * s.pneq[3] + fo * (u[0] * F[1] + u[1] * F[0]),
                         u[0] * u[2] + r * s.pneq[4] + fo * (u[0] * F[2] + u[2] * F[0]),
                         u[1] * u[2] + r * s.pneq[5] + fo * (u[1] * F[2] + u[2] * F[1])};
    const double trA = A[0] + A[1] + A[2];
#pragma unroll
    for (int a = 0; a < Q; a++) {
      const int ex = lat_e(Q, a, 0), ey = lat_e(Q, a, 1), ez = lat_e(Q, a, 2);
      const double em = ex * m1[0] + ey * m1[1] + ez * m1[2];
      const double eAe = ex * ex * A[0] + ey * ey * A[1] + ez * ez * A[2] +
                         2.0 * (ex * ey * A[3] + ex * ez * A[4] + ey * ez * A[5]);
      store(a, lat_w(Q, a) * (p + 3.0 * em + 4.5 * eAe - 1.5 * trA));
    }
  } else {
    const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    const double uF = u[0] * F[0] + u[1] * F[1] + u[2] * F[2];
    const double fo = 1.0 - 0.5 * om;
#pragma unroll
    for (int a = 0; a < Q; a++) {
      const int ex = lat_e(Q, a, 0), ey = lat_e(Q, a, 1), ez = lat_e(Q, a, 2);
      const double eu = ex * u[0] + ey * u[1] + ez * u[2];
      const double eF = ex * F[0] + ey * F[1] + ez * F[2];
      const double w = lat_w(Q, a);
      const double geq = w * (p + 3.0 * eu + 4.5 * eu * eu - 1.5 * uu);
      const double guo = w * (3.0 * eF + 9.0 * eu * eF - 3.0 * uF) * ir;
      store(a, g[a] - om * (g[a] - geq) + fo * guo);
    }
  }
}

/* Adds a force to a cell state: F += Fl, u += Fl / (2 rho), Pi_neq = m2 - m2eq(u) follows u (the CPU's
 * add_force). */
MSC_DEV void cu_add_force(cu_cell_state *s, const double Fl[3]) {
  const double h2r = 0.5 / s->rho;
  double u[3];
  for (int d = 0; d < 3; d++) u[d] = s->u[d] + Fl[d] * h2r;
  s->pneq[0] += s->u[0] * s->u[0] - u[0] * u[0];
  s->pneq[1] += s->u[1] * s->u[1] - u[1] * u[1];
  s->pneq[2] += s->u[2] * s->u[2] - u[2] * u[2];
  s->pneq[3] += s->u[0] * s->u[1] - u[0] * u[1];
  s->pneq[4] += s->u[0] * s->u[2] - u[0] * u[2];
  s->pneq[5] += s->u[1] * s->u[2] - u[1] * u[2];
  for (int d = 0; d < 3; d++) {
    s->u[d] = u[d];
    s->F[d] += Fl[d];
  }
}

/* Density jumps of the links of a two-phase cell, dphi[a] = phi(x + e_a) - phi(x), 0 on links to solid
 * cells or beyond wall faces (the CPU's link_dphi). Returns sum |dphi|. */
template <int Q, int MODE>
MSC_DEV double cu_link_dphi(const msc_cu_view &v, size_t pc, size_t c, int x, int y, int z, double *dphi) {
  const double *__restrict__ phi = v.phi;
  const double p0 = __ldg(&phi[pc]);
  uint32_t m = 0;
  if constexpr (MODE == CU_PULL_MASK || MODE == CU_PULL_MASK_IN) m = v.mask[c];
  double sum = 0;
  dphi[0] = 0;
#pragma unroll
  for (int a = 1; a < Q; a++) {
    const int ex = lat_e(Q, a, 0), ey = lat_e(Q, a, 1), ez = lat_e(Q, a, 2);
    if constexpr (MODE == CU_PULL_MASK || MODE == CU_PULL_MASK_IN) {
      /* x + e_a is x - e_opp(a) */
      if ((m >> lat_idx27(Q, lat_opp(a))) & 1u) {
        dphi[a] = 0;
        continue;
      }
    } else if constexpr (MODE == CU_PULL_WRAP) {
      const int sx = cu_wrap(v, 0, x + ex), sy = cu_wrap(v, 1, y + ey), sz = cu_wrap(v, 2, z + ez);
      if (sx < 0 || sy < 0 || sz < 0 ||
          (v.kind &&
           v.kind[(size_t)sx + (size_t)v.nx * ((size_t)sy + (size_t)v.ny * (size_t)sz)] == MSC_CELL_SOLID)) {
        dphi[a] = 0;
        continue;
      }
    }
    const ptrdiff_t off = ex + ey * (ptrdiff_t)v.spx + ez * (ptrdiff_t)v.spy;
    dphi[a] = __ldg(&phi[(size_t)((ptrdiff_t)pc + off)]) - p0;
    sum += fabs(dphi[a]);
  }
  return sum;
}

/* Moments, forces and (option) the density-weighting link force of one cell, docs/model.md section 3.1: the
 * CPU's cell_forces_moments, operation by operation. LINK = false compiles the link force out (the plan has
 * it off); with LINK = true it is applied when k.link_force is set. */
template <int Q, bool TWO, bool LINK, int MODE>
MSC_DEV void cu_forces_moments(const msc_cu_view &v, const double *g, size_t pc, size_t c, int x, int y,
                               int z, double phi, const double grad[3], double lap, cu_cell_state *s) {
  cu_hydro_moments<Q, TWO>(v.k, g, phi, grad, lap, s);
  if constexpr (TWO && LINK) {
    if (!v.k.link_force) return;
    double dphi[Q];
    if (cu_link_dphi<Q, MODE>(v, pc, c, x, y, z, dphi) < 1e-12) return;
    double gst[Q];
    cu_hydro_collide<Q>(v.mrt, g, *s, [&](int a, double val) { gst[a] = val; });
    const double fu = (1.0 - 0.5 * s->omega) * 0.5 / s->rho;
    const double ut[3] = {s->u[0] + fu * s->F[0], s->u[1] + fu * s->F[1], s->u[2] + fu * s->F[2]};
    /* f0; T_ij = sum w dphi e_i e_j (3 + 9 e.ut) (symmetric); v_i = sum w dphi e_i */
    double f[3] = {0, 0, 0}, T[6] = {0, 0, 0, 0, 0, 0}, vv[3] = {0, 0, 0};
#pragma unroll
    for (int a = 1; a < Q; a++) {
      const int ex = lat_e(Q, a, 0), ey = lat_e(Q, a, 1), ez = lat_e(Q, a, 2);
      const double q = dphi[a] * (gst[a] + g[lat_opp(a)]);
      f[0] += ex * q;
      f[1] += ey * q;
      f[2] += ez * q;
      const double wd = lat_w(Q, a) * dphi[a];
      const double wt = wd * (3.0 + 9.0 * (ex * ut[0] + ey * ut[1] + ez * ut[2]));
      T[0] += wt * ex * ex;
      T[1] += wt * ey * ey;
      T[2] += wt * ez * ez;
      T[3] += wt * ex * ey;
      T[4] += wt * ex * ez;
      T[5] += wt * ey * ez;
      vv[0] += wd * ex;
      vv[1] += wd * ey;
      vv[2] += wd * ez;
    }
    const double hd = -0.5 * v.k.drho, hr = hd / s->rho;
    /* A = I - J, J_ij = hr (T_ij - 3 v_i ut_j) (not symmetric) */
    const double A00 = 1 - hr * (T[0] - 3 * vv[0] * ut[0]), A01 = -hr * (T[3] - 3 * vv[0] * ut[1]),
                 A02 = -hr * (T[4] - 3 * vv[0] * ut[2]);
    const double A10 = -hr * (T[3] - 3 * vv[1] * ut[0]), A11 = 1 - hr * (T[1] - 3 * vv[1] * ut[1]),
                 A12 = -hr * (T[5] - 3 * vv[1] * ut[2]);
    const double A20 = -hr * (T[4] - 3 * vv[2] * ut[0]), A21 = -hr * (T[5] - 3 * vv[2] * ut[1]),
                 A22 = 1 - hr * (T[2] - 3 * vv[2] * ut[2]);
    const double r0 = hd * f[0], r1 = hd * f[1], r2 = hd * f[2];
    /* Cramer's rule: inverse = adjugate / det */
    const double C00 = A11 * A22 - A12 * A21, C01 = A02 * A21 - A01 * A22, C02 = A01 * A12 - A02 * A11;
    const double C10 = A12 * A20 - A10 * A22, C11 = A00 * A22 - A02 * A20, C12 = A02 * A10 - A00 * A12;
    const double C20 = A10 * A21 - A11 * A20, C21 = A01 * A20 - A00 * A21, C22 = A00 * A11 - A01 * A10;
    const double idet = 1.0 / (A00 * C00 + A01 * C10 + A02 * C20);
    double Fl[3];
    Fl[0] = idet * (C00 * r0 + C01 * r1 + C02 * r2);
    Fl[1] = idet * (C10 * r0 + C11 * r1 + C12 * r2);
    Fl[2] = idet * (C20 * r0 + C21 * r1 + C22 * r2);
    cu_add_force(s, Fl);
  } else {
    (void)pc, (void)c, (void)x, (void)y, (void)z;
  }
}

/* conservative Allen-Cahn collision (docs/model.md section 2) */
template <int QP, class Store>
MSC_DEV void cu_phase_collide(const msc_cu_kparams &k, const double *h, double phi, const double grad[3],
                              const double u[3], Store store) {
  const double gn = sqrt(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]) + 1e-12;
  const double lam = k.four_over_w * phi * (1.0 - phi) * k.tau_phase_m_half / gn;
  const double ics2 = 1.0 / lat_cs2(QP);
#pragma unroll
  for (int a = 0; a < QP; a++) {
    const int ex = lat_e(QP, a, 0), ey = lat_e(QP, a, 1), ez = lat_e(QP, a, 2);
    const double w = lat_w(QP, a);
    const double eu = ex * u[0] + ey * u[1] + ez * u[2];
    const double en = ex * grad[0] + ey * grad[1] + ez * grad[2];
    const double heq = w * (phi * (1.0 + eu * ics2) + lam * en);
    store(a, h[a] - k.omega_phase * (h[a] - heq));
  }
}

/* The pre-collision moments of a fluid cell as the next step sees them (phi fresh): msc_lbm_cell_macro. */
template <int Q, bool TWO>
MSC_DEV void cu_cell_macro(const msc_cu_view &v, size_t c, int x, int y, int z, cu_cell_state *s,
                           double *phi_out, double grad[3], double *lap) {
  double g[Q], phi = 0;
  grad[0] = grad[1] = grad[2] = 0;
  *lap = 0;
  const size_t pc = TWO ? cu_pad(v, x, y, z) : 0;
  if constexpr (TWO) {
    phi = v.phi[pc];
    cu_grad_lap<Q>(v, pc, grad, lap);
  }
  if (v.mask) {
    cu_pull<Q, true, CU_PULL_MASK>(v, v.gs, c, x, y, z, g);
    cu_forces_moments<Q, TWO, true, CU_PULL_MASK>(v, g, pc, c, x, y, z, phi, grad, *lap, s);
  } else {
    cu_pull<Q, true, CU_PULL_WRAP>(v, v.gs, c, x, y, z, g);
    cu_forces_moments<Q, TWO, true, CU_PULL_WRAP>(v, g, pc, c, x, y, z, phi, grad, *lap, s);
  }
  *phi_out = phi;
}

/* cell coordinates of a thread in a (ceil(nx/bx), ceil(ny/by), nz) grid of (bx, by) blocks */
MSC_DEV bool cu_cell_of_thread(const msc_cu_view &v, int *x, int *y, int *z, size_t *c) {
  *x = blockIdx.x * blockDim.x + threadIdx.x;
  *y = blockIdx.y * blockDim.y + threadIdx.y;
  *z = blockIdx.z;
  if (*x >= v.nx || *y >= v.ny) return false;
  *c = (size_t)*x + (size_t)v.nx * ((size_t)*y + (size_t)v.ny * (size_t)*z);
  return true;
}

/* the launch shape of per-cell kernels: rows of up to 128 cells along x (block_y = 1), or 32 x block_y
 * tiles (more reuse of the phi stencil in L1); always whole warps */
static inline dim3 msc_cu_cell_grid(const msc_cu *b, dim3 *block) {
  const int by = b->block_y > 1 ? b->block_y : 1;
  const int t = by > 1 ? 32 : b->nx >= 128 ? 128 : ((b->nx + 31) / 32) * 32;
  *block = dim3((unsigned)t, (unsigned)by, 1);
  return dim3((unsigned)((b->nx + t - 1) / t), (unsigned)((b->ny + by - 1) / by), (unsigned)b->nz);
}

#endif
