/* The fused pull-stream + collision kernels of the CPU backend (docs/model.md sections 2-5).
 * One step = (1) phi = sum of the h streamed into each cell, then wetting ghosts and halo;
 *            (2) per fluid cell: gradients of phi, hydrodynamic moments, forces, regularised (or BGK)
 *                collision of g, then collision of h, both written to the other buffer (A/B pull scheme).
 * Kernels are specialised on the velocity sets through always-inline functions with literal Q. */
#include <math.h>
#include <omp.h>
#include <string.h>

#include "lbm/cpu_state.h"
#include "lbm/kernel_params.h"
#include "lbm/lattice.h"
#include "lbm/step_bulk.h"

#define MSC_INLINE static inline __attribute__((always_inline))

/* Pulls the Q populations arriving at fluid cell c (docs/model.md section 5): periodic wrap through the
 * neighbour tables, halfway bounce-back at wall faces (static) and at solid cells (moving-wall correction
 * 2 w_a e_a.u_w / cs2 for hydro populations). */
MSC_INLINE void pull_slow(const msc_lbm *b, const int Q, const bool hydro, const double *src, size_t c, int x,
                          int y, int z, double *f) {
  const size_t n = b->n;
  const int *nbx = b->nbr[0] + 3 * x, *nby = b->nbr[1] + 3 * y, *nbz = b->nbr[2] + 3 * z;
  for (int a = 0; a < Q; a++) {
    const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
    const int sx = nbx[1 - ex], sy = nby[1 - ey], sz = nbz[1 - ez];
    const int ao = MSC_OPP(Q, a);
    if (sx < 0 || sy < 0 || sz < 0) {
      f[a] = src[(size_t)ao * n + c];
      continue;
    }
    const size_t s = (size_t)sx + (size_t)b->nx * ((size_t)sy + (size_t)b->ny * (size_t)sz);
    if (b->kind && b->kind[s] == MSC_CELL_SOLID) {
      double v = src[(size_t)ao * n + c];
      if (hydro) {
        /* wall velocity at the link midpoint, x_c - e_a / 2 */
        const double xb[3] = {msc_lbm_pos(b, 0, x) - 0.5 * ex, msc_lbm_pos(b, 1, y) - 0.5 * ey,
                              msc_lbm_pos(b, 2, z) - 0.5 * ez}; /* mpi: whole-lattice coordinates */
        double uw[3];
        msc_lbm_wall_velocity(b, b->owner[s], xb, uw);
        v += 2.0 * MSC_W(Q, a) * (ex * uw[0] + ey * uw[1] + ez * uw[2]) / MSC_CS2(Q);
      }
      f[a] = v;
    } else {
      f[a] = src[(size_t)a * n + s];
    }
  }
}

MSC_INLINE void pull(const msc_lbm *b, const int Q, const bool hydro, const bool fast, const double *src,
                     size_t c, int x, int y, int z, double *f) {
  if (fast) {
    const size_t n = b->n;
    const ptrdiff_t sx = 1, sy = b->nx, sz = (ptrdiff_t)b->nx * b->ny;
    for (int a = 0; a < Q; a++) {
      const ptrdiff_t off = MSC_EX(Q, a, 0) * sx + MSC_EX(Q, a, 1) * sy + MSC_EX(Q, a, 2) * sz;
      f[a] = src[(size_t)a * n + (size_t)((ptrdiff_t)c - off)];
    }
  } else {
    pull_slow(b, Q, hydro, src, c, x, y, z, f);
  }
}

/* Isotropic gradient and Laplacian of phi on the hydro stencil (docs/model.md section 4). */
MSC_INLINE void grad_lap(const msc_lbm *b, const int Q, size_t pc, double grad[3], double *lap) {
  const double *phi = b->phi;
  const double p0 = phi[pc];
  double gx = 0, gy = 0, gz = 0, l = 0;
  for (int a = 1; a < Q; a++) {
    const ptrdiff_t off =
        MSC_EX(Q, a, 0) + MSC_EX(Q, a, 1) * (ptrdiff_t)b->spx + MSC_EX(Q, a, 2) * (ptrdiff_t)b->spy;
    const double pa = phi[(size_t)((ptrdiff_t)pc + off)];
    const double w = MSC_W(Q, a);
    gx += w * MSC_EX(Q, a, 0) * pa;
    gy += w * MSC_EX(Q, a, 1) * pa;
    gz += w * MSC_EX(Q, a, 2) * pa;
    l += w * (pa - p0);
  }
  grad[0] = 3.0 * gx;
  grad[1] = 3.0 * gy;
  grad[2] = 3.0 * gz;
  *lap = 6.0 * l;
}

/* Moments and forces of one cell (docs/model.md section 3). in: pulled g; out: p*, u, F, omega, m2 - m2eq(u).
 */
typedef struct cell_state {
  double pstar, rho, u[3], F[3], omega, pneq[6]; /* pneq: xx yy zz xy xz yz */
} cell_state;

MSC_INLINE void hydro_moments(const msc_kparams *k, const int Q, const bool two_phase, const double *g,
                              double phi, const double grad[3], double lap, cell_state *s) {
  double p = 0, j[3] = {0, 0, 0}, m2[6] = {0, 0, 0, 0, 0, 0};
  for (int a = 0; a < Q; a++) {
    const double ga = g[a];
    const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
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
  if (two_phase) {
    rho = k->rho_g + phi * k->drho;
    const double mu = 4.0 * k->beta * phi * (phi - 1.0) * (phi - 0.5) - k->kappa * lap;
    /* the dynamic viscosity is interpolated (docs/model.md 3.1): mu = rho nu enters the stress */
    const double pc = fmin(fmax(phi, 0.0), 1.0);
    const double mu_visc = k->harmonic ? 1.0 / ((1.0 - pc) * k->inv_mu_g + pc * k->inv_mu_l)
                                       : k->mu_g + pc * (k->mu_l - k->mu_g);
    nu = mu_visc / rho;
    /* F0 = F_s + F_b + F_ext (+ F_p unless the link force, added by cell_forces_moments, is on) */
    for (int d = 0; d < 3; d++) {
      F0[d] = mu * grad[d] + (rho - k->rho_ref) * k->grav[d] + k->fext[d];
      if (!k->link_force) {
        gr[d] = k->drho * grad[d];
        F0[d] -= p * cs2 * gr[d];
      }
    }
  } else {
    rho = k->rho_g;
    nu = k->nu_l;
    for (int d = 0; d < 3; d++) F0[d] = k->fext[d];
  }
  const double tau = nu / cs2 + 0.5;
  const double omega = 1.0 / tau;
  const double h2r = 0.5 / rho;
  double u[3] = {j[0] + F0[0] * h2r, j[1] + F0[1] * h2r, j[2] + F0[2] * h2r};
  double F[3] = {F0[0], F0[1], F0[2]};
  if (two_phase && !k->link_force) {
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

/* Adds a force to a cell state: F += Fl, u += Fl / (2 rho), Pi_neq = m2 - m2eq(u) follows u. */
MSC_INLINE void add_force(cell_state *s, const double Fl[3]) {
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

/* Regularised collision (docs/model.md section 3.2): second-order moments relax with omega, higher ones
 * with rate 1, forcing at second order. Or BGK with Guo forcing (section 3.3). */
MSC_INLINE void hydro_collide(const int Q, const bool mrt, const double *g, const cell_state *s,
                              double *out) {
  const double p = s->pstar, om = s->omega, ir = 1.0 / s->rho;
  const double *u = s->u, *F = s->F;
  const double m1[3] = {u[0] + 0.5 * F[0] * ir, u[1] + 0.5 * F[1] * ir, u[2] + 0.5 * F[2] * ir};
  if (mrt) {
    const double r = 1.0 - om, fo = (1.0 - 0.5 * om) * ir;
    /* A = m2* - p* cs2 I */
    const double A[6] = {u[0] * u[0] + r * s->pneq[0] + fo * 2.0 * u[0] * F[0],
                         u[1] * u[1] + r * s->pneq[1] + fo * 2.0 * u[1] * F[1],
                         u[2] * u[2] + r * s->pneq[2] + fo * 2.0 * u[2] * F[2],
                         u[0] * u[1] + r * s->pneq[3] + fo * (u[0] * F[1] + u[1] * F[0]),
                         u[0] * u[2] + r * s->pneq[4] + fo * (u[0] * F[2] + u[2] * F[0]),
                         u[1] * u[2] + r * s->pneq[5] + fo * (u[1] * F[2] + u[2] * F[1])};
    const double trA = A[0] + A[1] + A[2];
    for (int a = 0; a < Q; a++) {
      const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
      const double em = ex * m1[0] + ey * m1[1] + ez * m1[2];
      const double eAe = ex * ex * A[0] + ey * ey * A[1] + ez * ez * A[2] +
                         2.0 * (ex * ey * A[3] + ex * ez * A[4] + ey * ez * A[5]);
      out[a] = MSC_W(Q, a) * (p + 3.0 * em + 4.5 * eAe - 1.5 * trA);
    }
  } else {
    (void)m1;
    const double uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    const double uF = u[0] * F[0] + u[1] * F[1] + u[2] * F[2];
    const double fo = 1.0 - 0.5 * om;
    for (int a = 0; a < Q; a++) {
      const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
      const double eu = ex * u[0] + ey * u[1] + ez * u[2];
      const double eF = ex * F[0] + ey * F[1] + ez * F[2];
      const double w = MSC_W(Q, a);
      const double geq = w * (p + 3.0 * eu + 4.5 * eu * eu - 1.5 * uu);
      const double guo = w * (3.0 * eF + 9.0 * eu * eF - 3.0 * uF) * ir;
      out[a] = g[a] - om * (g[a] - geq) + fo * guo;
    }
  }
}

/* Density jumps of the links of a two-phase cell: dphi[a] = phi(x + e_a) - phi(x), 0 on links to solid
 * cells or beyond wall faces (they carry no density jump). Returns sum |dphi| (0 in a bulk phase). */
MSC_INLINE double link_dphi(const msc_lbm *b, const int Q, const bool fast, size_t pc, int x, int y, int z,
                            double *dphi) {
  const double *phi = b->phi;
  const double p0 = phi[pc];
  const int *nbx = b->nbr[0] + 3 * x, *nby = b->nbr[1] + 3 * y, *nbz = b->nbr[2] + 3 * z;
  double sum = 0;
  dphi[0] = 0;
  for (int a = 1; a < Q; a++) {
    const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
    if (!fast) {
      const int sx = nbx[1 + ex], sy = nby[1 + ey], sz = nbz[1 + ez];
      if (sx < 0 || sy < 0 || sz < 0 ||
          (b->kind && b->kind[(size_t)sx + (size_t)b->nx * ((size_t)sy + (size_t)b->ny * (size_t)sz)] ==
                          MSC_CELL_SOLID)) {
        dphi[a] = 0;
        continue;
      }
    }
    const ptrdiff_t off = ex + ey * (ptrdiff_t)b->spx + ez * (ptrdiff_t)b->spy;
    dphi[a] = phi[(size_t)((ptrdiff_t)pc + off)] - p0;
    sum += fabs(dphi[a]);
  }
  return sum;
}

/* Moments, forces and the density-weighting (link) force of one cell (docs/model.md section 3.1).
 * g carries momentum per unit mass, so the momentum N_a = e_a (g*_a(x) + g_abar(x)) that crosses the face
 * towards x + e_a (g*_a leaving, g_abar arriving) is per unit mass too. Booking it with the face density
 * (rho(x) + rho(x + e_a))/2 instead of rho(x) makes the momentum of the two fluids conservative link by link;
 * the difference is the force F_link = hd sum_a dphi_a e_a (g*_a(x) + g_abar(x)), hd = -drho/2, the
 * discretely conservative form of -p* cs2 grad rho + nu (grad u + grad u^T).grad rho. g*_a is the
 * post-collision population with the total force F0 + F_link; linearised in F_link about F0 (both collisions
 * give the same derivative): g*_a(F0 + d) = g*_a(F0) + (w_a/rho) [3 e_a.d + 9 (e_a.ut)(e_a.d) - 3 ut.d] +
 * O(d^2 / rho^2), ut = u(F0) + (1 - omega/2) F0 / (2 rho). So F_link solves the 3 x 3 linear system
 * (I - J) F_link = hd f0,  f0 = sum_a dphi_a e_a (g*_a(F0) + g_abar),
 * J_ij = (hd/rho) sum_a w_a dphi_a e_ai [3 e_aj + 9 (e_a.ut) e_aj - 3 ut_j].
 * The ut terms (the O(u F) dependence through the second-order forcing and u u) were left out before
 * 2026-12-12 11:40: the flux booked by the link force then differed from the flux streamed, a spurious
 * interface force of ~7 % of G h in the layered Poiseuille (scheme error 4.3 % at mu ratio 10; docs/model.md
 * 11). Only the O(F_link^2 / rho^2) term is left out. A bulk cell (all dphi = 0) has F_link = 0. */
MSC_INLINE void cell_forces_moments(const msc_lbm *b, const msc_kparams *k, const int Q, const bool mrt,
                                    const bool fast, const bool two_phase, const double *g, size_t pc, int x,
                                    int y, int z, double phi, const double grad[3], double lap,
                                    cell_state *s) {
  hydro_moments(k, Q, two_phase, g, phi, grad, lap, s);
  if (!two_phase || !k->link_force) return;
  double dphi[27];
  if (link_dphi(b, Q, fast, pc, x, y, z, dphi) < 1e-12) return;
  double gst[27];
  hydro_collide(Q, mrt, g, s, gst);
  const double fu = (1.0 - 0.5 * s->omega) * 0.5 / s->rho;
  const double ut[3] = {s->u[0] + fu * s->F[0], s->u[1] + fu * s->F[1], s->u[2] + fu * s->F[2]};
  /* f0; T_ij = sum w dphi e_i e_j (3 + 9 e.ut) (symmetric); v_i = sum w dphi e_i */
  double f[3] = {0, 0, 0}, T[6] = {0, 0, 0, 0, 0, 0}, v[3] = {0, 0, 0};
  for (int a = 1; a < Q; a++) {
    const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
    const double q = dphi[a] * (gst[a] + g[MSC_OPP(Q, a)]);
    f[0] += ex * q;
    f[1] += ey * q;
    f[2] += ez * q;
    const double wd = MSC_W(Q, a) * dphi[a];
    const double wt = wd * (3.0 + 9.0 * (ex * ut[0] + ey * ut[1] + ez * ut[2]));
    T[0] += wt * ex * ex;
    T[1] += wt * ey * ey;
    T[2] += wt * ez * ez;
    T[3] += wt * ex * ey;
    T[4] += wt * ex * ez;
    T[5] += wt * ey * ez;
    v[0] += wd * ex;
    v[1] += wd * ey;
    v[2] += wd * ez;
  }
  const double hd = -0.5 * k->drho, hr = hd / s->rho;
  /* A = I - J, J_ij = hr (T_ij - 3 v_i ut_j) (not symmetric) */
  const double A00 = 1 - hr * (T[0] - 3 * v[0] * ut[0]), A01 = -hr * (T[3] - 3 * v[0] * ut[1]),
               A02 = -hr * (T[4] - 3 * v[0] * ut[2]);
  const double A10 = -hr * (T[3] - 3 * v[1] * ut[0]), A11 = 1 - hr * (T[1] - 3 * v[1] * ut[1]),
               A12 = -hr * (T[5] - 3 * v[1] * ut[2]);
  const double A20 = -hr * (T[4] - 3 * v[2] * ut[0]), A21 = -hr * (T[5] - 3 * v[2] * ut[1]),
               A22 = 1 - hr * (T[2] - 3 * v[2] * ut[2]);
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
  add_force(s, Fl);
}

/* Conservative Allen-Cahn collision (docs/model.md section 2). */
MSC_INLINE void phase_collide(const msc_kparams *k, const int QP, const double *h, double phi,
                              const double grad[3], const double u[3], double *out) {
  const double gn = sqrt(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]) + 1e-12;
  const double lam = k->four_over_w * phi * (1.0 - phi) * k->tau_phase_m_half / gn;
  const double ics2 = 1.0 / MSC_CS2(QP);
  for (int a = 0; a < QP; a++) {
    const int ex = MSC_EX(QP, a, 0), ey = MSC_EX(QP, a, 1), ez = MSC_EX(QP, a, 2);
    const double w = MSC_W(QP, a);
    const double eu = ex * u[0] + ey * u[1] + ez * u[2];
    const double en = ex * grad[0] + ey * grad[1] + ez * grad[2];
    const double heq = w * (phi * (1.0 + eu * ics2) + lam * en);
    out[a] = h[a] - k->omega_phase * (h[a] - heq);
  }
}

MSC_INLINE void cell_update(const msc_lbm *b, const msc_kparams *k, const int Q, const int QP, const bool mrt,
                            const bool fast, size_t c, int x, int y, int z, const double *gs, double *gd,
                            const double *hs, double *hd) {
  double g[27], gout[27], grad[3] = {0, 0, 0}, lap = 0, phi = 0;
  const size_t n = b->n;
  const size_t pc = QP ? msc_lbm_pad(b, x, y, z) : 0;
  if (QP) {
    phi = b->phi[pc];
    grad_lap(b, Q, pc, grad, &lap);
  }
  pull(b, Q, true, fast, gs, c, x, y, z, g);
  cell_state s;
  cell_forces_moments(b, k, Q, mrt, fast, QP != 0, g, pc, x, y, z, phi, grad, lap, &s);
  hydro_collide(Q, mrt, g, &s, gout);
  for (int a = 0; a < Q; a++) gd[(size_t)a * n + c] = gout[a];
  if (QP) {
    double h[15], hout[15];
    pull(b, QP, false, fast, hs, c, x, y, z, h);
    phase_collide(k, QP, h, phi, grad, s.u, hout);
    for (int a = 0; a < QP; a++) hd[(size_t)a * n + c] = hout[a];
  }
}

MSC_INLINE void sweep(msc_lbm *b, const int Q, const int QP, const bool mrt, int z_lo, int z_hi) {
  msc_kparams k;
  msc_kparams_make(b, &k);
  const int nx = b->nx, ny = b->ny, nz = b->nz;
  const double *gs = b->g[b->cur], *hs = QP ? b->h[b->cur] : NULL;
  double *gd = b->g[1 - b->cur], *hd = QP ? b->h[1 - b->cur] : NULL;
  const uint8_t *kind = b->kind;
  msc_bulk bk; /* lbmperf: cells with no solid neighbour go through step_bulk.c (bit-identical) */
  const bool bulk = msc_lbm_bulk_prepare(b, &bk);
#pragma omp parallel if (b->n >= MSC_LBM_OMP_MIN_CELLS)
  {
#pragma omp for collapse(2) schedule(static) nowait
    for (int z = z_lo; z < z_hi; z++) {
      for (int y = 0; y < ny; y++) {
        const bool row_inner = y >= 1 && y <= ny - 2 && z >= 1 && z <= nz - 2;
        const size_t row = (size_t)nx * ((size_t)y + (size_t)ny * (size_t)z);
        if (bulk) {
          msc_lbm_bulk_row(&bk, y, z, gs, gd, hs, hd);
          if (!kind) continue; /* no solid map: the bulk path did the whole row */
        }
        for (int x = 0; x < nx; x++) {
          const size_t c = row + (size_t)x;
          if (kind && kind[c] == MSC_CELL_SOLID) continue;
          const bool fast = row_inner && x >= 1 && x <= nx - 2 && (!kind || kind[c] == MSC_CELL_FLUID);
          if (bulk && (!kind || kind[c] == MSC_CELL_FLUID)) continue;
          if (fast)
            cell_update(b, &k, Q, QP, mrt, true, c, x, y, z, gs, gd, hs, hd);
          else
            cell_update(b, &k, Q, QP, mrt, false, c, x, y, z, gs, gd, hs, hd);
        }
      }
    }
    if (bulk) msc_lbm_bulk_fence(&bk); /* this thread's streaming stores, before the closing barrier */
  }
}

MSC_INLINE void gather_phi(msc_lbm *b, const int QP, int z_lo, int z_hi) {
  const int nx = b->nx, ny = b->ny, nz = b->nz;
  const double *hs = b->h[b->cur];
  const uint8_t *kind = b->kind;
  msc_bulk bk; /* lbmperf: cells with no solid neighbour go through step_bulk.c (bit-identical) */
  const bool bulk = msc_lbm_bulk_prepare(b, &bk);
#pragma omp parallel for collapse(2) schedule(static) if (b->n >= MSC_LBM_OMP_MIN_CELLS)
  for (int z = z_lo; z < z_hi; z++) {
    for (int y = 0; y < ny; y++) {
      const bool row_inner = y >= 1 && y <= ny - 2 && z >= 1 && z <= nz - 2;
      const size_t row = (size_t)nx * ((size_t)y + (size_t)ny * (size_t)z);
      const size_t prow = msc_lbm_pad(b, 0, y, z);
      if (bulk) {
        msc_lbm_bulk_phi_row(&bk, y, z, hs, b->phi);
        if (!kind) continue; /* no solid map: the bulk path did the whole row */
      }
      for (int x = 0; x < nx; x++) {
        const size_t c = row + (size_t)x;
        if (kind && kind[c] == MSC_CELL_SOLID) continue;
        const bool fast = row_inner && x >= 1 && x <= nx - 2 && (!kind || kind[c] == MSC_CELL_FLUID);
        if (bulk && (!kind || kind[c] == MSC_CELL_FLUID)) continue;
        double h[15];
        if (fast)
          pull(b, QP, false, true, hs, c, x, y, z, h);
        else
          pull(b, QP, false, false, hs, c, x, y, z, h);
        double s = 0;
        for (int a = 0; a < QP; a++) s += h[a];
        b->phi[prow + (size_t)x] = s;
      }
    }
  }
}

/* mpi (issue 10): the gather and the sweep over planes [z_lo, z_hi) only, so that engine/mpi can update the
 * planes that need no neighbour's data while the exchange runs (docs/scale-out.md section 3) */
void msc_lbm_gather_phi_planes(msc_lbm *b, int z_lo, int z_hi) {
  if (!b->two_phase) return;
  if (b->qp == 7)
    gather_phi(b, 7, z_lo, z_hi);
  else
    gather_phi(b, 15, z_lo, z_hi);
}

void msc_lbm_phi_update(msc_lbm *b) {
  if (!b->two_phase) return;
  if (!b->phi_fresh) msc_lbm_gather_phi_planes(b, 0, b->nz);
  msc_lbm_fill_ghosts(b);
  b->phi_fresh = true;
}

/* writes the other buffer for planes [z_lo, z_hi); the caller flips cur when every plane is done */
void msc_lbm_sweep_planes(msc_lbm *b, int z_lo, int z_hi) {
  const bool mrt = b->lat.collision == MSC_COLLISION_MRT;
  const int q = b->q, qp = b->two_phase ? b->qp : 0;
#define MSC_SWEEP(Q, QP)                                                                                     \
  if (q == Q && qp == QP) {                                                                                  \
    if (mrt)                                                                                                 \
      sweep(b, Q, QP, true, z_lo, z_hi);                                                                     \
    else                                                                                                     \
      sweep(b, Q, QP, false, z_lo, z_hi);                                                                    \
  }
  MSC_SWEEP(19, 0)
  MSC_SWEEP(19, 7)
  MSC_SWEEP(19, 15)
  MSC_SWEEP(27, 0)
  MSC_SWEEP(27, 7)
  MSC_SWEEP(27, 15)
#undef MSC_SWEEP
}

/* phi of plane z, gathered by the bulk path, and its x and y halo (fused_step) */
static void fused_gather_plane(msc_lbm *b, const msc_bulk *bk, int z) {
  for (int y = 0; y < b->ny; y++) msc_lbm_bulk_phi_row(bk, y, z, b->h[b->cur], b->phi);
  msc_lbm_fill_halo_plane(b, z);
}

/* One two-phase step with the phi gather fused into the sweep (docs/model.md section 12), for a lattice with
 * no solid map (no wetting ghosts; the bulk path does every cell): each thread sweeps a slab of planes and
 * gathers plane z + 1 just before it sweeps plane z, so the h rows the gather reads are still in cache when
 * the sweep reads them (the separate gather read all of h from memory once more: 7 x 8 bytes per cell).
 * The sweep of plane z reads phi of planes z - 1 .. z + 1 with their halo; the slab ends are shared with the
 * neighbouring slabs and gathered before the barrier, the z halo planes (wrap or wall) after it. Every value
 * written is the one of msc_lbm_phi_update + msc_lbm_sweep_planes (same functions, the phi and halo of a
 * plane depend only on h, and the halo planes only on planes 0 and nz - 1), so the bits are the same. */
static void fused_step(msc_lbm *b, const msc_bulk *bk) {
  const int nz = b->nz;
  const double *gs = b->g[b->cur], *hs = b->h[b->cur];
  double *gd = b->g[1 - b->cur], *hd = b->h[1 - b->cur];
#pragma omp parallel if (b->n >= MSC_LBM_OMP_MIN_CELLS)
  {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
    const int z0 = (int)((long)nz * t / nt), z1 = (int)((long)nz * (t + 1) / nt);
    if (z0 < z1) fused_gather_plane(b, bk, z0);
    if (z1 - 1 > z0) fused_gather_plane(b, bk, z1 - 1);
#pragma omp barrier
    if (z0 == 0 && z1 > 0) msc_lbm_fill_halo_plane(b, -1);   /* from plane nz - 1 (wrap) or 0 (wall) */
    if (z1 == nz && z0 < nz) msc_lbm_fill_halo_plane(b, nz); /* from plane 0 (wrap) or nz - 1 (wall) */
    for (int z = z0; z < z1; z++) {
      if (z + 1 < z1 - 1) fused_gather_plane(b, bk, z + 1);
      for (int y = 0; y < b->ny; y++) msc_lbm_bulk_row(bk, y, z, gs, gd, hs, hd);
    }
    msc_lbm_bulk_fence(bk);
  }
}

void msc_lbm_step_once(msc_lbm *b) {
  msc_bulk bk;
  if (b->two_phase && !b->phi_fresh && !b->kind && !b->n_ghosts && msc_lbm_bulk_prepare(b, &bk)) {
    fused_step(b, &bk);
  } else {
    msc_lbm_phi_update(b);
    msc_lbm_sweep_planes(b, 0, b->nz);
  }
  b->cur = 1 - b->cur;
  b->phi_fresh = false;
  b->step++;
}

void msc_lbm_grad_phi(const msc_lbm *b, int x, int y, int z, double grad[3], double *lap) {
  const size_t pc = msc_lbm_pad(b, x, y, z);
  if (b->q == 27)
    grad_lap(b, 27, pc, grad, lap);
  else
    grad_lap(b, 19, pc, grad, lap);
}

/* Pre-collision moments of one cell, as the next step will see them (phi must be fresh). */
void msc_lbm_cell_macro(const msc_lbm *b, size_t c, int x, int y, int z, double *pstar, double u[3],
                        double pineq[6]) {
  msc_kparams k;
  msc_kparams_make(b, &k);
  double g[27], grad[3] = {0, 0, 0}, lap = 0, phi = 0;
  const bool mrt = b->lat.collision == MSC_COLLISION_MRT;
  const size_t pc = msc_lbm_pad(b, x, y, z);
  if (b->two_phase) {
    phi = b->phi[pc];
    msc_lbm_grad_phi(b, x, y, z, grad, &lap);
  }
  cell_state s;
  const double *gs = b->g[b->cur];
  if (b->q == 27) {
    pull_slow(b, 27, true, gs, c, x, y, z, g);
    if (mrt)
      cell_forces_moments(b, &k, 27, true, false, b->two_phase, g, pc, x, y, z, phi, grad, lap, &s);
    else
      cell_forces_moments(b, &k, 27, false, false, b->two_phase, g, pc, x, y, z, phi, grad, lap, &s);
  } else {
    pull_slow(b, 19, true, gs, c, x, y, z, g);
    if (mrt)
      cell_forces_moments(b, &k, 19, true, false, b->two_phase, g, pc, x, y, z, phi, grad, lap, &s);
    else
      cell_forces_moments(b, &k, 19, false, false, b->two_phase, g, pc, x, y, z, phi, grad, lap, &s);
  }
  *pstar = s.pstar;
  for (int d = 0; d < 3; d++) u[d] = s.u[d];
  if (pineq)
    for (int i = 0; i < 6; i++) pineq[i] = s.pneq[i];
}
