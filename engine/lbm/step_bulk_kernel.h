/* One instance of the bulk kernels of step_bulk.c, BK_V cells along x per block (GCC vector extensions).
 * Included once per instruction set (step_bulk.c: 1 lane; step_bulk_sse2/avx2/avx512.c), after
 * step_bulk_isa.h, with:
 *   BK_V       lanes (1, 2, 4, 8)
 *   BK_SUFFIX  name suffix of this instance
 *   BK_TARGET  function attributes (target ISA) or empty
 *   BK_SQRT(v) lane-wise correctly rounded square root of a vector
 *   BK_SHORT   (BK_V > 1) the 1-lane row-run function, for runs shorter than BK_V
 *   BK_STREAM(p, v)  (optional) streaming store of a vector
 *   BK_PREFETCH      (optional) software prefetch distance of the pulled rows, in doubles
 * BK_V = 1 defines msc_lbm_bulk_run_s1, BK_V > 1 msc_lbm_bulk_row_<BK_SUFFIX> (step_bulk_isa.h).
 *
 * Bit-identity with step.c (cell_update of a cell without solid neighbours, with or without the link force
 * of cell_forces_moments): every expression below is the expression of the reference with the same
 * association, written lane-wise. Three rewrites are exact in IEEE arithmetic:
 *  - c * v with a lattice constant c = +1 or -1 is v or -v (and s + (-v) is s - v);
 *  - c * v with c = 0 is 0.0 * v, computed once per cell (it carries v's sign, which can matter);
 *  - in a sum that starts from the literal +0 (moments, gradient), a term 0 * v (= +-0 for finite v) is
 *    skipped: such a sum is never -0 (x + y = -0 needs both -0 under round-to-nearest), and s + (+-0) = s
 *    for every other s.
 *  - in the collision's e.m1 and e.A.e (SUM3) the 0 * v terms are skipped as well: leaving a +-0 term out of
 *    a sum changes at most the sign of a zero result, +, - and * keep "equal up to the sign of a zero", and
 *    the first use, p + 3 e.m1, has p never -0 (a moment sum), so p + (+-0) = p and the difference is gone
 *    (finite values). Opposite directions share e.A.e and negate e.m1 (3 (-x) = -(3 x), p + (-y) = p - y).
 *  - 1/(2 rho) = 0.5 * (1/rho): scaling by 2 commutes with rounding while no result is subnormal.
 *  - link force (LINK): its sums f, T, v start from +0 (so the 0 * v terms go, as above) and
 *    (wt e_i) e_j = +-wt exactly; a lane under the 1e-12 threshold of step.c keeps its state through a
 *    bitwise select, so the solve computed for it as well changes no bit.
 * Nothing else is reordered or contracted (no FMA: the ISA targets do not enable it and ISO C mode keeps
 * -ffp-contract=off). */

#define BK_CAT2(a, b) a##b
#define BK_CAT(a, b) BK_CAT2(a, b)
#define BK_FN(name) BK_CAT(name, BK_SUFFIX)
#define VD BK_CAT(bk_vd, BK_SUFFIX)
#define VI BK_CAT(bk_vi, BK_SUFFIX)

typedef double VD __attribute__((vector_size(8 * BK_V), aligned(8), may_alias));
typedef long long VI __attribute__((vector_size(8 * BK_V)));

#define LD(p) (*(const VD *)(p))
#define ST(p, v) (*(VD *)(p) = (v))
/* the populations written by a block: streaming (non-temporal) stores when nt (aligned blocks; the next sweep
 * reads them from memory anyway, so they skip the write-allocate read) */
#ifdef BK_STREAM
#define STO(p, v)                                                                                            \
  do {                                                                                                       \
    if (nt)                                                                                                  \
      BK_STREAM(p, v);                                                                                       \
    else                                                                                                     \
      ST(p, v);                                                                                              \
  } while (0)
#else
#define STO(p, v) ((void)nt, ST(p, v))
#endif
/* all lanes = s, exactly (1.0 * s is s for every s, -0 included) */
#define VSET(s) (((VD){0} + 1.0) * (s))
/* c * v for a lattice constant c in {-1, 0, 1}; zv = 0.0 * v */
#define TERM(c, v, zv) ((c) == 0 ? (zv) : (c) > 0 ? (v) : -(v))
/* acc += c * v, acc a sum started at +0, c in {-1, 0, 1} (the 0 term skipped, see above) */
#define ACC(acc, c, v)                                                                                       \
  do {                                                                                                       \
    if ((c) > 0)                                                                                             \
      (acc) += (v);                                                                                          \
    else if ((c) < 0)                                                                                        \
      (acc) -= (v);                                                                                          \
  } while (0)

/* c0 v0 + c1 v1 + c2 v2 summed left to right with the c = 0 terms left out, c in {-1, 0, 1}, at least one
 * c != 0 (the collision's e.m1 and e.A.e; equal to the reference sum with its 0 * v terms up to the sign of
 * a zero, see the header comment) */
BK_TARGET static inline __attribute__((always_inline)) VD BK_FN(bk_sum3_)(int c0, VD v0, int c1, VD v1,
                                                                          int c2, VD v2) {
  VD s = c0 > 0 ? v0 : (VD)(-v0);
  bool have = c0 != 0;
  if (c1 != 0) {
    if (have)
      s = c1 > 0 ? (VD)(s + v1) : (VD)(s - v1);
    else
      s = c1 > 0 ? v1 : (VD)(-v1);
  }
  have = have || c1 != 0;
  if (c2 != 0) {
    if (have)
      s = c2 > 0 ? (VD)(s + v2) : (VD)(s - v2);
    else
      s = c2 > 0 ? v2 : (VD)(-v2);
  }
  return s;
}
#define SUM3 BK_FN(bk_sum3_)

/* hydro_collide of step.c (sections 3.2, 3.3) for the state p, u, F, pneq (m2 - m2eq(u)), omega, ir = 1/rho:
 * the post-collision populations into out[a] when out is not NULL (the link force's g*(F0)), else stored to
 * gd at cell c (streaming stores when nt) */
BK_TARGET static inline __attribute__((always_inline)) void
BK_FN(bk_collide_)(const int Q, const bool mrt, const VD *g, const VD p, const VD u[3], const VD F[3],
                   const VD pneq[6], const VD omega, const VD ir, VD *out, double *restrict gd, size_t n,
                   size_t c, const bool nt) {
#define BK_PUT(a_, v_)                                                                                       \
  do {                                                                                                       \
    if (out)                                                                                                 \
      out[a_] = (v_);                                                                                        \
    else                                                                                                     \
      STO(gd + (size_t)(a_)*n + c, (v_));                                                                    \
  } while (0)
  if (mrt) {
    const VD m1[3] = {u[0] + 0.5 * F[0] * ir, u[1] + 0.5 * F[1] * ir, u[2] + 0.5 * F[2] * ir};
    const VD r = 1.0 - omega, fo = (1.0 - 0.5 * omega) * ir;
    const VD A[6] = {u[0] * u[0] + r * pneq[0] + fo * 2.0 * u[0] * F[0],
                     u[1] * u[1] + r * pneq[1] + fo * 2.0 * u[1] * F[1],
                     u[2] * u[2] + r * pneq[2] + fo * 2.0 * u[2] * F[2],
                     u[0] * u[1] + r * pneq[3] + fo * (u[0] * F[1] + u[1] * F[0]),
                     u[0] * u[2] + r * pneq[4] + fo * (u[0] * F[2] + u[2] * F[0]),
                     u[1] * u[2] + r * pneq[5] + fo * (u[1] * F[2] + u[2] * F[1])};
    const VD trA = A[0] + A[1] + A[2];
    const VD T = 1.5 * trA;
    /* w_a (p + 3 e.m1 + 4.5 e.A.e - 1.5 trA) per pair (a, opp a): e.m1 changes sign, e.A.e does not, so
     * both come from one evaluation (exact: 3 (-x) = -(3 x), p + (-y) = p - y); the rest direction is
     * w_0 (p - 1.5 trA). See the header comment for why the skipped 0 * v terms cannot change a bit. */
#pragma GCC unroll 27
    for (int a = 0; a < Q; a++) {
      const int ao = MSC_OPP(Q, a);
      if (ao < a) continue; /* written with its partner */
      if (ao == a) {
        BK_PUT(a, MSC_W(Q, a) * (p - T));
        continue;
      }
      const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
      const VD em3 = 3.0 * SUM3(ex, m1[0], ey, m1[1], ez, m1[2]);
      VD eAe = SUM3(ex * ex, A[0], ey * ey, A[1], ez * ez, A[2]);
      if (ex * ey != 0 || ex * ez != 0 || ey * ez != 0)
        eAe = eAe + 2.0 * SUM3(ex * ey, A[3], ex * ez, A[4], ey * ez, A[5]);
      const VD X = 4.5 * eAe;
      BK_PUT(a, MSC_W(Q, a) * (((p + em3) + X) - T));
      BK_PUT(ao, MSC_W(Q, ao) * (((p - em3) + X) - T));
    }
  } else {
    const VD uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    const VD uF = u[0] * F[0] + u[1] * F[1] + u[2] * F[2];
    const VD fo = 1.0 - 0.5 * omega;
    const VD zu[3] = {0.0 * u[0], 0.0 * u[1], 0.0 * u[2]};
    const VD zF[3] = {0.0 * F[0], 0.0 * F[1], 0.0 * F[2]};
#pragma GCC unroll 27
    for (int a = 0; a < Q; a++) {
      const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
      const VD eu = TERM(ex, u[0], zu[0]) + TERM(ey, u[1], zu[1]) + TERM(ez, u[2], zu[2]);
      const VD eF = TERM(ex, F[0], zF[0]) + TERM(ey, F[1], zF[1]) + TERM(ez, F[2], zF[2]);
      const double w = MSC_W(Q, a);
      const VD geq = w * (p + 3.0 * eu + 4.5 * eu * eu - 1.5 * uu);
      const VD guo = w * (3.0 * eF + 9.0 * eu * eF - 3.0 * uF) * ir;
      BK_PUT(a, g[a] - omega * (g[a] - geq) + fo * guo);
    }
  }
#undef BK_PUT
}
#define COLLIDE BK_FN(bk_collide_)

/* Collides the BK_V cells c .. c + BK_V - 1 (padded index pc of the first): cell_update of step.c. The
 * population a streamed into the first cell is gp[a][x] (hp[a][x] for h), the next ones follow along x,
 * except at the row ends: fix & 1: lane 0 is x = 0, fix & 2: lane BK_V - 1 is x = nx - 1, whose
 * populations crossing the x boundary come from ends (wrap or bounce-back). The lane loaded before the fix
 * lies inside the array (msc_lbm_bulk_prepare checks the velocity-set order that guarantees it). */
BK_TARGET static inline __attribute__((always_inline)) void
BK_FN(bk_block_)(const msc_bulk *bk, const int Q, const int QP, const bool mrt, const double *const *gp,
                 const double *const *hp, const bk_ends *ends, int fix, size_t x, size_t c, size_t pc,
                 double *restrict gd, double *restrict hd, const bool nt, const bool LINK) {
  const msc_kparams *k = &bk->k;
  const size_t n = bk->n;
  const bool two = QP != 0;
  const double cs2 = 1.0 / 3.0;
  VD phi = {0}, grad[3] = {{0}, {0}, {0}}, lap = {0};
  VD dphi[27]; /* LINK: link_dphi of step.c, phi(x + e_a) - phi(x) */
#ifdef BK_PREFETCH
  /* software prefetch of the pulled g and h rows BK_PREFETCH doubles ahead (integer address arithmetic: the
   * address may lie past the end of the buffer, where a prefetch does nothing) */
  for (int a = 0; a < Q; a++) __builtin_prefetch((const void *)((uintptr_t)(gp[a] + x) + 8 * BK_PREFETCH));
  for (int a = 0; a < QP; a++) __builtin_prefetch((const void *)((uintptr_t)(hp[a] + x) + 8 * BK_PREFETCH));
#endif
  if (two) {
    /* grad_lap (docs/model.md section 4) */
    const double *ph = bk->phi + pc;
    phi = LD(ph);
    const VD p0 = phi;
    VD gx = {0}, gy = {0}, gz = {0}, l = {0};
#pragma GCC unroll 27
    for (int a = 1; a < Q; a++) {
      const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
      const VD pa = LD(ph + bk->poff[a]);
      if (LINK) dphi[a] = pa - p0;
      const double w = MSC_W(Q, a);
      ACC(gx, ex, w * pa);
      ACC(gy, ey, w * pa);
      ACC(gz, ez, w * pa);
      l += w * (pa - p0);
    }
    grad[0] = 3.0 * gx;
    grad[1] = 3.0 * gy;
    grad[2] = 3.0 * gz;
    lap = 6.0 * l;
  }
  /* pull (constant offsets) and hydro_moments (section 3.1) */
  VD g[27];
#pragma GCC unroll 27
  for (int a = 0; a < Q; a++) {
    g[a] = LD(gp[a] + x);
    if (MSC_EX(Q, a, 0) > 0 && (fix & 1)) g[a][0] = *ends->g0[a];
    if (MSC_EX(Q, a, 0) < 0 && (fix & 2)) g[a][BK_V - 1] = *ends->g1[a];
  }
  VD p = {0}, j[3] = {{0}, {0}, {0}}, m2[6] = {{0}, {0}, {0}, {0}, {0}, {0}};
#pragma GCC unroll 27
  for (int a = 0; a < Q; a++) {
    const VD ga = g[a];
    const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
    p += ga;
    ACC(j[0], ex, ga);
    ACC(j[1], ey, ga);
    ACC(j[2], ez, ga);
    ACC(m2[0], ex * ex, ga);
    ACC(m2[1], ey * ey, ga);
    ACC(m2[2], ez * ez, ga);
    ACC(m2[3], ex * ey, ga);
    ACC(m2[4], ex * ez, ga);
    ACC(m2[5], ey * ez, ga);
  }
  VD rho = {0}, nu = {0}, F0[3] = {{0}, {0}, {0}}, gr[3] = {{0}, {0}, {0}};
  if (two) {
    rho = k->rho_g + phi * k->drho;
    const VD mu = 4.0 * k->beta * phi * (phi - 1.0) * (phi - 0.5) - k->kappa * lap;
    /* fmin(fmax(phi, 0), 1); the sign of a zero here cannot reach the result (it is added to mu_g, 1/mu_g) */
    VD pcl = (VD)((VI)phi & (phi > 0.0));
    const VD one = VSET(1.0);
    const VI below = pcl < 1.0;
    pcl = (VD)(((VI)pcl & below) | ((VI)one & ~below));
    const VD mu_visc = k->harmonic ? 1.0 / ((1.0 - pcl) * k->inv_mu_g + pcl * k->inv_mu_l)
                                   : k->mu_g + pcl * (k->mu_l - k->mu_g);
    nu = mu_visc / rho;
    for (int d = 0; d < 3; d++) {
      F0[d] = mu * grad[d] + (rho - k->rho_ref) * k->grav[d] + k->fext[d];
      if (!LINK) { /* the link force replaces F_p + F_mu (docs/model.md 3.1) */
        gr[d] = k->drho * grad[d];
        F0[d] -= p * cs2 * gr[d];
      }
    }
  } else {
    for (int d = 0; d < 3; d++) F0[d] = VSET(k->fext[d]);
  }
  /* one fluid: tau, omega, 1/(2 rho), 1/rho are the same in every cell, computed once (msc_bulk.one) */
  const VD tau = two ? nu / cs2 + 0.5 : VSET(bk->one.tau);
  const VD omega = two ? 1.0 / tau : VSET(bk->one.omega);
  /* 1/(2 rho) as (1/rho)/2: scaling by 2 commutes with rounding, so 0.5 (1/rho) = 0.5/rho exactly (for
   * |rho| < 2^1021, where neither result is subnormal); one vector division less */
  const VD ir = two ? 1.0 / rho : VSET(bk->one.ir);
  const VD h2r = two ? 0.5 * ir : VSET(bk->one.h2r);
  VD u[3] = {j[0] + F0[0] * h2r, j[1] + F0[1] * h2r, j[2] + F0[2] * h2r};
  VD F[3] = {F0[0], F0[1], F0[2]};
  if (two && !LINK) {
    const VD pn[6] = {m2[0] - p * cs2 - u[0] * u[0], m2[1] - p * cs2 - u[1] * u[1],
                      m2[2] - p * cs2 - u[2] * u[2], m2[3] - u[0] * u[1],
                      m2[4] - u[0] * u[2],           m2[5] - u[1] * u[2]};
    const VD cc = -(tau - 0.5) / tau;
    const VD Fm[3] = {cc * (pn[0] * gr[0] + pn[3] * gr[1] + pn[4] * gr[2]),
                      cc * (pn[3] * gr[0] + pn[1] * gr[1] + pn[5] * gr[2]),
                      cc * (pn[4] * gr[0] + pn[5] * gr[1] + pn[2] * gr[2])};
    for (int d = 0; d < 3; d++) {
      F[d] += Fm[d];
      u[d] += Fm[d] * h2r;
    }
  }
  VD pneq[6] = {m2[0] - p * cs2 - u[0] * u[0], m2[1] - p * cs2 - u[1] * u[1], m2[2] - p * cs2 - u[2] * u[2],
                m2[3] - u[0] * u[1],           m2[4] - u[0] * u[2],           m2[5] - u[1] * u[2]};
  if (LINK) {
    /* the density-weighting link force, cell_forces_moments of step.c (docs/model.md 3.1), lane-wise with the
     * same operations. Links beyond a wall face carry no density jump (dphi = +0, as link_dphi); a cell with
     * no solid neighbour has no solid link. Lanes with sum |dphi| < 1e-12 keep the state unchanged (select,
     * so not even the sign of a zero moves) and the block skips the solve when every lane does. */
    const VI absm = (VI){0} + 0x7fffffffffffffffLL;
    VD sum = {0};
#pragma GCC unroll 27
    for (int a = 1; a < Q; a++) {
      const int ex = MSC_EX(Q, a, 0);
      if (ends->lwall >> a & 1u) dphi[a] = (VD){0};
      if (ex < 0 && (fix & 1) && ends->xwall0) dphi[a][0] = 0.0;
      if (ex > 0 && (fix & 2) && ends->xwall1) dphi[a][BK_V - 1] = 0.0;
      sum += (VD)((VI)dphi[a] & absm); /* fabs; adding the +0 of a wall link changes no bit */
    }
    const VI off = sum < 1e-12;
    bool any = false;
    for (int l = 0; l < BK_V; l++) any = any || !off[l];
    if (any) {
      VD gst[27];
      COLLIDE(Q, mrt, g, p, u, F, pneq, omega, ir, gst, gd, n, c, nt);
      const VD fu = (1.0 - 0.5 * omega) * 0.5 / rho;
      const VD ut[3] = {u[0] + fu * F[0], u[1] + fu * F[1], u[2] + fu * F[2]};
      const VD zt[3] = {0.0 * ut[0], 0.0 * ut[1], 0.0 * ut[2]};
      /* f0; T_ij = sum w dphi e_i e_j (3 + 9 e.ut); v_i = sum w dphi e_i (sums from +0: ACC exact) */
      VD f[3] = {{0}, {0}, {0}}, T[6] = {{0}, {0}, {0}, {0}, {0}, {0}}, v[3] = {{0}, {0}, {0}};
#pragma GCC unroll 27
      for (int a = 1; a < Q; a++) {
        const int ex = MSC_EX(Q, a, 0), ey = MSC_EX(Q, a, 1), ez = MSC_EX(Q, a, 2);
        const VD q = dphi[a] * (gst[a] + g[MSC_OPP(Q, a)]);
        ACC(f[0], ex, q);
        ACC(f[1], ey, q);
        ACC(f[2], ez, q);
        const VD wd = MSC_W(Q, a) * dphi[a];
        const VD wt =
            wd * (3.0 + 9.0 * (TERM(ex, ut[0], zt[0]) + TERM(ey, ut[1], zt[1]) + TERM(ez, ut[2], zt[2])));
        ACC(T[0], ex * ex, wt); /* wt e_i e_j = +-wt exactly for e_i e_j = +-1 */
        ACC(T[1], ey * ey, wt);
        ACC(T[2], ez * ez, wt);
        ACC(T[3], ex * ey, wt);
        ACC(T[4], ex * ez, wt);
        ACC(T[5], ey * ez, wt);
        ACC(v[0], ex, wd);
        ACC(v[1], ey, wd);
        ACC(v[2], ez, wd);
      }
      const double hd2 = -0.5 * k->drho;
      const VD hr = hd2 / rho;
      const VD A00 = 1.0 - hr * (T[0] - 3.0 * v[0] * ut[0]), A01 = -hr * (T[3] - 3.0 * v[0] * ut[1]),
               A02 = -hr * (T[4] - 3.0 * v[0] * ut[2]);
      const VD A10 = -hr * (T[3] - 3.0 * v[1] * ut[0]), A11 = 1.0 - hr * (T[1] - 3.0 * v[1] * ut[1]),
               A12 = -hr * (T[5] - 3.0 * v[1] * ut[2]);
      const VD A20 = -hr * (T[4] - 3.0 * v[2] * ut[0]), A21 = -hr * (T[5] - 3.0 * v[2] * ut[1]),
               A22 = 1.0 - hr * (T[2] - 3.0 * v[2] * ut[2]);
      const VD r0 = hd2 * f[0], r1 = hd2 * f[1], r2 = hd2 * f[2];
      const VD C00 = A11 * A22 - A12 * A21, C01 = A02 * A21 - A01 * A22, C02 = A01 * A12 - A02 * A11;
      const VD C10 = A12 * A20 - A10 * A22, C11 = A00 * A22 - A02 * A20, C12 = A02 * A10 - A00 * A12;
      const VD C20 = A10 * A21 - A11 * A20, C21 = A01 * A20 - A00 * A21, C22 = A00 * A11 - A01 * A10;
      const VD idet = 1.0 / (A00 * C00 + A01 * C10 + A02 * C20);
      const VD Fl[3] = {idet * (C00 * r0 + C01 * r1 + C02 * r2), idet * (C10 * r0 + C11 * r1 + C12 * r2),
                        idet * (C20 * r0 + C21 * r1 + C22 * r2)};
      /* add_force of step.c (its 0.5/rho is h2r, exactly) */
      const VD un[3] = {u[0] + Fl[0] * h2r, u[1] + Fl[1] * h2r, u[2] + Fl[2] * h2r};
      const VD pnn[6] = {pneq[0] + (u[0] * u[0] - un[0] * un[0]), pneq[1] + (u[1] * u[1] - un[1] * un[1]),
                         pneq[2] + (u[2] * u[2] - un[2] * un[2]), pneq[3] + (u[0] * u[1] - un[0] * un[1]),
                         pneq[4] + (u[0] * u[2] - un[0] * un[2]), pneq[5] + (u[1] * u[2] - un[1] * un[2])};
#define BK_SEL(old, new) ((VD)(((VI)(old)&off) | ((VI)(new) & ~off)))
      for (int i = 0; i < 6; i++) pneq[i] = BK_SEL(pneq[i], pnn[i]);
      for (int d = 0; d < 3; d++) {
        u[d] = BK_SEL(u[d], un[d]);
        F[d] = BK_SEL(F[d], F[d] + Fl[d]);
      }
#undef BK_SEL
    }
  }
  /* hydro_collide (sections 3.2, 3.3) */
  COLLIDE(Q, mrt, g, p, u, F, pneq, omega, ir, NULL, gd, n, c, nt);
  if (two) {
    /* pull of h and phase_collide (section 2) */
    VD h[15];
#pragma GCC unroll 15
    for (int a = 0; a < QP; a++) {
      h[a] = LD(hp[a] + x);
      if (MSC_EX(QP, a, 0) > 0 && (fix & 1)) h[a][0] = *ends->h0[a];
      if (MSC_EX(QP, a, 0) < 0 && (fix & 2)) h[a][BK_V - 1] = *ends->h1[a];
    }
    const VD gn = BK_SQRT(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]) + 1e-12;
    const VD lam = k->four_over_w * phi * (1.0 - phi) * k->tau_phase_m_half / gn;
    const double ics2 = 1.0 / MSC_CS2(QP);
    const VD zu[3] = {0.0 * u[0], 0.0 * u[1], 0.0 * u[2]};
    const VD zg[3] = {0.0 * grad[0], 0.0 * grad[1], 0.0 * grad[2]};
#pragma GCC unroll 15
    for (int a = 0; a < QP; a++) {
      const int ex = MSC_EX(QP, a, 0), ey = MSC_EX(QP, a, 1), ez = MSC_EX(QP, a, 2);
      const double w = MSC_W(QP, a);
      const VD eu = TERM(ex, u[0], zu[0]) + TERM(ey, u[1], zu[1]) + TERM(ez, u[2], zu[2]);
      const VD en = TERM(ex, grad[0], zg[0]) + TERM(ey, grad[1], zg[1]) + TERM(ez, grad[2], zg[2]);
      const VD heq = w * (phi * (1.0 + eu * ics2) + lam * en);
      STO(hd + (size_t)a * n + c, h[a] - k->omega_phase * (h[a] - heq));
    }
  }
}

/* phi of the BK_V cells from x (gather_phi of step.c): the sum of the streamed h; fix as for bk_block_ */
BK_TARGET static inline __attribute__((always_inline)) void BK_FN(bk_phi_block_)(const int QP,
                                                                                 const double *const *hp,
                                                                                 const bk_ends *ends, int fix,
                                                                                 size_t x, double *phi) {
  VD s = {0};
#pragma GCC unroll 15
  for (int a = 0; a < QP; a++) {
    VD h = LD(hp[a] + x);
    if (MSC_EX(QP, a, 0) > 0 && (fix & 1)) h[0] = *ends->h0[a];
    if (MSC_EX(QP, a, 0) < 0 && (fix & 2)) h[BK_V - 1] = *ends->h1[a];
    s += h;
  }
  ST(phi, s);
}

/* A run of len >= BK_V consecutive cells from x (cell c, padded pc): blocks of BK_V; the last block overlaps
 * the previous one when BK_V does not divide len (it recomputes a few cells from the same, unchanged source
 * populations, so it writes the same values). at0: the run starts at x = 0; at1: it ends at x = nx - 1.
 * phi != NULL: gather phi instead of colliding. */
#if BK_V == 1
#define BK_RUN msc_lbm_bulk_run_s1
#define BK_RUN_LINK /* external: the short runs of every instance (step_bulk_isa.h) */
#else
#define BK_RUN BK_FN(bk_run_)
#define BK_RUN_LINK static
#endif
BK_RUN_LINK BK_TARGET void BK_RUN(const msc_bulk *bk, const double *const *gp, const double *const *hp,
                                  const bk_ends *ends, bool at0, bool at1, size_t x, size_t c, size_t pc,
                                  int len, double *gd, double *hd, double *phi) {
  const size_t last = (size_t)(len - BK_V);
  /* fix bits of the block at i: the first block holds x = 0 in lane 0, the last one x = nx - 1 in lane V-1 */
#define BK_FIX(i) ((at0 && (i) == 0 ? 1 : 0) | (at1 && (i) == last ? 2 : 0))
  if (phi) {
#define BK_CASE(QP_)                                                                                         \
  if (bk->qp == QP_) {                                                                                       \
    for (size_t i = 0; i + BK_V <= (size_t)len; i += BK_V)                                                   \
      BK_FN(bk_phi_block_)(QP_, hp, ends, BK_FIX(i), x + i, phi + pc + i);                                   \
    if (len % BK_V) BK_FN(bk_phi_block_)(QP_, hp, ends, BK_FIX(last), x + last, phi + pc + last);            \
    return;                                                                                                  \
  }
    BK_CASE(7)
    BK_CASE(15)
#undef BK_CASE
    return;
  }
  /* streaming stores for the whole blocks when every population's block is aligned to the vector */
  const bool nt = BK_V > 1 && bk->stream && bk->n % BK_V == 0 && (uintptr_t)(gd + c) % (8 * BK_V) == 0 &&
                  (!hd || (uintptr_t)(hd + c) % (8 * BK_V) == 0);
#define BK_CASE(Q_, QP_, M_, L_)                                                                             \
  if (bk->q == Q_ && bk->qp == QP_ && bk->mrt == M_ && bk->k.link_force == L_) {                             \
    size_t i = 0;                                                                                            \
    for (; i + BK_V <= (size_t)len; i += BK_V)                                                               \
      BK_FN(bk_block_)(bk, Q_, QP_, M_, gp, hp, ends, BK_FIX(i), x + i, c + i, pc + i, gd, hd, nt, L_);      \
    if (i < (size_t)len) BK_FN(bk_block_)                                                                    \
    (bk, Q_, QP_, M_, gp, hp, ends, BK_FIX(last), x + last, c + last, pc + last, gd, hd, false, L_);         \
    return;                                                                                                  \
  }
  BK_CASE(19, 0, true, false)
  BK_CASE(19, 7, true, false)
  BK_CASE(19, 15, true, false)
  BK_CASE(27, 0, true, false)
  BK_CASE(27, 7, true, false)
  BK_CASE(27, 15, true, false)
  BK_CASE(19, 0, false, false)
  BK_CASE(19, 7, false, false)
  BK_CASE(19, 15, false, false)
  BK_CASE(27, 0, false, false)
  BK_CASE(27, 7, false, false)
  BK_CASE(27, 15, false, false)
  BK_CASE(19, 7, true, true)
  BK_CASE(19, 15, true, true)
  BK_CASE(27, 7, true, true)
  BK_CASE(27, 15, true, true)
  BK_CASE(19, 7, false, true)
  BK_CASE(19, 15, false, true)
  BK_CASE(27, 7, false, true)
  BK_CASE(27, 15, false, true)
#undef BK_CASE
#undef BK_FIX
}

#if BK_V > 1
/* Every cell of row (y, z) that has no solid among its neighbours (kind FLUID, or no solid map): the
 * populations streamed in come from a neighbour (periodic wrap) or bounce back at a wall face, never from a
 * solid, which is all pull_slow of step.c does for such cells. The source of each direction is one
 * contiguous row (or the cell's own opposite population at a wall face), except for the populations that
 * cross the x boundary into x = 0 and x = nx - 1 (bk_ends). Runs of such cells shorter than BK_V go through
 * the 1-lane instance. */
BK_TARGET void BK_CAT(msc_lbm_bulk_row_, BK_SUFFIX)(const msc_bulk *bk, int y, int z, const double *gs,
                                                    double *gd, const double *hs, double *hd, double *phi) {
  const int nx = bk->nx, q = phi ? 0 : bk->q, qp = bk->qp;
  const size_t n = bk->n;
  const size_t row = (size_t)nx * ((size_t)y + (size_t)bk->ny * (size_t)z);
  const size_t prow = 1 + bk->spx * (size_t)(y + 1) + bk->spy * (size_t)(z + 1); /* padded x = 0 */
  const int *nbx = bk->nbr[0], *nby = bk->nbr[1] + 3 * y, *nbz = bk->nbr[2] + 3 * z;
  const double *gp[27], *hp[15];
  bk_ends ends;
  /* Source rows: the populations streamed into (x, y, z) along e come from row (y - e_y, z - e_z), or, beyond
   * a wall face, from the cell's own opposite population (halfway bounce-back), the same sources as pull_slow
   * of step.c. srow: the cell index of x = 0 of row (y - e_y, z - e_z), -1 beyond a wall face, for the 9
   * (e_y, e_z); looking the neighbour tables up per direction instead took 21 % of the two-phase step's time
   * at 24^3 (one thread, perf). wall: bit 3 (1 + e_y) + 1 + e_z, the link towards (y + e_y, z + e_z) crosses
   * a wall face (the link force: no density jump there, link_dphi of step.c). */
  ptrdiff_t srow[3][3];
  unsigned wall = 0;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      const int sy = nby[2 - i], sz = nbz[2 - j];
      srow[i][j] = sy < 0 || sz < 0 ? -1 : (ptrdiff_t)nx * (sy + (ptrdiff_t)bk->ny * sz);
      if (nby[i] < 0 || nbz[j] < 0) wall |= 1u << (3 * i + j);
    }
  /* x - e_x of the row ends: x = -1 (into x = 0, e_x = +1) and x = nx (into x = nx - 1, e_x = -1) */
  const int sx0 = nbx[0], sx1 = nbx[3 * (nx - 1) + 2];
  ends.lwall = 0;
  ends.xwall0 = sx0 < 0; /* x = 0: the links with e_x = -1 */
  ends.xwall1 = sx1 < 0; /* x = nx - 1: the links with e_x = +1 */
#define BK_SOURCES(ptr, e0list, e1list, buf, ne, ev, oppv)                                                   \
  for (int a = 0; a < (ne); a++) {                                                                           \
    const int *e = (ev)[a];                                                                                  \
    const ptrdiff_t rs = srow[1 + e[1]][1 + e[2]];                                                           \
    const double *own = (buf) + (size_t)(oppv)[a] * n + row; /* bounce-back at a wall face */                \
    (ptr)[a] = rs < 0 ? own : (buf) + (size_t)a * n + (size_t)rs - e[0];                                     \
    (e0list)[a] = e[0] <= 0 ? NULL : rs < 0 || sx0 < 0 ? own : (buf) + (size_t)a * n + (size_t)(rs + sx0);   \
    (e1list)[a] = e[0] >= 0           ? NULL                                                                 \
                  : rs < 0 || sx1 < 0 ? own + (nx - 1)                                                       \
                                      : (buf) + (size_t)a * n + (size_t)(rs + sx1);                          \
  }
  BK_SOURCES(gp, ends.g0, ends.g1, gs, q, bk->e, bk->opp)
  BK_SOURCES(hp, ends.h0, ends.h1, hs, qp, bk->ep, bk->oppp)
#undef BK_SOURCES
  for (int a = 0; a < q; a++)
    if (wall >> (3 * (1 + bk->e[a][1]) + 1 + bk->e[a][2]) & 1u) ends.lwall |= 1u << a;
  int x = 0;
  while (x < nx) {
    if (bk->kind && bk->kind[row + (size_t)x] != MSC_CELL_FLUID) {
      x++;
      continue;
    }
    int e = x + 1;
    if (bk->kind)
      while (e < nx && bk->kind[row + (size_t)e] == MSC_CELL_FLUID) e++;
    else
      e = nx;
    const int len = e - x;
    if (len >= BK_V)
      BK_RUN(bk, gp, hp, &ends, x == 0, e == nx, (size_t)x, row + (size_t)x, prow + (size_t)x, len, gd, hd,
             phi);
    else
      BK_SHORT(bk, gp, hp, &ends, x == 0, e == nx, (size_t)x, row + (size_t)x, prow + (size_t)x, len, gd, hd,
               phi);
    x = e;
  }
}
#endif

#undef BK_RUN_LINK
#undef BK_RUN
#undef COLLIDE
#undef SUM3
#undef ACC
#undef TERM
#undef VSET
#undef STO
#undef ST
#undef LD
#undef VI
#undef VD
#undef BK_FN
#undef BK_CAT
#undef BK_CAT2
