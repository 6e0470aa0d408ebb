/* The doublet bridge, one case from the command line (used by bench/bridges_sweep.py and by hand):
 *   bridge_doublet_cli R GAP THETA VSTAR [MAX_STEPS [THREADS [VERBOSE]]]
 * R and GAP in cells, VSTAR = V / R^3. Prints one line "key=value ..." with LBM and oracle numbers. W = 5
 * (the product's default) unless BRIDGE_WIDTH is set; V is the sharp volume (inside phi = 1/2) the oracle is
 * evaluated at, V_phisum the sum of phi. */
#include <stdio.h>
#include <stdlib.h>

#include "bridge_sim.h"

int main(int argc, char **argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: %s R GAP THETA VSTAR [MAX_STEPS [THREADS [VERBOSE]]]\n", argv[0]);
    return 2;
  }
  doublet_case dc = {atof(argv[1]), atof(argv[2]), atof(argv[3]), 0.0, true};
  const char *full = getenv("BRIDGE_FULL_DOMAIN"); /* 1: simulate the whole doublet, not one eighth */
  if (full && atoi(full)) dc.octant = false;
  dc.volume = atof(argv[4]) * dc.radius * dc.radius * dc.radius;
  bridge_numerics num;
  bridge_numerics_default(&num);
  if (!getenv("BRIDGE_WIDTH")) num.width = 5.0;
  if (argc > 5) num.max_steps = atol(argv[5]);
  if (argc > 6) num.threads = atoi(argv[6]);
  if (argc > 7) num.verbose = atoi(argv[7]) != 0;
  doublet_result r;
  char msg[512];
  if (doublet_run(&dc, &num, &r, msg, sizeof msg)) {
    fprintf(stderr, "doublet failed: %s\n", msg);
    return 1;
  }
  printf("R=%g W=%g gap=%g theta=%g vstar=%g octant=%d n=%dx%dx%d steps=%ld converged=%d wall_s=%.2f V=%.6g "
         "F=%.6g Fp=%.6g Fst=%.6g s=%.6g yl_F=%.6g yl_Fp=%.6g yl_Fst=%.6g yl_s=%.6g yl_delta=%.3f "
         "errF=%.5f errFp=%.5f errFst=%.5f errs=%.5f regime=%d nliq=%d neck=%.4g yl_neck=%.4g F_gorge=%.6g "
         "V_phisum=%.6g errF_phisum=%.5f errs_phisum=%.5f\n",
         dc.radius, num.width, dc.gap, dc.theta_deg, atof(argv[4]), (int)dc.octant, r.n[0], r.n[1], r.n[2],
         r.eq.steps, r.eq.converged, r.wall_s, r.volume, r.force, r.force_pressure, r.force_tension,
         r.suction, r.yl_force, r.yl_force_pressure, r.yl_force_tension, r.yl_suction, r.yl_delta_deg,
         r.force / r.yl_force - 1.0, r.force_pressure / r.yl_force_pressure - 1.0,
         r.force_tension / r.yl_force_tension - 1.0, r.suction / r.yl_suction - 1.0, (int)r.eq.regime,
         r.eq.n_liquid, r.neck_radius, r.yl_neck_radius, r.force_gorge, r.volume_phi_sum,
         r.force / r.yl_force_at_phi_sum - 1.0, r.suction / r.yl_suction_at_phi_sum - 1.0);
  return 0;
}
