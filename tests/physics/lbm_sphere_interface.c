/* Verification 4, resolvable form (docs/model.md section 11): a sphere (3-D) or a cylinder (quasi-2-D) held
 * at a flat liquid-gas interface, theta = 30, 90, 150 degrees (cylinder: also 60 and 120).
 * Why this form is the 150 deg check: a flat interface at the height z_s + R_s cos(theta) is an exact
 * equilibrium and its contact circle a = R_s sin(theta) is the largest any drop can make on that sphere
 * (6 cells = 1.5 W at R_s = 12), whereas the R = 8 drop of lbm_sphere_drop has a 2.1-cell contact circle at
 * 150 deg, below the interface width, and climbs off (kept there as known_defect).
 * Scene: liquid below, gas above, in a closed box with 90 deg walls, rho_l / rho_g = 1000, W = 4. 3-D: one
 * quarter (22 x 22 x 36 at R_s = 12), the sphere's centre on the edge x = y = 0 where two 90 deg faces
 * (mirrors for phi) meet. 2-D: one cell thick and periodic in y, a sphere centred at y = 1/2 is a cylinder
 * (the minimum image makes the y offset zero), centre on the x = 0 face. The interface starts flat at the
 * height of another angle, z_s + R_s cos(theta0), theta0 = theta - 10 and theta + 10 deg (two runs), so the
 * contact line has to move, from either side; the liquid volume is conserved, so the far interface stays near
 * its start and the meniscus bends until the contact angle is reached. Estimator: the phi = 1/2 points
 * farther than R_s + 4 cells from the centre (outside the diffuse contact-line band, ~W) are fitted with the
 * equilibrium meniscus shape, which is extrapolated to the solid: 2-D: a circle arc (zero gravity: constant
 * curvature), algebraic form A (x^2 + z^2) + D x + z + F = 0, exact also for the flat limit A = 0; 3-D: the
 * small-slope constant-mean-curvature profile of an axisymmetric meniscus, z = c0 + c1 ln r + c2 r^2, plus
 * the first harmonics the square cell allows, (c3 r^4 + c4 r^-4) cos 4 phi (azimuthal mean 0); the slopes
 * stay below 8 deg, so the small-slope form errs by ~ slope^2 = 2 % of psi (~0.15 deg). The azimuthal-mean
 * profile meets the solid circle at r_c (polar angle alpha from +z); with the meniscus slope psi =
 * atan(dz/dr) there, the angle through the liquid is theta = alpha + psi (cos theta = n_s.n_lg, n_s out of
 * the solid, n_lg into the gas). alpha alone says where the contact line settled (z_c = z_s + R_s cos alpha;
 * it is not z_s + R_s cos theta, since the volume is that of the start). Moving the band edge from 2 to 6
 * cells changes the 2-D angles by < 0.5 deg. Tolerance +-4 deg (issue 3): the plane wall gives the angle
 * within 2.5 deg (lbm_sessile); the rest is the staircase of the sphere: the contact line stops within a band
 * of positions whose angles differ by up to 5.5 deg between the two starts at 90 deg (measured: 87.9 / 93.2
 * deg in 3-D, 87.9 / 93.4 deg in 2-D at R = 12, docs/model.md 6.3), and 150 deg reads +3 deg from both sides.
 * The band does not shrink with R: the cylinder at R = 24 reads 86.4 / 94.3 deg at 90 deg (known_defect
 * lbm_sphere_interface_2d_r24, docs/stability.md Owed 18). Also checked: the read-out has settled (the last
 * two of four read-outs within 1 deg), and the estimator itself on synthetic tanh fields of known angle
 * (within 0.5 deg). Arguments: dims (2 or 3), steps, first, last case (indices into the angle list of dims),
 * R_s, band (cells), density ratio, start offset theta0 - theta (deg; default both -10 and +10).
 * SPHERE_BACKEND=cuda runs the cases on the CUDA backend. */
#include "check.h"
#include "lbm_setup.h"

#define MAX_FIT 5

/* least squares: rows of basis values, normal equations solved by Gauss-Jordan with partial pivoting */
typedef struct lsq {
  int m;
  double A[MAX_FIT][MAX_FIT + 1];
} lsq;

static void lsq_add(lsq *s, const double *row, double target) {
  for (int r = 0; r < s->m; r++) {
    for (int c = 0; c < s->m; c++) s->A[r][c] += row[r] * row[c];
    s->A[r][s->m] += row[r] * target;
  }
}

static int lsq_solve(lsq *s, double *sol) {
  const int m = s->m;
  for (int col = 0; col < m; col++) {
    int piv = col;
    for (int r = col + 1; r < m; r++)
      if (fabs(s->A[r][col]) > fabs(s->A[piv][col])) piv = r;
    if (fabs(s->A[piv][col]) < 1e-300) return -1;
    for (int c = 0; c <= m; c++) {
      const double t = s->A[col][c];
      s->A[col][c] = s->A[piv][c];
      s->A[piv][c] = t;
    }
    for (int r = 0; r < m; r++) {
      if (r == col) continue;
      const double f = s->A[r][col] / s->A[col][col];
      for (int c = col; c <= m; c++) s->A[r][c] -= f * s->A[col][c];
    }
  }
  for (int r = 0; r < m; r++) sol[r] = s->A[r][m] / s->A[r][r];
  return 0;
}

/* the fitted meniscus, z measured from the solid's centre, r the distance from its axis */
typedef struct meniscus {
  int dims;
  double c[MAX_FIT];
  double L; /* length scale of the 3-D basis (cells) */
} meniscus;

/* 3-D basis at (r, cos 4 phi) */
static void basis3(double r, double c4, double L, double *row) {
  const double s = r / L, s4 = s * s * s * s;
  row[0] = 1, row[1] = log(s), row[2] = s * s, row[3] = s4 * c4, row[4] = c4 / s4;
}

/* azimuthal mean height and slope of the meniscus at r; returns 0 when the profile is defined there */
static int meniscus_at(const meniscus *mf, double r, double *z, double *dzdr) {
  if (mf->dims == 3) {
    const double s = r / mf->L;
    *z = mf->c[0] + mf->c[1] * log(s) + mf->c[2] * s * s;
    *dzdr = mf->c[1] / r + 2 * mf->c[2] * r / (mf->L * mf->L);
    return 0;
  }
  const double A = mf->c[0], D = mf->c[1], F = mf->c[2];
  const double q = A * r * r + D * r + F, disc = 1 - 4 * A * q;
  if (disc < 0) return -1;
  *z = -2 * q / (1 + sqrt(disc)); /* the root that tends to -q as A -> 0 */
  *dzdr = -(2 * A * r + D) / (2 * A * *z + 1);
  return 0;
}

typedef struct readout {
  double theta, alpha, psi, zc, rms, alpha_wall;
  size_t n;
} readout;

/* fit the meniscus to the phi = 1/2 points outside the band and intersect it with the solid circle */
static readout measure(const double *phi, const double *solid, const int n[3], int dims, double zs, double Rs,
                       double exclude) {
  readout o = {NAN, NAN, NAN, NAN, NAN, NAN, 0};
  lbm_points pts = {0};
  lbm_interface_points(phi, solid, n, NULL, NULL, &pts);
  meniscus mf = {dims, {0}, n[0]};
  lsq s = {dims == 3 ? 5 : 3, {{0}}};
  double wall_sum = 0;
  size_t wall_n = 0;
  for (int pass = 0; pass < 2; pass++) {
    double ss = 0;
    for (size_t i = 0; i < pts.n; i++) {
      const double *q = pts.p + 3 * i;
      const double x = q[0], y = dims == 3 ? q[1] : 0, z = q[2] - zs;
      const double r = sqrt(x * x + y * y), dist = sqrt(r * r + z * z);
      if (pass == 0 && dist < Rs + 1.5) { /* contact line read straight from phi next to the wall (info) */
        wall_sum += atan2(r, z);
        wall_n++;
      }
      if (dist <= Rs + exclude) continue;
      double row[MAX_FIT], target;
      if (dims == 3) {
        const double c4 = r > 0 ? cos(4 * atan2(y, x)) : 1;
        basis3(r, c4, mf.L, row);
        target = z;
      } else {
        row[0] = x * x + z * z, row[1] = x, row[2] = 1;
        target = -z;
      }
      if (pass == 0) {
        lsq_add(&s, row, target);
        o.n++;
        continue;
      }
      double pred = 0;
      for (int k = 0; k < s.m; k++) pred += row[k] * mf.c[k];
      ss += (pred - target) * (pred - target);
    }
    if (pass == 0 && (o.n < 10 || lsq_solve(&s, mf.c) != 0)) break;
    if (pass == 1) o.rms = sqrt(ss / o.n);
  }
  free(pts.p);
  if (wall_n) o.alpha_wall = wall_sum / wall_n * 180 / M_PI;
  if (!(o.rms >= 0)) return o;
  /* the largest r < R_s where the profile enters the solid circle: g(r) = r^2 + z(r)^2 - R_s^2 changes sign
   */
  double z, dz, hi = Rs, lo = -1;
  for (double r = Rs; r > 0.05; r -= 0.005) {
    if (meniscus_at(&mf, r, &z, &dz) != 0) break;
    if (r * r + z * z < Rs * Rs) {
      lo = r;
      break;
    }
    hi = r;
  }
  if (lo < 0) return o;
  for (int it = 0; it < 60; it++) {
    const double mid = 0.5 * (lo + hi);
    if (meniscus_at(&mf, mid, &z, &dz) != 0) return o;
    if (mid * mid + z * z < Rs * Rs)
      lo = mid;
    else
      hi = mid;
  }
  const double rc = 0.5 * (lo + hi);
  if (meniscus_at(&mf, rc, &z, &dz) != 0) return o;
  o.zc = z;
  o.alpha = atan2(rc, z) * 180 / M_PI;
  o.psi = atan(dz) * 180 / M_PI;
  o.theta = o.alpha + o.psi;
  return o;
}

/* The estimator on a phi field whose angle is known, before any run: a tanh interface (W = 4), flat (Ra = 0)
 * or (2-D) a circle arc of radius |Ra| meeting the wall x = nx at 90 deg, centre above (Ra > 0) or below
 * (Ra < 0), crossing the solid circle at the polar angle alpha0; liquid below. The expected angle comes from
 * the normals at the crossing, cos theta = n_s.n_lg, not from alpha + psi. Returns estimate - expected (deg).
 */
static double estimator_error(int dims, double Rs, double alpha0_deg, double Ra, double *expected) {
  const double W = 4, gap = 5, zs = Rs + gap;
  const int nx = dims == 3 ? (int)Rs + 10 : 3 * (int)Rs, ny = dims == 3 ? nx : 1;
  const int n[3] = {nx, ny, (int)(2 * Rs + 2 * gap + 2)};
  const double a0 = alpha0_deg * M_PI / 180, px = Rs * sin(a0), pz = Rs * cos(a0); /* crossing, from centre */
  const double ra = fabs(Ra), up = Ra > 0 ? 1 : -1;
  /* arc centre (nx, zc) through (px, pz): (px - nx)^2 + (pz - zc)^2 = Ra^2 */
  const double zc = ra > 0 ? pz + up * sqrt(ra * ra - (px - nx) * (px - nx)) : 0;
  const size_t cells = (size_t)n[0] * n[1] * n[2];
  double *phi = malloc(cells * sizeof *phi), *solid = malloc(cells * sizeof *solid);
  if (!phi || !solid) {
    fprintf(stderr, "out of memory\n");
    exit(1);
  }
  for (int z = 0; z < n[2]; z++)
    for (int y = 0; y < n[1]; y++)
      for (int x = 0; x < n[0]; x++) {
        const size_t c = (size_t)x + (size_t)n[0] * ((size_t)y + (size_t)n[1] * z);
        const double X = x + 0.5, Y = dims == 3 ? y + 0.5 : 0, Z = z + 0.5 - zs;
        /* signed distance into the liquid (below the interface: outside a circle above, inside one below) */
        const double sd = ra > 0 ? up * (sqrt(pow(X - nx, 2) + pow(Z - zc, 2)) - ra) : pz - Z;
        phi[c] = lbm_test_profile(sd, W);
        solid[c] = X * X + Y * Y + Z * Z < Rs * Rs;
      }
  const readout o = measure(phi, solid, n, dims, zs, Rs, 4);
  free(phi);
  free(solid);
  /* n_lg points into the gas (up): towards a centre above, away from a centre below */
  double nl[2] = {0, 1};
  if (ra > 0) nl[0] = up * (nx - px) / ra, nl[1] = up * (zc - pz) / ra;
  *expected = acos(sin(a0) * nl[0] + cos(a0) * nl[1]) * 180 / M_PI;
  return o.theta - *expected;
}

static readout run_case(const msc_backend_ops *ops, int dims, double theta_deg, long steps, double Rs,
                        double exclude, double ratio, double start_offset, double *drift, int *finite) {
  const double W = 4, gap = 5;
  const double zs = Rs + gap; /* liquid under the sphere at 150 deg: gap + R_s (1 + cos theta) cells */
  const int nx = dims == 3 ? (int)Rs + 10 : 3 * (int)Rs, ny = dims == 3 ? nx : 1;
  const int nz = (int)(2 * Rs + 2 * gap + 2);
  msc_lattice_params l;
  lbm_test_lat(&l, nx, ny, nz, ratio, 0.1, 0.1, 0.02, W, 0.1);
  l.boundary[0] = l.boundary[2] = MSC_BOUNDARY_WALL;
  l.boundary[1] = dims == 3 ? MSC_BOUNDARY_WALL : MSC_BOUNDARY_PERIODIC;
  msc_plan p;
  lbm_test_plan(&p, &l, 1, 1);
  msc_error err;
  msc_backend *b;
  LBM_TRY(ops->create(&l, &p, 0, &b, &err));
  msc_solid_sphere sp = {{0, dims == 3 ? 0 : 0.5, zs}, Rs, {0, 0, 0}, {0, 0, 0}, theta_deg};
  msc_solids s = {0};
  s.spheres = &sp;
  s.n_spheres = 1;
  for (int d = 0; d < 3; d++) s.face_contact_angle_deg[d][0] = s.face_contact_angle_deg[d][1] = 90;
  LBM_TRY(ops->set_solids(b, &s, &err));
  const double t0 = (theta_deg + start_offset) * M_PI / 180;
  const double z0 = zs + Rs * cos(t0);
  const size_t n = (size_t)nx * ny * nz;
  double *phi = malloc(n * sizeof *phi), *solid = malloc(n * sizeof *solid);
  if (!phi || !solid) {
    fprintf(stderr, "out of memory\n");
    exit(1);
  }
  for (int z = 0; z < nz; z++)
    for (size_t xy = 0; xy < (size_t)nx * ny; xy++)
      phi[xy + (size_t)nx * ny * z] = lbm_test_profile(z0 - (z + 0.5), W);
  LBM_TRY(ops->init_fields(b, phi, NULL, &err));
  LBM_TRY(ops->fetch_field(b, MSC_FIELD_SOLID, solid, &err));
  printf("  %dD theta %5.1f: %d x %d x %d, R_s %.0f, interface starts at z_s %+.2f (equilibrium z_s %+.2f)\n",
         dims, theta_deg, nx, ny, nz, Rs, z0 - zs, Rs * cos(theta_deg * M_PI / 180));
  readout o = {0}, prev = {0};
  const long chunk = steps / 4;
  for (long k = 0; k < steps; k += chunk) {
    LBM_TRY(ops->step(b, chunk, &err));
    LBM_TRY(ops->fetch_field(b, MSC_FIELD_PHI, phi, &err));
    prev = o;
    o = measure(phi, solid, l.n, dims, zs, Rs, exclude);
    printf("  %dD theta %5.1f step %6ld: angle %7.2f = alpha %7.2f + psi %+6.2f, contact line z_s %+.2f, "
           "phi next to the wall: alpha %.2f, fit rms %.3f (%zu points)\n",
           dims, theta_deg, k + chunk, o.theta, o.alpha, o.psi, o.zc, o.alpha_wall, o.rms, o.n);
  }
  *drift = o.theta - prev.theta;
  msc_reduction red = {0};
  double force[3], fp[3], fv[3], tq[3];
  red.force = force, red.force_pressure = fp, red.force_viscous = fv, red.torque = tq;
  LBM_TRY(ops->reduce(b, &red, &err));
  *finite = red.finite;
  printf("  %dD theta %5.1f: max spurious speed %.3e, force z on the solid %.4g\n", dims, theta_deg,
         red.max_speed, force[2]);
  free(phi);
  free(solid);
  ops->destroy(b);
  return o;
}

int main(int argc, char **argv) {
  setvbuf(stdout, NULL, _IOLBF, 0); /* progress lines reach the CTest log as they come */
  const int dims = argc > 1 ? atoi(argv[1]) : 3;
  const long steps = argc > 2 ? atol(argv[2]) : dims == 3 ? 12000 : 18000;
  const double angles3[] = {30, 90, 150}, angles2[] = {30, 60, 90, 120, 150};
  const double *angles = dims == 3 ? angles3 : angles2;
  const int n_angles = dims == 3 ? 3 : 5;
  const int first = argc > 3 ? atoi(argv[3]) : 0, last = argc > 4 ? atoi(argv[4]) : n_angles - 1;
  const double Rs = argc > 5 ? atof(argv[5]) : 12;
  const double exclude = argc > 6 ? atof(argv[6]) : 4;
  const double ratio = argc > 7 ? atof(argv[7]) : 1000;
  /* theta0 - theta (deg); default: both -10 and +10, the contact line is pinned within a band (see header) */
  const double start_offset = argc > 8 ? atof(argv[8]) : NAN;
  REQUIRE(dims == 2 || dims == 3, "dims must be 2 or 3");
  REQUIRE(first >= 0 && last < n_angles && first <= last, "cases %d..%d out of 0..%d", first, last,
          n_angles - 1);
  const char *which = getenv("SPHERE_BACKEND"); /* SPHERE_BACKEND=cuda: the same cases on the CUDA backend */
  const msc_backend_ops *ops = &msc_backend_cpu;
  if (which && strcmp(which, "cuda") == 0) {
    if (!msc_backend_cuda()) {
      printf("SPHERE_BACKEND=cuda but this build has no CUDA backend\n");
      return 77;
    }
    ops = msc_backend_cuda();
  }
  const char *what = dims == 3 ? "sphere at interface" : "cylinder at interface";
  /* the estimator itself, on fields of known angle (flat; 2-D also arcs bent either way): within 0.5 deg (1/8
   * of the tolerance; measured <= 0.34 deg: the phi = 1/2 points are linear interpolations of the tanh) */
  for (int i = 0; i < n_angles; i++) {
    const double radii[] = {0, 200, -200}; /* 2-D arcs: slopes up to 9 deg, as in the runs */
    for (int k = 0; k < (dims == 2 ? 3 : 1); k++) {
      double expected = NAN;
      const double ra = radii[k], alpha0 = angles[i] + (ra > 0 ? -5 : ra < 0 ? 5 : 0);
      const double e = estimator_error(dims, Rs, alpha0, ra, &expected);
      printf("estimator check: contact at alpha %.0f, arc radius %.0f: expected %.2f deg, error %+.3f deg\n",
             alpha0, ra, expected, e);
      CHECK(fabs(e) <= 0.5, "estimator off by %.3f deg at alpha %.0f, arc radius %.0f", e, alpha0, ra);
    }
  }
  for (int i = first; i <= last; i++) {
    const int n_starts = isnan(start_offset) ? 2 : 1;
    double lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k < n_starts; k++) {
      const double off = isnan(start_offset) ? (k == 0 ? -10 : 10) : start_offset;
      int finite = 0;
      double drift = NAN;
      const double t0 = lbm_test_now();
      const readout o = run_case(ops, dims, angles[i], steps, Rs, exclude, ratio, off, &drift, &finite);
      printf("%s theta %.0f from %.0f: measured %.2f deg (contact line alpha %.2f, slope psi %+.2f), error "
             "%+.2f deg, last drift %+.2f deg, %.1f s\n",
             what, angles[i], angles[i] + off, o.theta, o.alpha, o.psi, o.theta - angles[i], drift,
             lbm_test_now() - t0);
      CHECK(finite, "theta %.0f from %.0f: non-finite field", angles[i], angles[i] + off);
      CHECK(fabs(o.theta - angles[i]) <= 4.0, "theta %.0f from %.0f: measured %.2f", angles[i],
            angles[i] + off, o.theta);
      CHECK(fabs(drift) <= 1.0, "theta %.0f from %.0f: still drifting by %.2f deg", angles[i],
            angles[i] + off, drift);
      lo = fmin(lo, o.theta), hi = fmax(hi, o.theta);
    }
    if (n_starts == 2)
      printf("%s theta %.0f: measured %.2f .. %.2f deg from the two sides (band %.2f deg)\n", what, angles[i],
             lo, hi, hi - lo);
  }
  return msc_check_summary();
}
