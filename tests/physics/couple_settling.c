/* Coupled LBM-DEM: a free sphere settling in one fluid (DESIGN section 7 item 8). A sphere of radius R in a
 * periodic cube of side L is a simple cubic array of settling spheres at solid fraction c = 4/3 pi R^3 / L^3.
 * Its terminal drag F = 6 pi mu R U / K(c) (Hasimoto 1959; series of Sangani & Acrivos 1982, simple cubic):
 *   K(c) = 1 - 1.7601 c^(1/3) + c - 1.5593 c^2 + 3.9799 c^(8/3) - 3.0734 c^(10/3),
 * U the speed of the sphere relative to the mean fluid velocity. The scene is the periodic cell with zero net
 * force: the sphere carries its weight m g (DEM gravity) and the buoyancy -rho V g (external force), and the
 * fluid a uniform force density -(m - rho V) g / V_fluid (the mean pressure gradient that carries the array).
 * Each lattice step: fluid force and torque by momentum exchange -> one DEM step -> the moved sphere back to
 * the lattice (refill of uncovered cells, booking of covered ones). Lattice units (dx = dt = rho = 1).
 *
 * Tolerance 5 %: at R = 5 cells the staircase sphere's hydrodynamic radius differs from R by a fraction of a
 * cell (Ladd 1994: |a_h - R| < 0.3 cells for tau near 1 with halfway bounce-back), i.e. <= 6 % in a/K(c)
 * at c = 0.008 (d ln(a/K) / d ln a = 1 + 1.76 c^(1/3) / K = 1.5); the sphere moves over several cells, so
 * the voxel shape averages out. Re = 2 R U / nu ~ 0.05 keeps the inertial (Oseen) correction below 1 %. The
 * ambiguity of the mean fluid velocity (fluid average or cell average) is a factor 1 - c (0.8 %). Further
 * checks: the sphere stays on its axis (no lateral drift > 1 % of the settling), and the net momentum of
 * fluid + sphere stays ~0 (the coupling exchanges momentum without creating it; 2 % of the sphere's). */
#include <stdbool.h>

#include "check.h"
#include "dem_common.h"
#include "lbm_setup.h"

static double hasimoto_k(double c) {
  const double c13 = cbrt(c);
  return 1 - 1.7601 * c13 + c - 1.5593 * c * c + 3.9799 * pow(c13, 8) - 3.0734 * pow(c13, 10);
}

/* usage: couple_settling [drag|reported] [L R tau steps U_target] */
int main(int argc, char **argv) {
  const bool reported = argc > 1 && strcmp(argv[1], "reported") == 0;
  const int L = argc > 2 ? atoi(argv[2]) : 40;
  const double R = argc > 3 ? atof(argv[3]) : 5.0;
  const double tau = argc > 4 ? atof(argv[4]) : 1.0;
  const long steps = argc > 5 ? atol(argv[5]) : 1000;
  const double U_target = argc > 6 ? atof(argv[6]) : 0.002; /* cells/step, sets g */
  const double rho_s = 2.0, nu = (tau - 0.5) / 3.0, mu = nu;
  const double V = 4.0 / 3.0 * M_PI * R * R * R, c = V / ((double)L * L * L), K = hasimoto_k(c);
  const double m = rho_s * V;
  const double F_drive = 6 * M_PI * mu * R * U_target / K, g = F_drive / (m - V);
  printf("L %d R %.2f tau %.3f (nu %.4f) c %.5f K(c) %.4f rho_s %.1f g %.4g, %ld steps, target U %.4g "
         "(Re %.3f)\n",
         L, R, tau, nu, c, K, rho_s, g, steps, U_target, 2 * R * U_target / nu);

  msc_lattice_params l;
  lbm_test_lat(&l, L, L, L, 1, nu, nu, 0.01, 4, 0.05);
  l.n_fluids = 1;
  size_t n_fluid_est = (size_t)L * L * L - (size_t)llround(V);
  l.body_force_lat[2] = F_drive / (double)n_fluid_est; /* the sphere falls to -z, the fluid is pushed to +z */
  msc_plan p;
  lbm_test_plan(&p, &l, 0, 1);
  msc_error err;
  msc_backend *b;
  LBM_TRY(msc_backend_cpu.create(&l, &p, 0, &b, &err));

  /* the DEM in lattice units: one grain, no contacts, gravity g, periodic */
  msc_scene s;
  dem_scene(&s, L, MSC_BOUNDARY_PERIODIC);
  msc_material mat = dem_quartz();
  mat.density = rho_s;
  mat.young_modulus = 1e3; /* no contacts: only the DEM's critical step would see it */
  s.default_material = mat;
  const double x0 = 0.5 * L + 0.3, y0 = 0.5 * L + 0.1, z0 = 0.5 * L + 0.2; /* off the cell lattice */
  msc_grain gr = dem_grain(x0, y0, z0, R, &mat);
  s.grains = &gr;
  s.n_grains = 1;
  s.gravity[2] = -g;
  msc_dem *d = NULL;
  TRY(msc_dem_create(&s, &d, &err) == 0, "dem: %s", err.message);

  msc_solid_sphere sp = {{x0, y0, z0}, R, {0, 0, 0}, {0, 0, 0}, 90};
  msc_solids sol = {0};
  sol.spheres = &sp;
  sol.n_spheres = 1;
  LBM_TRY(msc_backend_cpu.set_solids(b, &sol, &err));
  LBM_TRY(msc_backend_cpu.init_fields(b, NULL, NULL, &err));

  double F[3], T[3], Fc[3], Tc[3], fext[3], text[3];
  msc_reduction red = {0};
  red.force = F, red.torque = T, red.force_coupling = Fc, red.torque_coupling = Tc;
  const size_t n = (size_t)L * L * L;
  double *u = malloc(3 * n * sizeof *u), *solid = malloc(n * sizeof *solid);
  REQUIRE(u && solid, "out of memory");
  const long avg_from = steps * 2 / 3;
  double sum_U = 0, sum_F = 0, sum_Fc = 0, sum_uf = 0, max_lat = 0, p_first = NAN, p_last = NAN;
  long it_first = 0, it_last = 0;
  long n_avg = 0;
  const double t0 = lbm_test_now();
  for (long it = 0; it < steps; it++) {
    LBM_TRY(msc_backend_cpu.step(b, 1, &err));
    LBM_TRY(msc_backend_cpu.reduce(b, &red, &err));
    for (int a = 0; a < 3; a++) {
      fext[a] = Fc[a] - (a == 2 ? -g * V : 0.0); /* fluid force + buoyancy (+ rho V g along +z) */
      text[a] = Tc[a];
    }
    TRY(msc_dem_step(d, 1.0, fext, text, &err) == 0, "dem step: %s", err.message);
    const double *xp = msc_dem_positions(d), *vp = msc_dem_velocities(d), *wp = msc_dem_angular_velocities(d);
    for (int a = 0; a < 3; a++) {
      sp.center[a] = xp[a];
      sp.velocity[a] = vp[a];
      sp.angular_velocity[a] = wp[a];
    }
    LBM_TRY(msc_backend_cpu.set_solids(b, &sol, &err));
    if (it % 10 == 9) {
      LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_VELOCITY, u, &err));
      LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_SOLID, solid, &err));
      double uf[3] = {0, 0, 0};
      size_t nf = 0;
      for (size_t k = 0; k < n; k++) {
        if (solid[k] > 0.5) continue;
        for (int a = 0; a < 3; a++) uf[a] += u[3 * k + a];
        nf++;
      }
      for (int a = 0; a < 3; a++) uf[a] /= (double)nf;
      /* net momentum of fluid + sphere relative to the sphere's */
      const double pz = uf[2] * (double)nf + m * vp[2];
      if (it >= avg_from && isnan(p_first)) p_first = pz, it_first = it;
      p_last = pz, it_last = it;
      if (it % 100 == 99)
        printf("step %5ld  z %.4f  U_z %.6f  fluid mean u_z %.3e  F_z %.5f (drive %.5f)  net momentum %.2e\n",
               it + 1, xp[2], vp[2], uf[2], F[2], F_drive, pz);
      if (it >= avg_from) {
        sum_U += vp[2];
        sum_uf += uf[2];
        sum_F += F[2];
        sum_Fc += Fc[2];
        n_avg++;
        max_lat = fmax(max_lat, fmax(fabs(xp[0] - x0), fabs(xp[1] - y0)));
      }
    }
  }
  const double wall = lbm_test_now() - t0;
  const double U = sum_U / n_avg, uf = sum_uf / n_avg, Fz = sum_F / n_avg, Fcz = sum_Fc / n_avg,
               Urel = uf - U;
  const double p_rate = (p_last - p_first) / (double)(it_last - it_first);
  const double drag_pred = 6 * M_PI * mu * R * Urel / K;
  const double zdrop = z0 - msc_dem_positions(d)[2];
  printf(
      "averaged over the last third (%ld samples): U %.6g, fluid mean %.4g, U_rel %.6g cells/step (Re %.4f), "
      "coupling force %.6g, reported force %.6g, drive %.6g; net momentum drift %.3g per step\n",
      n_avg, U, uf, Urel, 2 * R * Urel / nu, Fcz, Fz, F_drive, p_rate);
  printf("settled %.3f cells; lateral drift %.2e cells; %ld steps in %.1f s (%.2f MLUPS)\n", zdrop, max_lat,
         steps, wall, (double)steps * (double)n / wall * 1e-6);
  if (reported) {
    /* the force the observables report (extrapolated to the wall point) should be the drag too: 5 % */
    CHECK_REL(Fz, Fcz, 0.05, "reported fluid force vs the coupling force");
  } else {
    CHECK_REL(Fcz, F_drive, 0.02, "terminal: coupling force balances the drive"); /* still relaxing: 2 % */
    CHECK_REL(F_drive, drag_pred, 0.05, "drag vs Hasimoto/Sangani-Acrivos");
    CHECK_REL(Urel, F_drive * K / (6 * M_PI * mu * R), 0.05, "terminal velocity vs Hasimoto");
    CHECK(max_lat < 0.01 * zdrop, "lateral drift %.3g cells for %.3g cells settled", max_lat, zdrop);
    /* the coupling neither creates nor destroys momentum beyond 1 % of the force it exchanges (covered and
     * uncovered cells are the remaining source) */
    CHECK(fabs(p_rate) < 0.01 * F_drive, "net momentum drifts by %.3g per step (drive %.3g)", p_rate,
          F_drive);
  }
  free(u);
  free(solid);
  msc_dem_destroy(d);
  msc_backend_cpu.destroy(b);
  return msc_check_summary();
}
