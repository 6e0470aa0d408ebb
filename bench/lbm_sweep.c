/* Error against run time (issue 3 benchmark, DESIGN section 7): Laplace law (octant drop, density ratio
 * 1000) and a quasi-2D sessile drop (theta = 60 deg, density ratio 1000) over a sweep of resolutions.
 * Prints one table row per run: case, resolution, steps, wall time, error. Usage: lbm_sweep [out.csv] */
#include "lbm_setup.h"

static double laplace(double R0, long steps, double *secs) {
  const double W = 4, sigma = 0.01;
  const int L = (int)ceil(R0) + 12;
  msc_lattice_params l;
  lbm_test_lat(&l, L, L, L, 1000, 0.1, 0.1, sigma, W, 0.05);
  l.boundary[0] = l.boundary[1] = l.boundary[2] = MSC_BOUNDARY_WALL;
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
  for (size_t c = 0; c < n; c++) {
    const int x = c % L, y = (c / L) % L, z = c / ((size_t)L * L);
    const double r = sqrt(pow(x + 0.5, 2) + pow(y + 0.5, 2) + pow(z + 0.5, 2));
    phi[c] = lbm_test_profile(R0 - r, W);
    pr[c] = phi[c] * 2 * sigma / R0;
  }
  const double t0 = lbm_test_now();
  LBM_TRY(msc_backend_cpu.init_fields(b, phi, pr, &err));
  LBM_TRY(msc_backend_cpu.step(b, steps, &err));
  *secs = lbm_test_now() - t0;
  msc_reduction red = {0};
  LBM_TRY(msc_backend_cpu.reduce(b, &red, &err));
  LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_PRESSURE, pr, &err));
  const double R = cbrt(6 * red.volume_liquid / M_PI);
  double pin = 0, pout = 0, nin = 0, nout = 0;
  for (size_t c = 0; c < n; c++) {
    const int x = c % L, y = (c / L) % L, z = c / ((size_t)L * L);
    const double r = sqrt(pow(x + 0.5, 2) + pow(y + 0.5, 2) + pow(z + 0.5, 2));
    if (r < 0.5 * R) pin += pr[c], nin++;
    if (r > R + 2 * W) pout += pr[c], nout++;
  }
  free(phi);
  free(pr);
  msc_backend_cpu.destroy(b);
  return fabs((pin / nin - pout / nout) * R / (2 * sigma) - 1);
}

typedef struct cap_filter {
  double zmin;
} cap_filter;
static int keep_above(const double *x, void *user) {
  return x[2] > ((cap_filter *)user)->zmin;
}

static double sessile(double Rh, long steps, double *secs) {
  const double W = 4, theta = 60, area = M_PI * Rh * Rh / 2;
  const int nx = (int)ceil(6.5 * Rh), nz = (int)ceil(2 * Rh);
  msc_lattice_params l;
  lbm_test_lat(&l, nx, 1, nz, 1000, 0.1, 0.1, 0.02, W, 0.1);
  l.boundary[2] = MSC_BOUNDARY_WALL;
  msc_plan p;
  lbm_test_plan(&p, &l, 1, 0);
  msc_error err;
  msc_backend *b;
  LBM_TRY(msc_backend_cpu.create(&l, &p, 0, &b, &err));
  msc_solids s = {0};
  for (int d = 0; d < 3; d++) s.face_contact_angle_deg[d][0] = s.face_contact_angle_deg[d][1] = 90;
  s.face_contact_angle_deg[2][0] = theta;
  LBM_TRY(msc_backend_cpu.set_solids(b, &s, &err));
  const double t0a = 70 * M_PI / 180;
  const double R0 = sqrt(area / (t0a - sin(t0a) * cos(t0a))), zc = -R0 * cos(t0a);
  const size_t n = (size_t)nx * nz;
  double *phi = malloc(n * sizeof *phi);
  for (int z = 0; z < nz; z++)
    for (int x = 0; x < nx; x++)
      phi[x + (size_t)nx * z] =
          lbm_test_profile(R0 - sqrt(pow(x + 0.5 - nx / 2.0, 2) + pow(z + 0.5 - zc, 2)), W);
  const double t0 = lbm_test_now();
  LBM_TRY(msc_backend_cpu.init_fields(b, phi, NULL, &err));
  LBM_TRY(msc_backend_cpu.step(b, steps, &err));
  *secs = lbm_test_now() - t0;
  LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_PHI, phi, &err));
  lbm_points pts = {0};
  cap_filter f = {3.0};
  lbm_interface_points(phi, NULL, l.n, keep_above, &f, &pts);
  double c[3];
  const double R = lbm_fit_sphere(&pts, 2, c);
  free(pts.p);
  free(phi);
  msc_backend_cpu.destroy(b);
  const double th = 2 * atan2(c[2] + R, sqrt(fmax(R * R - c[2] * c[2], 0))) * 180 / M_PI;
  return fabs(th - theta);
}

int main(int argc, char **argv) {
  if (argc > 1 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
    printf(
        "usage: lbm_sweep [out.csv]\n"
        "Error against run time of the Laplace drop and the quasi-2-D sessile drop over resolutions (CPU\n"
        "backend, density ratio 1000); prints a markdown table, and the rows as CSV to out.csv if given.\n");
    return 0;
  }
  FILE *csv = argc > 1 ? fopen(argv[1], "w") : NULL;
  if (csv) fprintf(csv, "case,resolution,steps,seconds,error\n");
  printf("| case | resolution (cells) | steps | wall s | error |\n|---|---|---|---|---|\n");
  const double lr[] = {8, 12, 16, 24};
  for (int i = 0; i < 4; i++) {
    double secs;
    const long steps = (long)(100 * lr[i]);
    const double e = laplace(lr[i], steps, &secs);
    printf("| laplace ratio 1000 | R = %.0f | %ld | %.2f | %.2f %% |\n", lr[i], steps, secs, 100 * e);
    if (csv) fprintf(csv, "laplace,%g,%ld,%g,%g\n", lr[i], steps, secs, 100 * e);
    fflush(stdout);
  }
  const double sr[] = {8, 12, 16, 24};
  for (int i = 0; i < 4; i++) {
    double secs;
    const long steps = (long)(250 * sr[i]);
    const double e = sessile(sr[i], steps, &secs);
    printf("| sessile 60 deg (2-D) | R0 = %.0f | %ld | %.2f | %.2f deg |\n", sr[i], steps, secs, e);
    if (csv) fprintf(csv, "sessile,%g,%ld,%g,%g\n", sr[i], steps, secs, e);
    fflush(stdout);
  }
  if (csv) fclose(csv);
  return 0;
}
