/* The cluster pressure read behind the suction (engine/observe/fluid_observables.c, docs/observables.md
 * "Suction") is continuous in phi: each cell counts with its bulk weight w(phi) (msc_bulk_weight), 0 at
 * phi = 1/2, 1 from the bulk threshold on, instead of a 0/1 bulk predicate.
 *
 * 1. A thin slab (largest phi 0.87: no bulk cell, like the bodies of a triplet at 10-14 cells per radius) is
 *    shifted across one cell in steps of STEP. Between two shifts the weighted mean P = sum w p / sum w moves
 *    by at most
 *      B = max_i |dp_i| + L_w max_i |dphi_i| sum_i |p_i - P'| / sum_i w_i
 *    (P' - P = sum w' dp / sum w' + sum (w' - w)(p - P) / sum w', since sum w (p - P) = 0; |w' - w| <= L_w
 *    |dphi| with L_w = max dw/dphi = (k + 1) ((k - 1) / k)^(k - 1) / (MSC_BULK_LIQUID_PHI - 1/2); the sum
 * over the cells above phi = 1/2 at either shift, the others keep w = 0). Checked at every shift. The former
 * read (every phi > 1/2 cell at weight 1, the tier-2 rule) is replayed: its jumps, as cells enter or leave at
 * phi = 1/2, exceed that bound and do not shrink with the step; the new read's largest jump shrinks in
 * proportion to the step (Lipschitz: ratio at STEP / 10 against STEP within 0.15).
 * 2. A thick drop (radius 10 cells, W = 4, bulk cells clear of solids) and a thick slab read their bulk
 *    pressure within THICK_TOL times DP (the interface cells' weight pulls the read towards the interface's
 *    pressure); the former read (phi > 0.95 cells, itself 0.003 DP off) is printed next to it.
 * 3. A thin film along a wall whose one cell clear of the solid (the clearance) fades out: the mean moves
 *    continuously from the blend of rule STRICT to the near-solid mean of rule NEAR_SOLID
 *    (MSC_NEAR_SOLID_WEIGHT), no jump when the last clear cell's weight reaches zero (Lipschitz ratio).
 * The pressure profile across the interface is p = p_gas + dp phi + 4 bump phi (1 - phi): not linear in phi,
 * as the lattice pressure of a diffuse interface (docs/observables.md "Bridge verification"). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "observe/fluid_observables.h"

#define W_LAT 4.0 /* interface width (cells) */
#define P_GAS (1.0 / 3.0)
#define DP 0.01        /* liquid - gas pressure (lattice) */
#define BUMP 0.003     /* the interface's excess */
#define STEP 0.01      /* shift of the thin slab between two reads (cells) */
#define THICK_TOL 0.01 /* of DP: see thick_bodies */

static double profile(double d) {
  return 0.5 * (1.0 - tanh(2.0 * d / W_LAT));
}
static double pressure_of(double phi) {
  return P_GAS + DP * phi + 4.0 * BUMP * phi * (1.0 - phi);
}

/* L_w above */
static double weight_lipschitz(void) {
  const double k = MSC_BULK_WEIGHT_POWER;
  return (k + 1.0) * pow((k - 1.0) / k, k - 1.0) / (MSC_BULK_LIQUID_PHI - 0.5);
}

/* liquid clusters of the field and the pressure of cluster 0 (the only one here), with its rule */
static int read_cluster(const msc_cluster_grid *g, const double *phi, const double *p,
                        msc_cluster_pressure *out, int *count) {
  msc_error err;
  msc_clusters cl;
  if (msc_clusters_find(g, phi, true, &cl, &err)) return -1;
  *count = cl.count;
  int rc = cl.count >= 1 ? msc_fluid_cluster_pressures(g, phi, p, &cl, true, out, &err) : -1;
  msc_clusters_free(&cl);
  return rc;
}

/* the former read: the mean over the phi > threshold cells (threshold 1/2: tier 2; 0.95: tier 0 off solids)
 */
static double former_read(size_t n, const double *phi, const double *p, double threshold) {
  double s = 0.0, c = 0.0;
  for (size_t i = 0; i < n; i++)
    if (phi[i] > threshold) s += p[i], c += 1.0;
  return c > 0.0 ? s / c : NAN;
}

/* 1. the thin slab: x in [0, NX) walls, y and z periodic (2 x 2: every column alike) */
#define NX 24
static void slab(double centre, double half, double *phi, double *p, int ny) {
  for (int x = 0; x < NX; x++)
    for (int j = 0; j < ny; j++) {
      const double d = fabs(x + 0.5 - centre) - half;
      phi[(size_t)j * NX + x] = profile(d);
      p[(size_t)j * NX + x] = pressure_of(profile(d));
    }
}

static int thin_slab(void) {
  const int ny = 4; /* 2 x 2 in y, z */
  const size_t n = (size_t)NX * ny;
  double *phi[2], *p[2];
  for (int k = 0; k < 2; k++) phi[k] = malloc(n * sizeof(double)), p[k] = malloc(n * sizeof(double));
  REQUIRE(phi[0] && phi[1] && p[0] && p[1], "out of memory");
  msc_cluster_grid g;
  memset(&g, 0, sizeof g);
  g.n[0] = NX, g.n[1] = 2, g.n[2] = 2;
  g.periodic[1] = g.periodic[2] = true;
  const double half = 1.8, lw = weight_lipschitz();
  printf("thin slab: half thickness %.2f cells, W %.1f, largest phi %.3f, L_w %.3f\n", half, W_LAT,
         profile(-half), lw);
  double jump_new[2] = {0, 0}, jump_old[2] = {0, 0}, worst_margin = INFINITY;
  int violations = 0, old_over_bound = 0;
  for (int r = 0; r < 2; r++) {
    const double step = r == 0 ? STEP : STEP / 10.0;
    const int shifts = (int)lround(1.0 / step);
    msc_cluster_pressure prev = {0}, cur = {0};
    double prev_old = NAN;
    for (int s = 0; s <= shifts; s++) {
      const double c = NX / 2.0 + 0.13 + s * step;
      double *f = phi[s & 1], *q = p[s & 1];
      slab(c, half, f, q, ny);
      int count = 0;
      REQUIRE(!read_cluster(&g, f, q, &cur, &count) && count == 1, "one liquid cluster (got %d)", count);
      REQUIRE(cur.rule == MSC_BULK_STRICT && isfinite(cur.pressure), "rule %d", (int)cur.rule);
      const double old = former_read(n, f, q, 0.5);
      if (s > 0) {
        const double *f0 = phi[(s - 1) & 1], *q0 = p[(s - 1) & 1];
        double dp = 0, dphi = 0, spread = 0, wsum = 0;
        for (size_t i = 0; i < n; i++) {
          dp = fmax(dp, fabs(q[i] - q0[i]));
          dphi = fmax(dphi, fabs(f[i] - f0[i]));
          if (f[i] > 0.5 || f0[i] > 0.5) spread += fabs(q0[i] - cur.pressure);
          wsum += msc_bulk_weight(f[i], true);
        }
        const double bound = dp + lw * dphi * spread / wsum, jump = fabs(cur.pressure - prev.pressure);
        jump_new[r] = fmax(jump_new[r], jump);
        if (jump > bound) violations++;
        worst_margin = fmin(worst_margin, bound - jump);
        jump_old[r] = fmax(jump_old[r], fabs(old - prev_old));
        if (r == 0 && fabs(old - prev_old) > bound) old_over_bound++;
      }
      prev = cur;
      prev_old = old;
    }
  }
  printf("largest jump of the read between shifts of %.3f cell: %.3e (%.2e of dp), of %.4f cell: %.3e; "
         "ratio %.3f\n",
         STEP, jump_new[0], jump_new[0] / DP, STEP / 10.0, jump_new[1], jump_new[1] / jump_new[0]);
  printf(
      "former read (phi > 1/2 cells): largest jump %.3e (%.2e of dp) at %.3f, %.3e at %.4f: ratio %.3f; %d "
      "shifts above the bound B\n",
      jump_old[0], jump_old[0] / DP, STEP, jump_old[1], STEP / 10.0, jump_old[1] / jump_old[0],
      old_over_bound);
  CHECK(violations == 0, "%d shifts jump above the bound B (worst margin %.3e)", violations, worst_margin);
  CHECK(jump_new[1] <= 0.15 * jump_new[0],
        "the jump does not shrink with the step: %.3e at %.4f vs %.3e at %.3f", jump_new[1], STEP / 10.0,
        jump_new[0], STEP);
  /* the case discriminates: the former read fails the ratio (its jumps stay as the step shrinks) */
  CHECK(jump_old[1] > 0.5 * jump_old[0], "the former read's jumps shrink with the step (%.3e vs %.3e)",
        jump_old[1], jump_old[0]);
  CHECK(jump_old[0] > 10.0 * jump_new[0], "the former read's jump %.3e is not well above the new one's %.3e",
        jump_old[0], jump_new[0]);
  for (int k = 0; k < 2; k++) free(phi[k]), free(p[k]);
  return 0;
}

/* 2. thick bodies: the weighted read against the bulk pressure P_GAS + DP */
static int thick_bodies(void) {
  const int nd = 32;
  const size_t n = (size_t)nd * nd * nd;
  double *phi = malloc(n * sizeof *phi), *p = malloc(n * sizeof *p);
  REQUIRE(phi && p, "out of memory");
  msc_cluster_grid g;
  memset(&g, 0, sizeof g);
  g.n[0] = g.n[1] = g.n[2] = nd;
  g.periodic[0] = g.periodic[1] = g.periodic[2] = true;
  for (int shape = 0; shape < 2; shape++) {
    for (int z = 0; z < nd; z++)
      for (int y = 0; y < nd; y++)
        for (int x = 0; x < nd; x++) {
          const double dx = x + 0.5 - 16.2, dy = y + 0.5 - 15.9, dz = z + 0.5 - 16.05;
          const double d = shape == 0 ? sqrt(dx * dx + dy * dy + dz * dz) - 10.0 : fabs(dx) - 6.0;
          const size_t i = ((size_t)z * nd + y) * nd + x;
          phi[i] = profile(d);
          p[i] = pressure_of(phi[i]);
        }
    msc_cluster_pressure cp;
    int count = 0;
    REQUIRE(!read_cluster(&g, phi, p, &cp, &count) && count == 1, "one liquid cluster (got %d)", count);
    const double bulk = P_GAS + DP, dev = (cp.pressure - bulk) / DP;
    const double dev_old = (former_read(n, phi, p, MSC_BULK_LIQUID_PHI) - bulk) / DP;
    printf("%s: read %.8f, bulk %.8f: off by %.4f dp (former read, phi > 0.95 cells: %.4f dp); rule %d, "
           "weight %.1f\n",
           shape == 0 ? "thick drop (R 10)" : "thick slab (half 6)", cp.pressure, bulk, dev, dev_old,
           (int)cp.rule, cp.weight);
    CHECK(cp.rule == MSC_BULK_STRICT && fabs(dev) <= THICK_TOL, "off the bulk by %.4f dp > %.3f", dev,
          THICK_TOL);
  }
  free(phi), free(p);
  return 0;
}

/* 3. a film of 3 cells on the wall z = 0 (solid), 2 x 2 in x, y: cells z = 1, 2 lie within the clearance,
 * z = 3 is clear; the cell at z = 3 fades from phi 0.8 to 0.5 while the film stays. The read's largest jump
 * between steps of phi must shrink in proportion to the step (ratio at a tenth of the step within 0.15), as a
 * continuous read's does; the former rule would keep one jump of the whole difference between the clear
 * cell's mean and the film's where the clear cell's weight reaches zero. */
static int fading_clear_cell(void) {
  const int nz = 8;
  const size_t n = (size_t)4 * nz;
  double phi[4 * 8], p[4 * 8];
  uint8_t solid[4 * 8];
  msc_cluster_grid g;
  memset(&g, 0, sizeof g);
  g.n[0] = 2, g.n[1] = 2, g.n[2] = nz;
  g.periodic[0] = g.periodic[1] = true;
  g.solid = solid;
  double worst[2] = {0.0, 0.0}, last = NAN;
  msc_bulk_rule rule_first = MSC_BULK_NONE, rule_last = MSC_BULK_NONE;
  for (int r = 0; r < 2; r++) {
    const int steps = r == 0 ? 300 : 3000;
    for (int s = 0; s <= steps; s++) {
      const double top = 0.8 - 0.3 * s / steps; /* phi of the clear cell, down to exactly 1/2 */
      for (size_t i = 0; i < n; i++) {
        const int z = (int)(i / 4);
        solid[i] = z == 0;
        phi[i] = z == 0 ? 0.0 : z == 1 ? 0.97 : z == 2 ? 0.9 : z == 3 ? top : 0.01;
        p[i] = z == 3 ? P_GAS : pressure_of(phi[i]); /* the clear cell reads DP off the film */
      }
      msc_cluster_pressure cp;
      int count = 0;
      REQUIRE(!read_cluster(&g, phi, p, &cp, &count) && count == 1, "one liquid cluster (got %d)", count);
      if (s == 0) rule_first = cp.rule;
      if (s > 0) worst[r] = fmax(worst[r], fabs(cp.pressure - last));
      last = cp.pressure, rule_last = cp.rule;
    }
  }
  const double w1 = msc_bulk_weight(0.97, true), w2 = msc_bulk_weight(0.9, true);
  const double p_near = (w1 * pressure_of(0.97) + w2 * pressure_of(0.9)) / (w1 + w2);
  printf("fading clear cell: rule %d -> %d, largest jump between steps of phi %.4f: %.3e (%.2e of dp), of "
         "%.5f: %.3e, ratio %.3f; end %.10f vs the near-solid mean %.10f\n",
         (int)rule_first, (int)rule_last, 0.3 / 300, worst[0], worst[0] / DP, 0.3 / 3000, worst[1],
         worst[1] / worst[0], last, p_near);
  CHECK(rule_first == MSC_BULK_STRICT && rule_last == MSC_BULK_NEAR_SOLID, "rules %d -> %d", (int)rule_first,
        (int)rule_last);
  CHECK(fabs(last - p_near) <= 1e-15, "the end is not the near-solid mean (%.3e off)", fabs(last - p_near));
  CHECK(worst[1] <= 0.15 * worst[0], "the jump does not shrink with the step: %.3e vs %.3e", worst[1],
        worst[0]);
  return 0;
}

int main(void) {
  if (thin_slab()) return 1;
  if (thick_bodies()) return 1;
  if (fading_clear_cell()) return 1;
  return msc_check_summary();
}
