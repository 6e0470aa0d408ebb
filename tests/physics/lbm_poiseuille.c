/* Verification 3 (docs/model.md section 11): layered two-phase Poiseuille flow, density ratio 1000, dynamic
 * viscosity ratio mu_l/mu_g = 10 and 100. The flow is one-dimensional, so the lattice is 1 x 1 x nz
 * (periodic x, y; walls at z = 0 and z = nz, halfway bounce-back), liquid in the lower half, driven by a
 * uniform force density G along x (a pressure gradient, as the analytic solution assumes) from rest to steady
 * state. Analytic: piecewise parabolas with no slip at the walls, continuous velocity and shear stress at
 * z = nz/2. L2 error sqrt(sum (u - ua)^2 / sum ua^2) <= 2 % (issue 3). Harmonic interpolation of the dynamic
 * viscosity (closest to sharp layers). Also reported: the error of the exact solution with the same diffuse
 * mu(phi(z)) (diffuse_reference: what a perfect scheme would give at this W) and the lattice's error against
 * it (the scheme error). The check runs with the link-force option (density_link_force = 1, docs/model.md
 * 3.1; argument 6 = 0 runs the default F_p + F_mu: 17.3 % / 14.7 % at these sizes, a scheme error that does
 * not shrink with the channel). Measured with the linearised link-force solve (docs/model.md 3.1, 11):
 * 1.48 % / 0.93 %, scheme error 0.44 % / 0.42 %; with the former solve, which left out the O(u F) terms,
 * mu ratio 10 gave 3.64 % (scheme error 4.3 %, growing as tau_l approached 1/2). */
#include "check.h"
#include "lbm_setup.h"

/* u(z) of the sharp two-layer solution: layer 1 (mu1) in 0 < z < h, layer 2 (mu2) in h < z < 2h */
static double analytic(double z, double h, double G, double mu1, double mu2) {
  /* u1 = -G z^2/(2 mu1) + A1 z ; u2 = -G z^2/(2 mu2) + A2 z + B2 ; mu1 A1 = mu2 A2 ; u2(2h) = 0 ; u1(h) =
   * u2(h) */
  /* from mu1 A1 = mu2 A2: A1 = k A2, k = mu2/mu1. u2(2h)=0: B2 = 2 G h^2/mu2 - 2 h A2.
   * u1(h) = u2(h): -G h^2/(2mu1) + k A2 h = -G h^2/(2mu2) + A2 h + 2 G h^2/mu2 - 2 h A2 */
  const double k = mu2 / mu1;
  const double A2 = (G * h * h / (2 * mu1) - G * h * h / (2 * mu2) + 2 * G * h * h / mu2) / (h * (k + 1));
  const double A1 = k * A2, B2 = 2 * G * h * h / mu2 - 2 * h * A2;
  return z <= h ? -G * z * z / (2 * mu1) + A1 * z : -G * z * z / (2 * mu2) + A2 * z + B2;
}

/* The same flow with the diffuse viscosity mu(phi(z)) of the tanh profile, solved exactly (no lattice):
 * the shear stress T(z) = T0 - G z is linear, u(z) = int_0^z T/mu ds, T0 from u(2h) = 0; midpoint
 * quadrature with 4000 points per cell. Separates the diffuse-interface error (this against the sharp
 * solution) from the scheme error (the lattice against this). */
static double mu_of(double phi, double mu_l, double mu_g, msc_viscosity_interp interp) {
  return interp == MSC_VISC_HARMONIC ? 1.0 / ((1.0 - phi) / mu_g + phi / mu_l) : mu_g + phi * (mu_l - mu_g);
}

static void diffuse_reference(int nz, double h, double W, double G, double mu_l, double mu_g,
                              msc_viscosity_interp interp, double *u) {
  const int m = 4000;
  const double ds = 1.0 / m;
  double i0 = 0, i1 = 0;
  for (long k = 0; k < (long)nz * m; k++) {
    const double sm = (k + 0.5) * ds, w = ds / mu_of(lbm_test_profile(h - sm, W), mu_l, mu_g, interp);
    i0 += w;
    i1 += sm * w;
  }
  const double T0 = G * i1 / i0;
  double acc = 0;
  long k = 0;
  for (int z = 0; z < nz; z++) {
    for (; (k + 0.5) * ds < z + 0.5; k++) {
      const double sm = (k + 0.5) * ds;
      acc += (T0 - G * sm) / mu_of(lbm_test_profile(h - sm, W), mu_l, mu_g, interp) * ds;
    }
    u[z] = acc;
  }
}

static double run_case(double visc_ratio, double nu_g, long steps, msc_viscosity_interp interp, int nz,
                       int link, int *finite, double *e_diffuse, double *e_scheme) {
  const double W = 4, ratio = 1000, h = nz / 2.0;
  const double mu_g = nu_g / ratio, mu_l = visc_ratio * mu_g, nu_l = mu_l;
  msc_lattice_params l;
  lbm_test_lat(&l, 1, 1, nz, ratio, nu_l, nu_g, 0.01, W, 0.05);
  l.boundary[2] = MSC_BOUNDARY_WALL;
  l.viscosity_interpolation = interp;
  l.density_link_force = link;
  /* peak speed ~ G h^2 / mu_g / 8 kept near 0.02 */
  const double G = 0.02 * 8 * mu_g / (h * h * 4);
  l.body_force_lat[0] = G;
  msc_plan p;
  lbm_test_plan(&p, &l, 1, 0);
  msc_error err;
  msc_backend *b;
  LBM_TRY(msc_backend_cpu.create(&l, &p, 0, &b, &err));
  msc_solids s = {0};
  for (int d = 0; d < 3; d++) s.face_contact_angle_deg[d][0] = s.face_contact_angle_deg[d][1] = 90;
  LBM_TRY(msc_backend_cpu.set_solids(b, &s, &err));
  double phi[256], u[3 * 256];
  for (int z = 0; z < nz; z++) phi[z] = lbm_test_profile(h - (z + 0.5), W);
  LBM_TRY(msc_backend_cpu.init_fields(b, phi, NULL, &err));
  LBM_TRY(msc_backend_cpu.step(b, steps, &err));
  LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_VELOCITY, u, &err));
  msc_reduction red = {0};
  LBM_TRY(msc_backend_cpu.reduce(b, &red, &err));
  *finite = red.finite;
  double e2 = 0, a2 = 0, d2 = 0, s2 = 0, r2 = 0, ur[256];
  diffuse_reference(nz, h, W, G, mu_l, mu_g, interp, ur);
  for (int z = 0; z < nz; z++) {
    const double ua = analytic(z + 0.5, h, G, mu_l, mu_g);
    e2 += pow(u[3 * z] - ua, 2);
    a2 += ua * ua;
    d2 += pow(ur[z] - ua, 2);
    s2 += pow(u[3 * z] - ur[z], 2);
    r2 += ur[z] * ur[z];
    if (getenv("POIS_ALL") || z % (nz / 4) == 0 || z == nz / 2)
      printf("    z %5.1f u %.6e analytic %.6e diffuse %.6e\n", z + 0.5, u[3 * z], ua, ur[z]);
  }
  msc_backend_cpu.destroy(b);
  *e_diffuse = sqrt(d2 / a2);
  *e_scheme = sqrt(s2 / r2);
  return sqrt(e2 / a2);
}

int main(int argc, char **argv) {
  setvbuf(stdout, NULL, _IOLBF, 0); /* progress lines reach the CTest log as they come */
  /* arguments (0 or absent: the CI default of each case): steps, cells, interpolation, first case, nu_g,
   * link force, last case */
  const long steps_arg = argc > 1 ? atol(argv[1]) : 0;
  const int nz_arg = argc > 2 ? atoi(argv[2]) : 0;
  const msc_viscosity_interp interp = argc > 3 ? (msc_viscosity_interp)atoi(argv[3]) : MSC_VISC_HARMONIC;
  const int first = argc > 4 ? atoi(argv[4]) : 0;
  const double nug_arg = argc > 5 ? atof(argv[5]) : 0;
  /* the density-gradient forces: 1 = the link force (docs/model.md 3.1, what this check verifies), 0 = F_p +
   * F_mu (the backend default) */
  const int link = argc > 6 ? atoi(argv[6]) : 1;
  const int last = argc > 7 ? atoi(argv[7]) : 1; /* last case: CTest runs mu ratio 10 and 100 separately */
  /* Sized so the diffuse-interface error itself (W = 4, harmonic mu) stays well below the 2 % tolerance:
   * it is 3.9 % / 7.9 % at 32 cells, 1.2 % / 2.5 % at 64, 0.4 % / 0.8 % at 128 (mu ratio 10 / 100; computed
   * by diffuse_reference). nu_g = 1 at mu ratio 10 (nu_l = 0.01, tau_l = 0.53), 0.5 at 100 (nu_l = 0.05); the
   * steps are 7 or more e-folding times of the slowest (liquid) mode, 4 h^2 / (pi^2 nu_l). */
  const double ratios[] = {10, 100};
  const int nz_def[] = {64, 128};
  const long steps_def[] = {300000, 250000};
  const double nug_def[] = {1.0, 0.5};
  for (int i = first; i <= last && i < 2; i++) {
    int finite;
    double ed, es;
    const double t0 = lbm_test_now();
    const int nz = nz_arg > 0 ? nz_arg : nz_def[i];
    const long steps = steps_arg > 0 ? steps_arg : steps_def[i];
    const double e =
        run_case(ratios[i], nug_arg > 0 ? nug_arg : nug_def[i], steps, interp, nz, link, &finite, &ed, &es);
    printf(
        "poiseuille mu_l/mu_g %.0f, rho ratio 1000, %d cells, %ld steps: L2 error %.3f %% (diffuse-interface "
        "reference vs sharp %.3f %%, lattice vs diffuse reference %.3f %%) (%.1f s)\n",
        ratios[i], nz, steps, 100 * e, 100 * ed, 100 * es, lbm_test_now() - t0);
    CHECK(finite, "non-finite");
    CHECK(e <= 0.02, "mu ratio %g: L2 error %.4f", ratios[i], e);
  }
  return msc_check_summary();
}
