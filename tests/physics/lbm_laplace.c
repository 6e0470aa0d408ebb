/* Verification 1 (docs/model.md section 11): Laplace law dp = 2 sigma / R in 3-D, R = 8..24 cells, density
 * ratio 1 and 1000. One octant of the drop is simulated: its centre is the corner where three theta = 90 deg
 * wall faces meet (a 90 deg face is a mirror for phi, and at rest the no-slip wall does not matter). The
 * pressure starts at the Laplace jump of the initial radius, so the run only has to relax spurious modes.
 * R is measured from the liquid volume (V = pi R^3 / 6 in the octant), p_in and p_out are averages over
 * r < R/2 and r > R + 2W. Tolerance 3 % for R >= 12 (issue 3); R = 8 is reported, not checked.
 * W = 5 (the scene default since 2026-12-12): at W = 4 the discrete surface tension is about 6.5 % low, seen
 * at ratio 1 as -3.5 % (R = 12), -4.9 % (16), -5.9 % (24) because a positive diffuse-interface term
 * ~ +0.24 (W/R)^2 is added to it; that fails, and a sigma scaled by the discrete gradient energy (1/0.928)
 * would over-correct R = 12 to +4 %. Measured at W = 5 (docs/model.md 11): ratio 1: +6.1 % (R = 8), +0.5 %
 * (12), -1.7 % (16); ratio 1000: +7.3 %, +1.6 %, -0.5 % (with the link-force option: +10.1 %, +2.7 %, -0.1
 * %). A second, strict-bulk read-out (phi > 0.99 and r < R - W; phi < 0.01 and r > R + W) is printed for
 * comparison. */
#include "check.h"
#include "lbm_setup.h"

/* velocity sets and collision of a case (argv 2..4 of main; default D3Q19 + D3Q7, regularised) */
typedef struct lap_kind {
  msc_lattice_kind hydro, phase;
  msc_collision_kind collision;
} lap_kind;

static double run_case(double R0, double ratio, long steps, const lap_kind *kind, double *umax, int *finite,
                       double *q_bulk) {
  /* LAP_W: the width for measurements at other W (the CI case is W = 5) */
  const double W = getenv("LAP_W") ? atof(getenv("LAP_W")) : 5, sigma = 0.01;
  const int L = (int)ceil(R0) + 12 + 2 * ((int)ceil(W) - 4);
  msc_lattice_params l;
  lbm_test_lat(&l, L, L, L, ratio, 0.1, 0.1, sigma, W, 0.05);
  l.boundary[0] = l.boundary[1] = l.boundary[2] = MSC_BOUNDARY_WALL;
  l.lattice = kind->hydro;
  l.phase_lattice = kind->phase;
  l.collision = kind->collision;
  l.tau_phase = 0.05 / (kind->phase == MSC_LATTICE_D3Q15 ? 1.0 / 3.0 : 0.25) + 0.5; /* same mobility */
  msc_plan p;
  lbm_test_plan(&p, &l, 1, 0);
  msc_error err;
  msc_backend *b;
  LBM_TRY(msc_backend_cpu.create(&l, &p, 0, &b, &err));
  msc_solids s = {0};
  for (int d = 0; d < 3; d++) s.face_contact_angle_deg[d][0] = s.face_contact_angle_deg[d][1] = 90;
  LBM_TRY(msc_backend_cpu.set_solids(b, &s, &err));
  const size_t n = (size_t)L * L * L;
  double *phi = malloc(n * sizeof *phi), *pr = malloc(n * sizeof *pr);
  for (int z = 0; z < L; z++)
    for (int y = 0; y < L; y++)
      for (int x = 0; x < L; x++) {
        const double r = sqrt(pow(x + 0.5, 2) + pow(y + 0.5, 2) + pow(z + 0.5, 2));
        const size_t c = x + (size_t)L * (y + (size_t)L * z);
        phi[c] = lbm_test_profile(R0 - r, W);
        pr[c] = phi[c] * 2 * sigma / R0;
      }
  LBM_TRY(msc_backend_cpu.init_fields(b, phi, pr, &err));
  LBM_TRY(msc_backend_cpu.step(b, steps, &err));
  msc_reduction red = {0};
  LBM_TRY(msc_backend_cpu.reduce(b, &red, &err));
  LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_PRESSURE, pr, &err));
  const double R = cbrt(6 * red.volume_liquid / M_PI);
  double pin = 0, pout = 0, nin = 0, nout = 0, bin = 0, bout = 0, mbin = 0, mbout = 0;
  LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_PHI, phi, &err));
  for (int z = 0; z < L; z++)
    for (int y = 0; y < L; y++)
      for (int x = 0; x < L; x++) {
        const double r = sqrt(pow(x + 0.5, 2) + pow(y + 0.5, 2) + pow(z + 0.5, 2));
        const size_t c = x + (size_t)L * (y + (size_t)L * z);
        if (r < 0.5 * R) pin += pr[c], nin++;
        if (r > R + 2 * W) pout += pr[c], nout++;
        /* second read-out, strict bulk: phi > 0.99 (< 0.01) and more than W from the interface */
        if (phi[c] > 0.99 && r < R - W) bin += pr[c], mbin++;
        if (phi[c] < 0.01 && r > R + W) bout += pr[c], mbout++;
      }
  *q_bulk = (bin / mbin - bout / mbout) * R / (2 * sigma);
  *umax = red.max_speed;
  *finite = red.finite;
  free(phi);
  free(pr);
  msc_backend_cpu.destroy(b);
  return (pin / nin - pout / nout) * R / (2 * sigma); /* dp / (2 sigma / R) */
}

int main(int argc, char **argv) {
  setvbuf(stdout, NULL, _IOLBF, 0); /* progress lines reach the CTest log as they come */
  /* arguments: steps; then optionally hydro lattice (19/27), phase lattice (7/15), collision (mrt/bgk), one
   * density ratio and one radius (issue 3: every selectable set and collision runs a Laplace case) */
  const long steps = argc > 1 ? atol(argv[1]) : 1000;
  lap_kind kind = {MSC_LATTICE_D3Q19, MSC_LATTICE_D3Q7, MSC_COLLISION_MRT};
  if (argc > 2) kind.hydro = atoi(argv[2]) == 27 ? MSC_LATTICE_D3Q27 : MSC_LATTICE_D3Q19;
  if (argc > 3) kind.phase = atoi(argv[3]) == 15 ? MSC_LATTICE_D3Q15 : MSC_LATTICE_D3Q7;
  if (argc > 4) kind.collision = strcmp(argv[4], "bgk") == 0 ? MSC_COLLISION_BGK : MSC_COLLISION_MRT;
  double radii[] = {8, 12, 16, 24}; /* R = 24 (47k cells) only with LAP_R24 set (bench/lbm_sweep.c) */
  int nr = getenv("LAP_R24") ? 4 : 3, r0 = 0;
  double ratios[] = {1, 1000};
  int nq = 2;
  if (argc > 5) ratios[0] = atof(argv[5]), nq = 1;
  if (argc > 6) radii[0] = atof(argv[6]), nr = 1;
  printf("D3Q%d + D3Q%d, %s collision, %ld steps\n", kind.hydro == MSC_LATTICE_D3Q27 ? 27 : 19,
         kind.phase == MSC_LATTICE_D3Q15 ? 15 : 7, kind.collision == MSC_COLLISION_BGK ? "bgk" : "mrt",
         steps);
  for (int j = 0; j < nq; j++)
    for (int i = r0; i < nr; i++) {
      double umax, qb;
      int finite;
      const double t0 = lbm_test_now();
      const double q = run_case(radii[i], ratios[j], steps, &kind, &umax, &finite, &qb);
      printf(
          "laplace ratio %4.0f R %4.1f: dp / (2 sigma/R) = %.4f (error %+.2f %%; strict-bulk read-out %+.2f "
          "%%), max spurious speed %.2e, %.1f s\n",
          ratios[j], radii[i], q, 100 * (q - 1), 100 * (qb - 1), umax, lbm_test_now() - t0);
      CHECK(finite, "non-finite field at ratio %g R %g", ratios[j], radii[i]);
      if (radii[i] >= 12) CHECK(fabs(q - 1) <= 0.03, "ratio %g R %g: dp ratio %.4f", ratios[j], radii[i], q);
    }
  return msc_check_summary();
}
