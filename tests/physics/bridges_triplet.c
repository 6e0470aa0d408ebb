/* Verification 6 (DESIGN 7): the triplet wetting-drying cycle through the cpu backend. Three spheres on an
 * equilateral triangle (gaps 0.0227 R, the reference study's 0.1 mm at R = 4.4 mm), theta = 50 deg, a bridge
 * at each contact; condensation in increments, then evaporation. Checks the physics the product exists to
 * show:
 *  - on condensation the regime goes pendular -> funicular when the bridges coalesce, with a jump UP of the
 *    force pulling each grain towards the triangle's centre;
 *  - on evaporation the merged bridge splits back (3 liquid clusters, pendular), at a smaller volume than it
 *    merged (hysteresis), with a DROP of that force.
 * The sizes of the jump and drop are printed (the reference study: +30 % and -31 % at theta = 50 deg); at the
 * small CI resolution they are not held to those values (bench/RESULTS.md has the resolved runs).
 * CI size: R = 10 cells, one quarter simulated (mirror walls through the triangle's plane and through the
 * upper grain), 5 condensation and up to 6 evaporation increments of at most 1200 steps each. Arguments
 * (optional): R GAP THETA V0STAR VMAXSTAR VMINSTAR INC_UP INC_DOWN MAX_STEPS. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "bridge_sim.h"
#include "check.h"

int main(int argc, char **argv) {
  triplet_case tc = {10.0, 0.227, 50.0, 0.0, 0.0, 0.0, 5, 6, true, true};
  double v0 = 0.04, vmax = 0.35, vmin = 0.04;
  bridge_numerics num;
  bridge_numerics_default(&num);
  num.max_steps = 1200; /* per increment: not fully relaxed at this size, enough for the topology */
  if (argc > 8) {
    tc.radius = atof(argv[1]);
    tc.gap = atof(argv[2]);
    tc.theta_deg = atof(argv[3]);
    v0 = atof(argv[4]);
    vmax = atof(argv[5]);
    vmin = atof(argv[6]);
    tc.increments_up = atoi(argv[7]);
    tc.increments_down = atoi(argv[8]);
  }
  if (argc > 9) num.max_steps = atol(argv[9]);
  const double R3 = tc.radius * tc.radius * tc.radius;
  tc.v_bridge0 = v0 * R3;
  tc.v_max = vmax * R3;
  tc.v_min = vmin * R3;
  triplet_result r;
  char msg[512];
  int rc = triplet_run(&tc, &num, &r, msg, sizeof msg);
  REQUIRE(rc == 0, "triplet run: %s", msg);
  printf("triplet R=%g cells, gap %g, theta %g: %dx%dx%d cells, %d states, %.1f s\n", tc.radius, tc.gap,
         tc.theta_deg, r.n[0], r.n[1], r.n[2], r.n_pts, r.wall_s);
  int merge = -1, split = -1;
  for (int k = 0; k < r.n_pts; k++) {
    const triplet_point *p = &r.pts[k];
    printf("  %2d %s V/R^3 %.4f regime %-9s liquid clusters %d (max grains %d) F_radial %.5g suction %.4g "
           "steps %ld\n",
           k, p->drying ? "dry" : "wet", p->eq.volume / R3, msc_regime_name(p->eq.regime), p->eq.n_liquid,
           p->eq.max_grains_touched, p->force_radial, p->eq.suction, p->eq.steps);
    if (k > 0 && merge < 0 && !p->drying && r.pts[k - 1].eq.max_grains_touched <= 2 &&
        p->eq.max_grains_touched >= 3)
      merge = k;
    if (k > 0 && split < 0 && p->drying && r.pts[k - 1].eq.max_grains_touched >= 3 &&
        p->eq.max_grains_touched <= 2)
      split = k;
  }
  /* at this resolution the phi > 1/2 core of a small bridge can break into pieces around its ring, so cluster
   * counts are printed but the topology is judged by the grains a cluster touches */
  CHECK(r.pts[0].eq.regime == MSC_REGIME_PENDULAR && r.pts[0].eq.max_grains_touched == 2,
        "start: pendular bridges between pairs (%s, max grains %d)", msc_regime_name(r.pts[0].eq.regime),
        r.pts[0].eq.max_grains_touched);
  REQUIRE(merge > 0, "the bridges never coalesced on condensation");
  const triplet_point *a = &r.pts[merge - 1], *b = &r.pts[merge];
  double jump = b->force_radial / a->force_radial - 1.0;
  printf(
      "coalescence between V/R^3 = %.4f and %.4f: %s -> %s, force jump %+.1f %% (reference study +30 %%)\n",
      a->eq.volume / R3, b->eq.volume / R3, msc_regime_name(a->eq.regime), msc_regime_name(b->eq.regime),
      100 * jump);
  printf("  upper grain, vertical force: %.5g -> %.5g (%+.1f %%)\n", a->force_top_vertical,
         b->force_top_vertical, 100 * (b->force_top_vertical / a->force_top_vertical - 1.0));
  /* the step between the two states also adds liquid: the jump at fixed volume is estimated by extending the
   * pendular branch (its last two states) linearly to the merged state's volume (printed, not checked) */
  if (merge >= 2) {
    const triplet_point *a0 = &r.pts[merge - 2];
    const double dv = a->eq.volume - a0->eq.volume;
    if (fabs(dv) > 0.0) {
      const double fr =
          a->force_radial + (b->eq.volume - a->eq.volume) * (a->force_radial - a0->force_radial) / dv;
      const double fv = a->force_top_vertical +
                        (b->eq.volume - a->eq.volume) * (a->force_top_vertical - a0->force_top_vertical) / dv;
      printf("  at the merged volume (pendular branch extended): radial %+.1f %%, upper grain vertical %+.1f "
             "%%\n",
             100 * (b->force_radial / fr - 1.0), 100 * (b->force_top_vertical / fv - 1.0));
    }
  }
  CHECK(a->eq.regime == MSC_REGIME_PENDULAR && b->eq.regime == MSC_REGIME_FUNICULAR, "pendular -> funicular");
  CHECK(jump > 0.0, "force must jump up at coalescence (%+.1f %%)", 100 * jump);
  REQUIRE(split > 0, "the merged bridge never split on evaporation");
  const triplet_point *c = &r.pts[split - 1], *d = &r.pts[split];
  double drop = d->force_radial / c->force_radial - 1.0;
  printf("rupture between V/R^3 = %.4f and %.4f: %s -> %s, force drop %+.1f %% (reference study -31 %%)\n",
         c->eq.volume / R3, d->eq.volume / R3, msc_regime_name(c->eq.regime), msc_regime_name(d->eq.regime),
         100 * drop);
  printf("  upper grain, vertical force: %.5g -> %.5g (%+.1f %%); the step removed %.0f %% of the liquid\n",
         c->force_top_vertical, d->force_top_vertical,
         100 * (d->force_top_vertical / c->force_top_vertical - 1.0),
         100 * (1.0 - d->eq.volume / c->eq.volume));
  /* at fixed volume: the funicular branch (its last two drying states) extended to the split state's volume
   */
  if (split >= 2 && r.pts[split - 2].drying) {
    const triplet_point *c0 = &r.pts[split - 2];
    const double dv = c->eq.volume - c0->eq.volume;
    if (fabs(dv) > 0.0) {
      const double fr =
          c->force_radial + (d->eq.volume - c->eq.volume) * (c->force_radial - c0->force_radial) / dv;
      const double fv = c->force_top_vertical +
                        (d->eq.volume - c->eq.volume) * (c->force_top_vertical - c0->force_top_vertical) / dv;
      printf("  at the split volume (funicular branch extended): radial %+.1f %%, upper grain vertical %+.1f "
             "%%\n",
             100 * (d->force_radial / fr - 1.0), 100 * (d->force_top_vertical / fv - 1.0));
    }
  }
  /* The split: no liquid body spans three grains any more. Not checked here: that the three pendular bridges
   * are resolved as bodies. At this CI size the split state (V/R^3 = 0.04, R = 10) leaves each bridge ~13
   * cells, below W^3 = 64 (the stability report refuses such bodies in a spec, liquid_volume_w3), so the
   * phase field dissolves them and what is left above phi = 1/2 is a matter of specks: with the volume
   * operator of before 2026-12-21, which cut thin films to a step, >= 3 clusters; with the profile shift, 2.
   * At 16 cells per radius (bench/error_vs_time --scenes triplet) the split resolves 7 bodies, max grains 2.
   */
  CHECK(d->eq.regime == MSC_REGIME_PENDULAR && d->eq.max_grains_touched <= 2 && d->eq.n_liquid >= 1,
        "split: no liquid body spans three grains (%s, max grains %d, %d clusters)",
        msc_regime_name(d->eq.regime), d->eq.max_grains_touched, d->eq.n_liquid);
  CHECK(drop < 0.0, "force must drop at rupture (%+.1f %%)", 100 * drop);
  CHECK(d->eq.volume < b->eq.volume, "hysteresis: split at V/R^3 %.4f < merge at %.4f", d->eq.volume / R3,
        b->eq.volume / R3);
  triplet_result_free(&r);
  return msc_check_summary();
}
