/* Fluid force and torque on each sphere (docs/model.md section 7): momentum exchange on every boundary link
 * (Galilean-invariant form for moving walls) plus the capillary (Korteweg) stress integrated on the same
 * links, F_cap = sum (2 w_a / cs2) T e_a, T = kappa grad(phi) grad(phi) - psi I. The pressure and viscous
 * parts are reported separately with the same link quadrature. The capillary stress and the pressure and
 * viscous parts are extrapolated from the fluid node x_f (and x_f - e_a) to the wall point x_f + e_a/2, which
 * removes the first-order error of evaluating them half a link away from the wall. The coupling force
 * (force_coupling, fed to the DEM) takes the momentum exchange at the fluid node: that is the momentum the
 * fluid loses, so fluid + grains conserve momentum. The reported force extrapolates every link term to the
 * wall point except the viscous flux of the exchange, K = N + Q, which it takes at the node:
 *   N = rho (2 w_a / cs2) e_a (e_a . (u - u_w))  (slip: the fluid's momentum relative to the wall),
 *   Q = rho (w_a / cs2^2) e_a (e_a e_a - cs2 I) : (m2 - p0 cs2 I - m1 m1)  (p0, m1, m2: the zeroth, first
 *       and second moments of the post-collision populations g* at the cell: their non-equilibrium second
 *       moment, about (1 - omega) Pi_neq).
 * Bounce-back hands the wall shear to the solid through these two (u(x_f) - u_w ~ du/dn dx/2; their shares
 * change with tau: at tau = 1, Q = 0 and N is all of it). Extrapolated to the wall point, where u = u_w, N
 * vanishes: with the whole exchange extrapolated, the reported drag of a sphere, fixed or moving, was half
 * the exchange (docs/stability.md item 15). The rest of the exchange (pressure, half-step body force,
 * second-order terms) is a field, extrapolated with the capillary stress it balances on a static bridge.
 * The formula is linear in u_w: a free grain's reported force does not jump when it starts to move. */
#include <math.h>
#include <string.h>

#include "lbm/cpu_state.h"
#include "lbm/lattice.h"

typedef struct link_terms {
  double total[3], pressure[3], viscous[3];
  double exchange[3]; /* the momentum-exchange part of total (the rest is capillary) */
  double flux[3];     /* the viscous flux K = N + Q of the exchange (top of file): taken at the node */
} link_terms;

/* The two link terms the coupling force is made of, as terms_at computes them (same operations, so the
 * coupling force is bit for bit the full path's): the momentum exchange me and me + the capillary stress. No
 * moments of the cell are needed, which is what makes the coupled step's per-step force cheap. */
static void exchange_at(const msc_lbm *b, const msc_velset *v, size_t c, int a, const double uw[3],
                        double me[3], double total[3]) {
  const int x = (int)(c % (size_t)b->nx), y = (int)((c / (size_t)b->nx) % (size_t)b->ny),
            z = (int)(c / ((size_t)b->nx * (size_t)b->ny));
  const double e[3] = {v->e[a][0], v->e[a][1], v->e[a][2]};
  double phi = 0, grad[3] = {0, 0, 0}, lap = 0;
  if (b->two_phase) {
    phi = b->phi[msc_lbm_pad(b, x, y, z)];
    msc_lbm_grad_phi(b, x, y, z, grad, &lap);
  }
  const double rho = msc_lbm_rho(b, phi);
  const double wq = 2.0 * v->w[a] / v->cs2;
  const double g_out = b->g[b->cur][(size_t)a * b->n + c];
  const double g_in = g_out - wq * (e[0] * uw[0] + e[1] * uw[1] + e[2] * uw[2]);
  const double beta = b->lat.beta_lat, kappa = b->lat.kappa_lat;
  const double g2 = grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2];
  const double psi = b->two_phase ? beta * phi * phi * (1 - phi) * (1 - phi) + 0.5 * kappa * g2 : 0.0;
  const double ge = grad[0] * e[0] + grad[1] * e[1] + grad[2] * e[2];
  for (int d = 0; d < 3; d++) {
    me[d] = rho * ((g_out + g_in) * e[d] - (g_out - g_in) * uw[d]);
    total[d] = me[d] + wq * (kappa * grad[d] * ge - psi * e[d]);
  }
}

/* the link quantities of direction a evaluated with the state of fluid cell c: the exchange and capillary
 * terms of exchange_at, and the pressure, viscous stress and viscous flux from the cell's moments */
static void terms_at(const msc_lbm *b, const msc_velset *v, size_t c, int a, const double uw[3],
                     link_terms *t) {
  exchange_at(b, v, c, a, uw, t->exchange, t->total);
  const int x = (int)(c % (size_t)b->nx), y = (int)((c / (size_t)b->nx) % (size_t)b->ny),
            z = (int)(c / ((size_t)b->nx * (size_t)b->ny));
  const double e[3] = {v->e[a][0], v->e[a][1], v->e[a][2]};
  double pstar, u[3], pineq[6];
  msc_lbm_cell_macro(b, c, x, y, z, &pstar, u, pineq);
  const double phi = b->two_phase ? b->phi[msc_lbm_pad(b, x, y, z)] : 0;
  const double rho = msc_lbm_rho(b, phi);
  const double wq = 2.0 * v->w[a] / v->cs2;
  /* pressure p = p* rho cs2 and viscous stress sigma = -rho (1 - omega/2) Pi_neq (docs/model.md 3.4) */
  const double p = pstar * rho * v->cs2;
  const double pc = fmin(fmax(phi, 0.0), 1.0);
  double nu = b->lat.nu_liquid_lat;
  if (b->two_phase) {
    const double mu_l = b->lat.rho_liquid_lat * b->lat.nu_liquid_lat,
                 mu_g = b->lat.rho_gas_lat * b->lat.nu_gas_lat;
    const double mu = b->lat.viscosity_interpolation == MSC_VISC_HARMONIC
                          ? 1.0 / ((1 - pc) / mu_g + pc / mu_l)
                          : mu_g + pc * (mu_l - mu_g);
    nu = mu / rho;
  }
  const double omega = 1.0 / (3.0 * nu + 0.5);
  const double sv = -rho * (1.0 - 0.5 * omega);
  const double sig[3][3] = {{sv * pineq[0], sv * pineq[3], sv * pineq[4]},
                            {sv * pineq[3], sv * pineq[1], sv * pineq[5]},
                            {sv * pineq[4], sv * pineq[5], sv * pineq[2]}};
  /* the viscous flux: slip e.(u - u_w), and the non-equilibrium second moment of the post-collision
   * populations the exchange is made of (from g* itself: the pulled state that gives Pi_neq is one step
   * later, which differs where the fluid accelerates) */
  const double eu = e[0] * (u[0] - uw[0]) + e[1] * (u[1] - uw[1]) + e[2] * (u[2] - uw[2]);
  double p0 = 0, m1[3] = {0, 0, 0}, m2[6] = {0, 0, 0, 0, 0, 0}; /* m2: xx yy zz xy xz yz */
  for (int q = 0; q < v->q; q++) {
    const double gq = b->g[b->cur][(size_t)q * b->n + c];
    const double ex = v->e[q][0], ey = v->e[q][1], ez = v->e[q][2];
    p0 += gq;
    m1[0] += ex * gq, m1[1] += ey * gq, m1[2] += ez * gq;
    m2[0] += ex * ex * gq, m2[1] += ey * ey * gq, m2[2] += ez * ez * gq;
    m2[3] += ex * ey * gq, m2[4] += ex * ez * gq, m2[5] += ey * ez * gq;
  }
  const double an[6] = {m2[0] - p0 * v->cs2 - m1[0] * m1[0],
                        m2[1] - p0 * v->cs2 - m1[1] * m1[1],
                        m2[2] - p0 * v->cs2 - m1[2] * m1[2],
                        m2[3] - m1[0] * m1[1],
                        m2[4] - m1[0] * m1[2],
                        m2[5] - m1[1] * m1[2]};
  const double eAe = e[0] * e[0] * an[0] + e[1] * e[1] * an[1] + e[2] * e[2] * an[2] +
                     2.0 * (e[0] * e[1] * an[3] + e[0] * e[2] * an[4] + e[1] * e[2] * an[5]);
  const double qneq = eAe - v->cs2 * (an[0] + an[1] + an[2]);
  const double kf = rho * (wq * eu + v->w[a] / (v->cs2 * v->cs2) * qneq);
  for (int d = 0; d < 3; d++) {
    t->flux[d] = kf * e[d];
    t->pressure[d] = wq * p * e[d];
    t->viscous[d] = -wq * (sig[d][0] * e[0] + sig[d][1] * e[1] + sig[d][2] * e[2]);
  }
}

/* Link k of sphere s: its wall point xb (whole-lattice coordinates, for mpi), the wall velocity there, and
 * the fluid cell behind the link's fluid node (x_f - e_a) when there is one (*back; false: none). */
static bool link_geometry(const msc_lbm *b, const msc_velset *v, int s, size_t k, double xb[3], double uw[3],
                          size_t *back) {
  const size_t c = b->links[k].cell;
  const int a = b->links[k].a;
  const int x = (int)(c % (size_t)b->nx), y = (int)((c / (size_t)b->nx) % (size_t)b->ny),
            z = (int)(c / ((size_t)b->nx * (size_t)b->ny));
  xb[0] = msc_lbm_pos(b, 0, x) + 0.5 * v->e[a][0];
  xb[1] = msc_lbm_pos(b, 1, y) + 0.5 * v->e[a][1];
  xb[2] = msc_lbm_pos(b, 2, z) + 0.5 * v->e[a][2];
  msc_lbm_wall_velocity(b, s, xb, uw);
  const int bx = b->nbr[0][3 * x + 1 - v->e[a][0]], by = b->nbr[1][3 * y + 1 - v->e[a][1]],
            bz = b->nbr[2][3 * z + 1 - v->e[a][2]];
  if (bx < 0 || by < 0 || bz < 0) return false;
  *back = msc_lbm_idx(b, bx, by, bz);
  return b->kind[*back] != MSC_CELL_SOLID;
}

/* M += (xb - centre) x f, the arm by the minimum image (mpi: the whole lattice's period) */
static void add_torque(const msc_lbm *b, const msc_solid_sphere *sp, const double xb[3], const double f[3],
                       double M[3]) {
  double r[3];
  for (int d = 0; d < 3; d++) r[d] = msc_lbm_min_image(b, d, xb[d] - sp->center[d]);
  M[0] += r[1] * f[2] - r[2] * f[1];
  M[1] += r[2] * f[0] - r[0] * f[2];
  M[2] += r[0] * f[1] - r[1] * f[0];
}

/* forces_only with coupling arrays (backend.h): the coupling force and torque alone */
static void sphere_coupling_forces(msc_lbm *b, msc_reduction *out) {
  msc_velset v;
  msc_velset_get(b->lat.lattice, &v);
  for (int s = 0; s < b->n_spheres; s++) {
    double Fc[3] = {0, 0, 0}, Mc[3] = {0, 0, 0};
    const msc_solid_sphere *sp = &b->spheres[s];
    for (size_t k = b->link_start[s]; k < b->link_start[s + 1]; k++) {
      const size_t c = b->links[k].cell;
      const int a = b->links[k].a;
      double xb[3], uw[3], me0[3], tot0[3], lc[3];
      size_t cb = 0;
      const bool back_fluid = link_geometry(b, &v, s, k, xb, uw, &cb);
      exchange_at(b, &v, c, a, uw, me0, tot0);
      if (back_fluid) {
        double me1[3], tot1[3];
        exchange_at(b, &v, cb, a, uw, me1, tot1);
        for (int d = 0; d < 3; d++) {
          const double cap0 = tot0[d] - me0[d], cap1 = tot1[d] - me1[d];
          lc[d] = me0[d] + 1.5 * cap0 - 0.5 * cap1;
        }
      } else {
        for (int d = 0; d < 3; d++) lc[d] = tot0[d];
      }
      for (int d = 0; d < 3; d++) Fc[d] += lc[d];
      add_torque(b, sp, xb, lc, Mc);
    }
    for (int d = 0; d < 3; d++) {
      out->force_coupling[3 * s + d] = Fc[d];
      if (out->torque_coupling) out->torque_coupling[3 * s + d] = Mc[d];
    }
  }
}

void msc_lbm_sphere_forces(msc_lbm *b, msc_reduction *out) {
  const int ns = b->n_spheres;
  if (ns && out->forces_only && out->force_coupling) {
    sphere_coupling_forces(b, out);
    return;
  }
  if (!ns || !out->force) return;
  msc_velset v;
  msc_velset_get(b->lat.lattice, &v);
  for (int s = 0; s < ns; s++) {
    double F[3] = {0, 0, 0}, Fp[3] = {0, 0, 0}, Fv[3] = {0, 0, 0}, M[3] = {0, 0, 0};
    double Fc[3] = {0, 0, 0}, Mc[3] = {0, 0, 0}; /* coupling: exchange at the fluid node (backend.h) */
    const msc_solid_sphere *sp = &b->spheres[s];
    for (size_t k = b->link_start[s]; k < b->link_start[s + 1]; k++) {
      const size_t c = b->links[k].cell;
      const int a = b->links[k].a;
      double xb[3], uw[3];
      size_t cb = 0;
      const bool back_fluid = link_geometry(b, &v, s, k, xb, uw, &cb);
      link_terms t0, t1;
      terms_at(b, &v, c, a, uw, &t0);
      /* linear extrapolation to the wall point along the link: 3/2 L(x_f) - 1/2 L(x_f - e_a) */
      link_terms lt = t0;
      double lc[3] = {t0.total[0], t0.total[1], t0.total[2]};
      if (back_fluid) {
        terms_at(b, &v, cb, a, uw, &t1);
        for (int d = 0; d < 3; d++) {
          lt.pressure[d] = 1.5 * t0.pressure[d] - 0.5 * t1.pressure[d];
          lt.viscous[d] = 1.5 * t0.viscous[d] - 0.5 * t1.viscous[d];
          /* the capillary stress extrapolated; the exchange at the fluid node (the coupling force) */
          const double cap0 = t0.total[d] - t0.exchange[d], cap1 = t1.total[d] - t1.exchange[d];
          lc[d] = t0.exchange[d] + 1.5 * cap0 - 0.5 * cap1;
          /* reported: every link term extrapolated to the wall point except the viscous flux of the
           * exchange, which is taken at the node (the comment at the top says why; stability.md item 15) */
          lt.total[d] = 1.5 * t0.total[d] - 0.5 * t1.total[d] - 0.5 * (t0.flux[d] - t1.flux[d]);
        }
      }
      for (int d = 0; d < 3; d++) {
        F[d] += lt.total[d];
        Fp[d] += lt.pressure[d];
        Fv[d] += lt.viscous[d];
        Fc[d] += lc[d];
      }
      add_torque(b, sp, xb, lt.total, M);
      add_torque(b, sp, xb, lc, Mc);
    }
    for (int d = 0; d < 3; d++) {
      out->force[3 * s + d] = F[d];
      if (out->force_pressure) out->force_pressure[3 * s + d] = Fp[d];
      if (out->force_viscous) out->force_viscous[3 * s + d] = Fv[d];
      if (out->torque) out->torque[3 * s + d] = M[d];
      if (out->force_coupling) out->force_coupling[3 * s + d] = Fc[d];
      if (out->torque_coupling) out->torque_coupling[3 * s + d] = Mc[d];
    }
  }
}
