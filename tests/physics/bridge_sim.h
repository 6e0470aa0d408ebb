/* Capillary-bridge scenes driven directly through the backend (lattice units), shared by the bridge physics
 * tests and the bench/bridges sweep: a doublet of equal spheres, and a triplet cycle. The initial water comes
 * from engine/couple/water_init.c (the scene is given in lattice units: dx = 1, origin 0), the observables
 * from engine/observe (clusters, suction), the exact answer from tests/physics/oracle/young_laplace.c. */
#ifndef MSC_TEST_BRIDGE_SIM_H
#define MSC_TEST_BRIDGE_SIM_H

#include <stdbool.h>

#include "meniscus/backend.h"
#include "meniscus/observe.h"

typedef struct bridge_numerics {
  double width;         /* interface width W (cells), default 4 */
  double sigma;         /* lattice surface tension, default 0.01 */
  double mobility;      /* Allen-Cahn mobility, default 0.05 */
  double nu;            /* kinematic viscosity of both phases, default 0.1 (tau 0.8) */
  double density_ratio; /* rho_l / rho_g, default 1000 */
  long max_steps;       /* per equilibration, default 40000 */
  long window;          /* steps between convergence checks, default 250 */
  double force_tol;     /* relative change of the force per window to call it converged, default 2e-4 */
  double speed_tol;     /* and max |u| below this (lattice), default 2e-3 */
  int threads;          /* OpenMP threads, 0 = default */
  double max_wall_s; /* stop an equilibration after this many seconds (0: no limit; env BRIDGE_MAX_WALL_S) */
  bool verbose;
} bridge_numerics;

void bridge_numerics_default(bridge_numerics *n);

/* One equilibrium state of a scene. Forces in lattice units, on each grain (x, y, z). */
typedef struct bridge_state {
  long steps; /* steps of this equilibration */
  bool converged;
  double volume;       /* liquid volume (cells) = sum of phi over fluid cells */
  double volume_sharp; /* volume inside phi = 1/2 (cells), msc_fluid_sharp_volume */
  double suction;      /* p_gas - p_liquid (lattice), volume-weighted over liquid clusters */
  double max_speed;
  int n_liquid, n_gas; /* liquid: clusters holding >= 5 % of the liquid (quarter runs: with mirror images) */
  msc_regime regime;
  int max_grains_touched; /* over liquid clusters */
  double force[9], force_pressure[9], force_viscous[9];
  double wall_s; /* wall-clock seconds of this equilibration */
} bridge_state;

/* ---- doublet: two spheres of radius R (cells) along x, surface gap h (cells), contact angle theta ---- */
typedef struct doublet_case {
  double radius, gap, theta_deg, volume; /* volume in cells (the initial bridge) */
  /* simulate one eighth: the bridge's mid-plane and two planes through the axis are 90-degree walls, which
   * mirror phi exactly and, at rest, the flow too; 8x fewer cells. Forces, volume are scaled back up. */
  bool octant;
} doublet_case;

typedef struct doublet_result {
  bridge_state eq;
  /* LBM, lattice units; force along the line of centres, attractive positive (mean of the two grains) */
  double force, force_pressure, force_tension, suction, volume;
  double neck_radius; /* octant runs: from the area of phi in the mid-plane layer (NAN otherwise) */
  double force_gorge; /* 2 pi sigma r_neck + pi r_neck^2 s with the LBM's own neck and suction */
  /* oracle at the LBM's final sharp volume (inside phi = 1/2; `volume` above) */
  double yl_force, yl_force_pressure, yl_force_tension, yl_suction, yl_delta_deg, yl_neck_radius;
  /* the same oracle at the LBM's sum of phi (the engine's V_w), for comparison: sum(phi) also counts the
   * diffuse interface's excess along the contact lines */
  double volume_phi_sum, yl_force_at_phi_sum, yl_suction_at_phi_sum;
  int n[3];
  double wall_s;
} doublet_result;

int doublet_run(const doublet_case *dc, const bridge_numerics *num, doublet_result *out, char *msg,
                int msg_n);

/* ---- triplet cycle: equilateral triangle of three spheres (radius R, surface gaps h) in the x-y plane, a
 * bridge at each contact; condense in increments to v_max, then evaporate in increments to v_min ---- */
typedef struct triplet_case {
  double radius, gap, theta_deg;
  double v_bridge0; /* initial volume of each of the three bridges (cells) */
  double v_max, v_min;
  int increments_up, increments_down;
  bool stop_after_split; /* end the drying path two increments after the liquid is back in 3 clusters */
  /* simulate one quarter: the triangle's plane (z) and the mirror line through the upper sphere (x) are
   * 90-degree walls; the left grain is the mirror image of the right one. Forces and volumes are scaled back,
   * and a liquid cluster that reaches the x mirror counts the mirror images of its grains. */
  bool quarter;
} triplet_case;

typedef struct triplet_point {
  bool drying;
  bridge_state eq;           /* quarter runs: volume, forces and grain counts already scaled / mirrored */
  double force_mag[3];       /* |F| on each grain (0, 1 bottom, 2 top) */
  double force_radial;       /* mean over grains of the force towards the triangle's centre */
  double force_top_vertical; /* force on the upper grain along -y (towards the bottom pair) */
} triplet_point;

typedef struct triplet_result {
  triplet_point *pts;
  int n_pts;
  int n[3];
  double wall_s;
} triplet_result;

int triplet_run(const triplet_case *tc, const bridge_numerics *num, triplet_result *out, char *msg,
                int msg_n);
void triplet_result_free(triplet_result *r);

#endif
