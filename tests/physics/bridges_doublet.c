/* Verification 5 (DESIGN 7): the doublet bridge against the exact Young-Laplace solution, through the cpu
 * backend. CI cases: R = 16 cells, gap 0.1 R, V = 0.2 R^3 (the DESIGN 5a doublet after its condensation
 * stage), W = 5 (the product's default), one eighth of the doublet simulated (mirror walls).
 * The oracle is evaluated at the LBM's sharp volume, inside phi = 1/2 (msc_fluid_sharp_volume): sum(phi) also
 * counts the diffuse interface's excess along the contact lines, pi^2 W^2 cot(theta) / 96 per unit length,
 * which at 16 cells per radius is 27-72 % of the sharp volume (docs/observables.md, "Sharp volume").
 * Why 16 cells per radius: the sweep (bench/RESULTS.md, W = 5) gives force errors of -40 ... -44 % at 8,
 * -8.3 ... -8.8 % at 12, -3.4 ... -4.4 % at 16 and -3.6 % at 24 cells per radius (theta 20) for V = 0.2 R^3:
 * 8 is too coarse to test anything, 12 has a neck about W wide, 16 meets the 5 % aim and fits the CI time
 * budget thanks to the octant. Tolerances: total force 5 % (the aim); the suction/tension split, each part's
 * error relative to |F|: 15 % (measured -12.8 % / +8.5 % at theta 20); suction 15 % (measured -9.0 % at theta
 * 20, -14.9 % at theta 0): the suction of this bridge moves about 5 % per degree of contact angle, so 15 % is
 * the DESIGN wetting accuracy of +-3 deg (at 24 cells per radius it is -26 %: an effective angle 4-6 deg too
 * large, owed to the wetting, docs/observables.md). At theta = 40 the suction of this bridge is nearly zero
 * (s R / sigma = -0.016: a small difference of two curvatures), so there it is printed with its error in
 * units of sigma / R, not checked relative to itself (physics_bridge_doublet, TOL_S < 0). Arguments
 * (optional): R GAP THETA VSTAR MAX_STEPS TOL_F TOL_S TOL_SPLIT (TOL_S < 0: suction not checked).
 * BRIDGE_WIDTH in the environment overrides W.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "bridge_sim.h"
#include "check.h"

int main(int argc, char **argv) {
  doublet_case dc = {16.0, 1.6, 40.0, 0.0, true};
  double vstar = 0.2;
  bridge_numerics num;
  bridge_numerics_default(&num);
  if (!getenv("BRIDGE_WIDTH")) num.width = 5.0;
  num.max_steps = 12000;
  double tol_f = BRIDGE_TOL_F, tol_s = BRIDGE_TOL_S, tol_split = BRIDGE_TOL_SPLIT;
  if (argc > 4) {
    dc.radius = atof(argv[1]);
    dc.gap = atof(argv[2]);
    dc.theta_deg = atof(argv[3]);
    vstar = atof(argv[4]);
  }
  if (argc > 5) num.max_steps = atol(argv[5]);
  if (argc > 8) {
    tol_f = atof(argv[6]);
    tol_s = atof(argv[7]);
    tol_split = atof(argv[8]);
  }
  dc.volume = vstar * dc.radius * dc.radius * dc.radius;
  doublet_result r;
  char msg[512];
  int rc = doublet_run(&dc, &num, &r, msg, sizeof msg);
  REQUIRE(rc == 0, "doublet run: %s", msg);
  printf("doublet R=%g cells, gap %g, theta %g, V = %.1f cells (V/R^3 %.3f): %dx%dx%d cells, %ld steps "
         "(converged %d), %.1f s\n",
         dc.radius, dc.gap, dc.theta_deg, r.volume, r.volume / (dc.radius * dc.radius * dc.radius), r.n[0],
         r.n[1], r.n[2], r.eq.steps, r.eq.converged, r.wall_s);
  printf("W = %g cells; volume inside phi = 1/2: %.1f cells (V/R^3 %.4f); sum(phi) %.1f cells\n", num.width,
         r.volume, r.volume / (dc.radius * dc.radius * dc.radius), r.volume_phi_sum);
  printf("oracle at the sharp volume: delta %.2f deg, F %.5g (F_p %.5g, F_st %.5g), s %.5g (lattice units)\n",
         r.yl_delta_deg, r.yl_force, r.yl_force_pressure, r.yl_force_tension, r.yl_suction);
  printf("(oracle at sum(phi): F %.5g, s %.5g; LBM errors %+.1f %% / %+.1f %%, for comparison)\n",
         r.yl_force_at_phi_sum, r.yl_suction_at_phi_sum, 100.0 * (r.force / r.yl_force_at_phi_sum - 1.0),
         100.0 * (r.suction / r.yl_suction_at_phi_sum - 1.0));
  /* diagnostic, independent of the oracle (printed, not checked: no sweep data yet): the gorge evaluation
   * 2 pi sigma r_neck + pi r_neck^2 s with the LBM's own neck radius (phi area in the mid-plane layer, less
   * the tanh profile's excess) and its own suction, next to the force the backend reduces on the grain */
  printf("LBM neck radius %.3f cells (oracle %.3f); gorge force with the LBM's neck and suction %.5g vs "
         "reduced %.5g "
         "(%+.1f %%)\n",
         r.neck_radius, r.yl_neck_radius, r.force_gorge, r.force, 100.0 * (r.force_gorge / r.force - 1.0));
  CHECK(r.eq.n_liquid == 1, "one liquid cluster, got %d", r.eq.n_liquid);
  CHECK(r.eq.regime == MSC_REGIME_PENDULAR, "regime %s", msc_regime_name(r.eq.regime));
  CHECK_REL(r.force, r.yl_force, tol_f, "total force along the axis");
  if (tol_s >= 0.0) {
    CHECK_REL(r.suction, r.yl_suction, tol_s, "suction (volume-weighted)");
  } else {
    printf("%-40s measured %.6g expected %.6g error %.3g sigma/R (not checked here)\n",
           "suction (volume-weighted)", r.suction, r.yl_suction,
           (r.suction - r.yl_suction) * dc.radius / num.sigma);
  }
  /* the split: each part relative to the total force (F_p can be small or change sign) */
  double ep = fabs(r.force_pressure - r.yl_force_pressure) / fabs(r.yl_force);
  double et = fabs(r.force_tension - r.yl_force_tension) / fabs(r.yl_force);
  printf("%-40s measured %.6g expected %.6g error/|F| %.3g (tol %.3g)\n", "suction part F_p",
         r.force_pressure, r.yl_force_pressure, ep, tol_split);
  printf("%-40s measured %.6g expected %.6g error/|F| %.3g (tol %.3g)\n", "tension part F_st",
         r.force_tension, r.yl_force_tension, et, tol_split);
  CHECK(ep <= tol_split, "F_p error %.3g of |F| > %.3g", ep, tol_split);
  CHECK(et <= tol_split, "F_st error %.3g of |F| > %.3g", et, tol_split);
  return msc_check_summary();
}
