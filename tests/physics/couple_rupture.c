/* Coupled LBM with moving grains: two wet grains pulled apart (DESIGN section 7 item 8). Two equal spheres of
 * radius R joined by a liquid bridge of volume V (contact angle theta) are moved apart slowly; the attractive
 * force falls with the separation and the bridge ruptures near s_c = (1 + theta/2) V^(1/3) (Lian, Thornton &
 * Adams 1993, theta in radians; fitted to their exact toroidal/numerical solutions for V/R^3 <~ 0.1-0.3).
 *
 * One eighth of the pair is simulated, as in the bridge tests (tests/physics/bridge_sim.c): the mid-plane and
 * the two planes through the axis are 90-degree walls (exact mirrors of phi), sphere 0 has its centre on the
 * edge y = z = 0 at x = R + s/2, and it moves to +x at v_pull (its mirror image to -x): the grains part at
 * 2 v_pull. The sphere is a moving boundary: the solid map is rebuilt every step (refill of uncovered cells,
 * booking of covered ones, docs/model.md 5.3). Lattice units; rho_l / rho_g = 1000, W = 4, sigma = 0.01.
 * Rupture: the first step at which no cell of the mid-plane layer holds phi > 1/2.
 *
 * Checks and tolerances: s_c within 10 % of Lian (the brief's tolerance: the criterion itself is a fit within
 * a few %, and the diffuse interface (W = 4 cells against a neck of ~4 cells at rupture) moves the pinch-off
 * by a fraction of a cell, ~5 % of s_c ~ 7 cells); the attractive force falls from the start to 2/3 of the
 * way to rupture (smoothed over 200 steps, so the capillary waves of the moving contact lines do not count);
 * the liquid volume stays within 1e-10 (covered-cell booking). Ca = mu v / sigma = 0.01 keeps the rupture
 * quasi-static. */
#include <stdbool.h>

#include "check.h"
#include "couple/water_init.h"
#include "lbm_setup.h"
#include "meniscus/scene.h"

int main(int argc, char **argv) {
  const double R = argc > 1 ? atof(argv[1]) : 8.0;
  const double v_rel = argc > 2 ? atof(argv[2]) : 0.3; /* V / R^3 */
  const double theta_deg = argc > 3 ? atof(argv[3]) : 40.0;
  const double v_pull = argc > 4 ? atof(argv[4]) : 0.001; /* cells/step, each sphere */
  const long relax = argc > 5 ? atol(argv[5]) : 1500;
  const double s0 = 1.0; /* initial surface gap, cells */
  const double V = v_rel * R * R * R, theta = theta_deg * M_PI / 180.0;
  const double s_lian = (1.0 + 0.5 * theta) * cbrt(V);
  const int n[3] = {(int)ceil(0.5 * s_lian * 1.6 + 2.0 * R) + 6, (int)ceil(R) + 6, (int)ceil(R) + 6};
  const double sigma = 0.01, nu = 0.1;
  printf("R %.1f cells, V %.1f cells^3 (V/R^3 %.2f), theta %.0f deg: Lian s_c = %.3f cells; box %d x %d x %d "
         "(one eighth), v_pull %.4g cells/step (Ca %.3g)\n",
         R, V, v_rel, theta_deg, s_lian, n[0], n[1], n[2], v_pull, 2 * v_pull * nu / sigma);

  msc_lattice_params l;
  lbm_test_lat(&l, n[0], n[1], n[2], 1000, nu, nu, sigma, 4, 0.05);
  for (int d = 0; d < 3; d++) l.boundary[d] = MSC_BOUNDARY_WALL;
  msc_plan p;
  lbm_test_plan(&p, &l, 1, 1);
  msc_error err;
  msc_backend *b;
  LBM_TRY(msc_backend_cpu.create(&l, &p, 0, &b, &err));
  msc_solid_sphere sp = {{R + 0.5 * s0, 0, 0}, R, {0, 0, 0}, {0, 0, 0}, theta_deg};
  msc_solids sol;
  memset(&sol, 0, sizeof sol);
  sol.spheres = &sp;
  sol.n_spheres = 1;
  for (int d = 0; d < 3; d++) sol.face_contact_angle_deg[d][0] = sol.face_contact_angle_deg[d][1] = 90.0;
  LBM_TRY(msc_backend_cpu.set_solids(b, &sol, &err));

  /* the initial bridge from the engine's initialiser, with the mirror image of the sphere beyond x = 0 */
  const size_t cells = (size_t)n[0] * n[1] * n[2];
  double *phi = malloc(cells * sizeof *phi);
  REQUIRE(phi != NULL, "out of memory");
  msc_scene sc;
  msc_scene_init(&sc);
  sc.n_fluids = 2;
  msc_grain grains[2];
  memset(grains, 0, sizeof grains);
  for (int k = 0; k < 2; k++) {
    grains[k].center[0] = (k == 0 ? 1.0 : -1.0) * sp.center[0];
    grains[k].radius = R;
    grains[k].fixed = true;
    grains[k].contact_angle_deg = theta_deg;
  }
  msc_bridge br;
  memset(&br, 0, sizeof br);
  br.grains[0] = 0, br.grains[1] = 1, br.volume = V / 8.0;
  sc.grains = grains, sc.n_grains = 2, sc.bridges = &br, sc.n_bridges = 1;
  const int rc = msc_water_init_phi(&sc, &l, phi, &err);
  sc.grains = NULL, sc.bridges = NULL, sc.n_grains = sc.n_bridges = 0;
  msc_scene_free(&sc);
  REQUIRE(rc == 0, "water init: %s", err.message);
  LBM_TRY(msc_backend_cpu.init_fields(b, phi, NULL, &err));

  double F[3], Fc[3];
  msc_reduction red;
  memset(&red, 0, sizeof red);
  red.force = F, red.force_coupling = Fc;
  LBM_TRY(msc_backend_cpu.step(b, relax, &err));
  LBM_TRY(msc_backend_cpu.reduce(b, &red, &err));
  const double vol0 = red.volume_liquid;
  printf("after %ld steps at rest: liquid %.3f cells^3 (x8 = %.2f), force %.4e (x4, attractive +)\n", relax,
         vol0, 8 * vol0, -4 * F[0]);

  /* pull: sphere 0 moves to +x; record the smoothed attractive force and watch the mid-plane */
  const long window = 200, max_steps = (long)ceil(1.5 * s_lian / (2 * v_pull));
  double f_acc = 0, f_first = NAN, s_rupture = NAN, vol_err = 0;
  double f_hist[256], s_hist[256];
  int n_hist = 0;
  long k_acc = 0;
  const double t0 = lbm_test_now();
  sp.velocity[0] = v_pull;
  for (long it = 1; it <= max_steps; it++) {
    sp.center[0] += v_pull;
    LBM_TRY(msc_backend_cpu.set_solids(b, &sol, &err));
    LBM_TRY(msc_backend_cpu.step(b, 1, &err));
    if (it % 10) continue;
    LBM_TRY(msc_backend_cpu.reduce(b, &red, &err));
    REQUIRE(red.finite, "the fields turned NaN at step %ld", it);
    vol_err = fmax(vol_err, fabs(red.volume_liquid - vol0) / vol0);
    f_acc += -4 * F[0];
    k_acc++;
    const double gap = 2 * (sp.center[0] - R);
    if (it % window == 0) {
      const double f = f_acc / (double)k_acc;
      if (isnan(f_first)) f_first = f;
      if (n_hist < 256) f_hist[n_hist] = f, s_hist[n_hist++] = gap;
      f_acc = 0, k_acc = 0;
    }
    /* mid-plane layer x = 0 */
    LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_PHI, phi, &err));
    double phimax = 0;
    for (int z = 0; z < n[2]; z++)
      for (int y = 0; y < n[1]; y++) phimax = fmax(phimax, phi[((size_t)z * n[1] + y) * n[0]]);
    if (it % window == 0)
      printf("step %6ld gap %.3f  force %.4e (%.0f-step mean %.4e)  mid-plane max phi %.3f  dV/V %.1e\n", it,
             gap, -4 * F[0], (double)window, n_hist ? f_hist[n_hist - 1] : NAN, phimax,
             (red.volume_liquid - vol0) / vol0);
    if (phimax < 0.5) {
      s_rupture = gap;
      printf("ruptured at step %ld: gap %.4f cells (force %.3e)\n", it, gap, -4 * F[0]);
      break;
    }
  }
  printf("%.1f s\n", lbm_test_now() - t0);
  REQUIRE(!isnan(s_rupture), "no rupture by gap %.3f (Lian %.3f)", 2 * (sp.center[0] - R), s_lian);
  CHECK_REL(s_rupture, s_lian, 0.10, "rupture distance vs Lian et al. 1993");
  /* force falls with distance: compare the windows up to 2/3 of the rupture gap */
  int falls = 1, used = 0;
  for (int k = 1; k < n_hist; k++) {
    if (s_hist[k] > s0 + (2.0 / 3.0) * (s_rupture - s0)) break;
    used++;
    if (f_hist[k] > f_hist[k - 1]) falls = 0;
  }
  printf("force windows up to 2/3 of the rupture gap: %d, monotone decrease %s (first %.4e, last %.4e)\n",
         used, falls ? "yes" : "no", f_first, n_hist ? f_hist[n_hist - 1] : NAN);
  CHECK(used >= 3 && falls, "the smoothed force does not fall monotonically with the gap");
  CHECK(vol_err < 1e-10, "liquid volume changed by %.3g while the grain moved", vol_err);
  free(phi);
  msc_backend_cpu.destroy(b);
  return msc_check_summary();
}
