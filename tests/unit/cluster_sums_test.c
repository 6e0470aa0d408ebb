/* The clusters' pressure sums behind the suction (engine/observe/fluid_observables.c): the reduced path a
 * backend's cluster_sums op feeds (msc_fluid_suction_from_sums) must give the host path's cluster pressures
 * and suction. The device's per-cell rule (engine/cuda/clusters.cu: msc_bulk_phi and msc_near_solid_cell, a
 * cube scan around each cell instead of the host's separable dilation of the solid map) is replayed here on
 * the CPU:
 *   - in scan order it must give the host sums bit for bit (same cells in each tier, same additions);
 *   - in reverse order (another summation order, as the device's atomics) the mean pressures within
 *     SUM_ORDER_TOL of the pressure scale: n eps ~ 1e-12 for the ~8e3 cells of a cluster here.
 * The scene has a cluster of each tier: a bulk blob (strict bulk), a film on a grain (bulk cells, all within
 * the clearance of the solid), a sheet thinner than the interface (no bulk cell), and a grain across the
 * periodic x face, so the cube scan's wrap is exercised; z is a wall axis (no wrap). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "observe/fluid_observables.h"

#define NX 28
#define NY 20
#define NZ 18
#define SUM_ORDER_TOL 1e-12

static size_t idx(int x, int y, int z) {
  return ((size_t)z * NY + y) * NX + x;
}

/* periodic distance on x and y, plain on z */
static double dist(int x, int y, int z, const double c[3]) {
  double d[3] = {x + 0.5 - c[0], y + 0.5 - c[1], z + 0.5 - c[2]};
  const int n[2] = {NX, NY};
  for (int a = 0; a < 2; a++) d[a] -= n[a] * round(d[a] / n[a]);
  return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

/* the device kernel's rule, replayed on the host map (solid code 1) */
static int replay_sums(const msc_cluster_grid *g, const double *phi, const double *p, const msc_clusters *cl,
                       bool liquid, bool reverse, msc_cluster_sums *out) {
  const size_t n = (size_t)g->n[0] * g->n[1] * g->n[2];
  const int per[3] = {g->periodic[0], g->periodic[1], g->periodic[2]};
  out->count = cl->count;
  out->pressure = calloc((size_t)(cl->count + 1) * MSC_PRESSURE_TIERS, sizeof *out->pressure);
  out->cells = calloc((size_t)(cl->count + 1) * MSC_PRESSURE_TIERS, sizeof *out->cells);
  if (!out->pressure || !out->cells) return -1;
  for (size_t k = 0; k < n; k++) {
    const size_t i = reverse ? n - 1 - k : k;
    const int32_t l = cl->label[i];
    if (l < 0) continue;
    const int x = (int)(i % (size_t)g->n[0]), y = (int)(i / (size_t)g->n[0] % (size_t)g->n[1]),
              z = (int)(i / ((size_t)g->n[0] * g->n[1]));
    const bool bulk = msc_bulk_phi(phi[i], liquid);
    const bool near = bulk && msc_near_solid_cell(g->solid, 1, g->n, per, x, y, z);
    double *s = out->pressure + MSC_PRESSURE_TIERS * (size_t)l;
    long *c = out->cells + MSC_PRESSURE_TIERS * (size_t)l;
    if (bulk && !near) s[0] += p[i], c[0]++;
    if (bulk) s[1] += p[i], c[1]++;
    s[2] += p[i], c[2]++;
  }
  return 0;
}

int main(void) {
  const size_t n = (size_t)NX * NY * NZ;
  double *phi = malloc(n * sizeof *phi), *p = malloc(n * sizeof *p);
  uint8_t *solid = calloc(n, 1);
  int32_t *owner = malloc(n * sizeof *owner);
  REQUIRE(phi && p && solid && owner, "out of memory");
  const double grain[2][4] = {{7.0, 10.0, 9.0, 3.5}, {0.0, 3.0, 13.0, 2.5}}; /* centre, radius */
  const double blob[3] = {19.0, 10.0, 9.0};
  for (int z = 0; z < NZ; z++)
    for (int y = 0; y < NY; y++)
      for (int x = 0; x < NX; x++) {
        const size_t i = idx(x, y, z);
        owner[i] = -1;
        phi[i] = 0.02; /* bulk gas */
        for (int k = 0; k < 2; k++) {
          const double d = dist(x, y, z, grain[k]) - grain[k][3];
          if (d < 0) solid[i] = 1, owner[i] = k;
          if (k == 0 && d >= 0 && d < 1.5) phi[i] = 0.97; /* film: bulk, but within the clearance */
        }
        const double rb = dist(x, y, z, blob);
        if (rb < 7.0) phi[i] = 0.5 - 0.5 * tanh((rb - 5.0) / 1.0); /* bulk core, diffuse rim */
        if (z <= 1 && x >= 12 && x <= 16 && y <= 4) phi[i] = 0.8;  /* sheet on the wall: no bulk cell */
        if (solid[i]) phi[i] = 0.0;
        /* a pressure with structure at every scale, higher in the liquid */
        p[i] = 1.0 / 3.0 + 0.01 * sin(0.7 * x + 0.3 * y) * cos(0.4 * z) + 0.02 * phi[i] +
               1e-4 * (double)((i * 2654435761u) % 1000u) / 1000.0;
      }
  msc_cluster_grid g;
  memset(&g, 0, sizeof g);
  g.n[0] = NX, g.n[1] = NY, g.n[2] = NZ;
  g.periodic[0] = g.periodic[1] = true;
  g.solid = solid;
  g.solid_owner = owner;
  g.n_grains = 2;
  msc_error err;
  msc_clusters liq, gas;
  REQUIRE(!msc_clusters_find(&g, phi, true, &liq, &err), "liquid clusters: %s", err.message);
  REQUIRE(!msc_clusters_find(&g, phi, false, &gas, &err), "gas clusters: %s", err.message);
  printf("liquid clusters %d, gas clusters %d\n", liq.count, gas.count);
  CHECK(liq.count == 3, "3 liquid clusters (blob, film, sheet), got %d", liq.count);

  const msc_clusters *phase[2] = {&liq, &gas};
  msc_cluster_sums host[2], fwd[2], rev[2];
  memset(host, 0, sizeof host), memset(fwd, 0, sizeof fwd), memset(rev, 0, sizeof rev);
  int rules_seen = 0;
  for (int k = 0; k < 2; k++) {
    const bool liquid = k == 0;
    const msc_clusters *c = phase[k];
    REQUIRE(!msc_fluid_cluster_sums(&g, phi, p, c, liquid, &host[k], &err), "host sums: %s", err.message);
    REQUIRE(!replay_sums(&g, phi, p, c, liquid, false, &fwd[k]), "out of memory");
    REQUIRE(!replay_sums(&g, phi, p, c, liquid, true, &rev[k]), "out of memory");
    msc_cluster_pressure *ref = malloc((size_t)c->count * sizeof *ref);
    msc_cluster_pressure *from = malloc((size_t)c->count * sizeof *from);
    REQUIRE(ref && from, "out of memory");
    REQUIRE(!msc_fluid_cluster_pressures(&g, phi, p, c, liquid, ref, &err), "pressures: %s", err.message);
    msc_fluid_pressures_from_sums(&rev[k], from);
    int same_fwd = host[k].count == fwd[k].count;
    for (int t = 0; same_fwd && t < MSC_PRESSURE_TIERS * c->count; t++)
      same_fwd = host[k].cells[t] == fwd[k].cells[t] && host[k].pressure[t] == fwd[k].pressure[t];
    CHECK(same_fwd, "%s: the cube rule in scan order differs from the host sums", liquid ? "liquid" : "gas");
    for (int l = 0; l < c->count; l++) {
      const double rel = fabs(from[l].pressure - ref[l].pressure) / (1.0 / 3.0);
      printf("%s cluster %d: volume %.0f, rule %d over %ld cells, p %.15f, reverse-order rel %.2e\n",
             liquid ? "liquid" : "gas", l, c->volume[l], (int)ref[l].rule, ref[l].cells, ref[l].pressure,
             rel);
      CHECK(from[l].rule == ref[l].rule && from[l].cells == ref[l].cells, "cluster %d: rule/cells", l);
      CHECK(rel <= SUM_ORDER_TOL, "cluster %d: reverse-order mean off by %.2e of the pressure", l, rel);
      if (liquid) rules_seen |= 1 << ref[l].rule;
    }
    free(ref), free(from);
  }
  const int want_rules = 1 << MSC_BULK_STRICT | 1 << MSC_BULK_NEAR_SOLID | 1 << MSC_BULK_ALL_CELLS;
  CHECK(rules_seen == want_rules, "liquid clusters cover every tier (seen mask %#x, want %#x)", rules_seen,
        want_rules);

  double s_host = NAN, s_fwd = NAN, s_rev = NAN;
  REQUIRE(!msc_fluid_suction(&g, phi, p, &liq, &gas, &s_host, &err), "suction: %s", err.message);
  REQUIRE(!msc_fluid_suction_from_sums(&liq, &gas, &fwd[0], &fwd[1], &s_fwd, &err), "%s", err.message);
  REQUIRE(!msc_fluid_suction_from_sums(&liq, &gas, &rev[0], &rev[1], &s_rev, &err), "%s", err.message);
  printf("suction: host %.17g, replay in scan order %.17g, in reverse order %.17g\n", s_host, s_fwd, s_rev);
  CHECK(isfinite(s_host) && s_host != 0.0, "a finite, non-zero suction (%g)", s_host);
  CHECK(s_fwd == s_host, "scan-order replay: suction %.17g != host %.17g", s_fwd, s_host);
  CHECK(fabs(s_rev - s_host) <= SUM_ORDER_TOL / 3.0, "reverse order: suction off by %.2e",
        fabs(s_rev - s_host));
  /* a table and sums that disagree are refused, not read past the end */
  msc_cluster_sums short_sums = rev[0];
  short_sums.count = liq.count - 1;
  double s_bad = 0;
  CHECK(msc_fluid_suction_from_sums(&liq, &gas, &short_sums, &rev[1], &s_bad, &err) != 0 && isnan(s_bad),
        "mismatched sums refused");

  for (int k = 0; k < 2; k++) {
    msc_cluster_sums_free(&host[k]);
    msc_cluster_sums_free(&fwd[k]);
    msc_cluster_sums_free(&rev[k]);
  }
  msc_clusters_free(&liq), msc_clusters_free(&gas);
  free(phi), free(p), free(solid), free(owner);
  return msc_check_summary();
}
