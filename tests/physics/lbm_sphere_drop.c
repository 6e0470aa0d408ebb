/* Verification 4 (docs/model.md section 11): a drop resting on a fixed sphere (curved, staircase wetting),
 * theta = 30, 90, 150 degrees. One quarter of the axisymmetric scene is simulated: the sphere's centre lies
 * on the edge x = y = 0 where two theta = 90 deg wall faces meet; a 90 deg face is a mirror for phi (ghost =
 * first cell), and at equilibrium the no-slip wall does not matter. The angle comes from a sphere fitted to
 * the phi = 1/2 points more than 3 cells from the solid (outside the contact-line band, ~W), and the
 * two-sphere geometry cos(theta) = (Rs^2 + Rd^2 - D^2) / (2 Rs Rd). Tolerance +-4 deg (issue 3): the sphere
 * of radius 8 cells is a staircase, and the normal used by the wetting ghost is the analytic one. The 150 deg
 * case does NOT pass: its contact circle (R_s R_d sin(theta) / D = 2.1 cells at R = 8, 3.1 at 12) is below
 * the interface width and the drop climbs off (R = 12 measured: 158.6 deg and drifting after 13,500 steps, ~4
 * times the physics budget); docs/model.md 11. The 150 deg check is therefore the flat-interface
 * form, tests/physics/lbm_sphere_interface.c (contact circle R_s sin(theta) = 6 cells at R_s = 12); this test
 * keeps the drop at 150 deg as known_defect (lbm_sphere_drop_150) and runs larger drops on a GPU
 * (SPHERE_BACKEND=cuda, R >= 24: contact circle >= 6.2 cells). Arguments: steps, ratio, first, last case, nz
 * (0: 4 R + 12), R, number of read-outs (default 4). */
#include "check.h"
#include "lbm_setup.h"

typedef struct far_filter {
  double c[3], r;
} far_filter;

static int keep_far(const double *x, void *user) {
  const far_filter *f = user;
  const double d = sqrt(pow(x[0] - f->c[0], 2) + pow(x[1] - f->c[1], 2) + pow(x[2] - f->c[2], 2));
  return d > f->r;
}

static double run_case(const msc_backend_ops *ops, double theta_deg, long steps, int readouts, double ratio,
                       int nz, double R, int *finite) {
  /* R = 8: 18 x 18 x 44 cells */
  const int nx = (int)R + 10, ny = nx;
  const double W = 4, Rs = R, Rd0 = R, zs = R + 4;
  msc_lattice_params l;
  lbm_test_lat(&l, nx, ny, nz, ratio, 0.1, 0.1, 0.02, W, 0.1);
  l.boundary[0] = l.boundary[1] = l.boundary[2] = MSC_BOUNDARY_WALL;
  msc_plan p;
  lbm_test_plan(&p, &l, 1, 1);
  msc_error err;
  msc_backend *b;
  LBM_TRY(ops->create(&l, &p, 0, &b, &err));
  msc_solid_sphere sp = {{0, 0, zs}, Rs, {0, 0, 0}, {0, 0, 0}, theta_deg};
  msc_solids s = {0};
  s.spheres = &sp;
  s.n_spheres = 1;
  for (int d = 0; d < 3; d++) s.face_contact_angle_deg[d][0] = s.face_contact_angle_deg[d][1] = 90;
  LBM_TRY(ops->set_solids(b, &s, &err));
  /* the drop starts as a sphere cutting the solid at theta0 = theta -+ 10 deg:
   * D^2 = Rs^2 + Rd^2 - 2 Rs Rd cos(theta0) */
  const double t0 = (theta_deg + (theta_deg < 90 ? 10 : theta_deg > 90 ? -10 : 0)) * M_PI / 180;
  const double zd = sp.center[2] + sqrt(Rs * Rs + Rd0 * Rd0 - 2 * Rs * Rd0 * cos(t0));
  const size_t n = (size_t)nx * ny * nz;
  double *phi = malloc(n * sizeof *phi), *solid = malloc(n * sizeof *solid);
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        const double r = sqrt(pow(x + 0.5, 2) + pow(y + 0.5, 2) + pow(z + 0.5 - zd, 2));
        phi[x + (size_t)nx * (y + (size_t)ny * z)] = lbm_test_profile(Rd0 - r, W);
      }
  LBM_TRY(ops->init_fields(b, phi, NULL, &err));
  LBM_TRY(ops->fetch_field(b, MSC_FIELD_SOLID, solid, &err));
  double th = 0;
  const long chunk = steps / readouts;
  for (long k = 0; k + chunk <= steps; k += chunk) {
    LBM_TRY(ops->step(b, chunk, &err));
    LBM_TRY(ops->fetch_field(b, MSC_FIELD_PHI, phi, &err));
    lbm_points pts = {0};
    far_filter f = {{0, 0, zs}, Rs + 3};
    lbm_interface_points(phi, solid, l.n, keep_far, &f, &pts);
    /* mirror the quarter into the full circle so the fit sees the whole cap */
    const size_t m = pts.n;
    for (size_t i = 0; i < m; i++) {
      const double *q = pts.p + 3 * i;
      const double x = q[0], y = q[1], z = q[2];
      lbm_points_add(&pts, -x, y, z);
      lbm_points_add(&pts, x, -y, z);
      lbm_points_add(&pts, -x, -y, z);
    }
    double c[3];
    const double Rd = lbm_fit_sphere(&pts, 3, c);
    free(pts.p);
    const double D = sqrt(pow(c[0], 2) + pow(c[1], 2) + pow(c[2] - zs, 2));
    th = acos((Rs * Rs + Rd * Rd - D * D) / (2 * Rs * Rd)) * 180 / M_PI;
    printf("  theta %5.1f step %6ld: drop radius %.2f, centre distance %.2f -> angle %.2f\n", theta_deg,
           k + chunk, Rd, D, th);
  }
  msc_reduction red = {0};
  double force[3], fp[3], fv[3], tq[3];
  red.force = force, red.force_pressure = fp, red.force_viscous = fv, red.torque = tq;
  LBM_TRY(ops->reduce(b, &red, &err));
  *finite = red.finite;
  printf("  theta %5.1f: max spurious speed %.3e, quarter-sphere force z %.4g (pressure %.4g)\n", theta_deg,
         red.max_speed, force[2], fp[2]);
  free(phi);
  free(solid);
  ops->destroy(b);
  return th;
}

int main(int argc, char **argv) {
  setvbuf(stdout, NULL, _IOLBF, 0); /* progress lines reach the CTest log as they come */
  const long steps = argc > 1 ? atol(argv[1]) : 6000;
  const double ratio = argc > 2 ? atof(argv[2]) : 1000;
  const double angles[] = {30, 90, 150};
  const int first = argc > 3 ? atoi(argv[3]) : 0, last = argc > 4 ? atoi(argv[4]) : 2;
  const double R = argc > 6 ? atof(argv[6]) : 8;
  const int nz = argc > 5 && atoi(argv[5]) > 0 ? atoi(argv[5]) : 4 * (int)R + 12;
  const int readouts = argc > 7 && atoi(argv[7]) > 0 ? atoi(argv[7]) : 4;
  /* SPHERE_BACKEND=cuda: the same case on the CUDA backend (the large drops of docs/model.md 11) */
  const char *which = getenv("SPHERE_BACKEND");
  const msc_backend_ops *ops = &msc_backend_cpu;
  if (which && strcmp(which, "cuda") == 0) {
    if (!msc_backend_cuda()) {
      printf("SPHERE_BACKEND=cuda but this build has no CUDA backend\n");
      return 77;
    }
    ops = msc_backend_cuda();
  }
  for (int i = first; i <= last; i++) {
    int finite = 0;
    const double t0 = lbm_test_now();
    const double th = run_case(ops, angles[i], steps, readouts, ratio, nz, R, &finite);
    printf("sphere drop theta %.0f: measured %.2f deg, error %+.2f deg, %.1f s\n", angles[i], th,
           th - angles[i], lbm_test_now() - t0);
    CHECK(finite, "theta %.0f: non-finite field", angles[i]);
    CHECK(fabs(th - angles[i]) <= 4.0, "theta %.0f: measured %.2f", angles[i], th);
  }
  return msc_check_summary();
}
