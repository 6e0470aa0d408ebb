/* CPU = GPU: every verification scene of scenes.h runs on both backends from the same initial fields, and
 * phi, pressure, velocity, the reductions and the per-sphere forces are compared at the end (and the volume
 * actually applied by each change_volume). A checkpoint written by the GPU is restored on a fresh GPU
 * backend (must continue bit-identically) and on the CPU backend (the blob format is shared).
 *
 * Tolerance: 1e-10 relative to the largest magnitude of each field. Both backends evaluate every cell with
 * the same operations in the same order in double precision (the CUDA library is built with --fmad=false);
 * what differs is the summation order of device reductions (the reference density of the body force after a
 * volume change, the band sum of the volume operator) and libm's exp/log in the wetting ghosts (1 ulp). Those
 * 1e-16 seeds grow at most linearly over a few hundred steps of a dissipative scheme, to ~1e-13; 1e-10 leaves
 * three decades of margin while any real bug (a wrong index, a missed term, a race) shows at 1e-6 or above.
 *
 * Exits 77 (CTest: skipped) with the reason when there is no CUDA backend or no GPU. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "scenes.h"

#define TOL 1e-10

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int failures = 0;

#define TRY(call)                                                                                            \
  do {                                                                                                       \
    if ((call) != 0) {                                                                                       \
      fprintf(stderr, "%s:%d: %s failed: %s\n", __FILE__, __LINE__, #call, err.message);                     \
      return -1;                                                                                             \
    }                                                                                                        \
  } while (0)

/* max |a - b| and max |b| */
static void diff(const double *a, const double *b, size_t n, double *dmax, double *ref, int *nonfinite) {
  double d = 0, r = 0;
  int bad = 0;
  for (size_t i = 0; i < n; i++) {
    if (!isfinite(a[i]) || !isfinite(b[i])) bad = 1;
    d = fmax(d, fabs(a[i] - b[i]));
    r = fmax(r, fabs(b[i]));
  }
  *dmax = d, *ref = r, *nonfinite = bad;
}

/* scale > 0: the field's natural magnitude, used when larger than its largest value (a torque that vanishes
 * by symmetry is r x F summed to rounding: its floor is eps |F| R, not eps |M|) */
static void report_scaled(const char *scene, const char *what, const double *gpu, const double *cpu, size_t n,
                          double tol, double scale) {
  double d, r;
  int bad;
  diff(gpu, cpu, n, &d, &r, &bad);
  r = fmax(r, scale);
  const double rel = r > 0 ? d / r : d;
  const int ok = !bad && rel <= tol;
  if (!ok) failures++;
  printf("%-24s %-18s max|gpu-cpu| %10.3e  max|cpu| %10.3e  rel %10.3e  tol %.0e  %s\n", scene, what, d, r,
         rel, tol, ok ? "ok" : "FAIL");
}

static void report(const char *scene, const char *what, const double *gpu, const double *cpu, size_t n,
                   double tol) {
  report_scaled(scene, what, gpu, cpu, n, tol, 0.0);
}

typedef struct run_out {
  double *phi, *p, *u, *solid;
  double red[6];
  double *force; /* 18 per sphere: force, pressure part, viscous part, torque, coupling force and torque */
  double applied[2];
  double seconds;
} run_out;

static void run_free(run_out *o) {
  free(o->phi), free(o->p), free(o->u), free(o->solid), free(o->force);
  memset(o, 0, sizeof *o);
}

static int collect(const msc_backend_ops *ops, msc_backend *b, const gpu_scene *s, run_out *o) {
  msc_error err;
  const size_t n = scene_cells(s);
  const int ns = s->n_spheres;
  o->p = malloc(n * sizeof(double));
  o->u = malloc(3 * n * sizeof(double));
  o->solid = malloc(n * sizeof(double));
  o->force = calloc((size_t)(ns ? ns : 1) * 18, sizeof(double));
  if (!o->p || !o->u || !o->solid || !o->force) return -1;
  if (s->plan.phase_field) {
    o->phi = malloc(n * sizeof(double));
    if (!o->phi) return -1;
    TRY(ops->fetch_field(b, MSC_FIELD_PHI, o->phi, &err));
  }
  TRY(ops->fetch_field(b, MSC_FIELD_PRESSURE, o->p, &err));
  TRY(ops->fetch_field(b, MSC_FIELD_VELOCITY, o->u, &err));
  TRY(ops->fetch_field(b, MSC_FIELD_SOLID, o->solid, &err));
  double *f = calloc((size_t)(ns ? ns : 1) * 18, sizeof(double));
  if (!f) return -1;
  msc_reduction r;
  memset(&r, 0, sizeof r);
  if (ns) {
    r.force = f, r.force_pressure = f + 3 * ns, r.force_viscous = f + 6 * ns, r.torque = f + 9 * ns;
    r.force_coupling = f + 12 * ns, r.torque_coupling = f + 15 * ns;
  }
  if (ops->reduce(b, &r, &err)) {
    fprintf(stderr, "reduce failed: %s\n", err.message);
    free(f);
    return -1;
  }
  o->red[0] = r.volume_liquid, o->red[1] = r.volume_fluid, o->red[2] = r.kinetic_energy;
  o->red[3] = r.max_speed, o->red[4] = r.phi_min, o->red[5] = r.phi_max;
  if (!r.finite) fprintf(stderr, "%s: %s reports non-finite values\n", s->name, ops->name);
  memcpy(o->force, f, (size_t)ns * 18 * sizeof(double));
  free(f);
  return 0;
}

/* the scene's protocol on one backend; optional checkpoint at steps/2 (blob returned) */
static int run_scene(const msc_backend_ops *ops, gpu_scene *s0, run_out *o, void **blob, size_t *blob_size) {
  msc_error err;
  gpu_scene s = *s0;
  msc_backend *b = NULL;
  const double t0 = now();
  TRY(ops->create(&s.lat, &s.plan, 0, &b, &err));
  msc_solids sol;
  scene_solids(&s, &sol);
  int rc = -1;
  if (ops->set_solids(b, &sol, &err)) goto fail;
  if (ops->init_fields(b, s.phi, NULL, &err)) goto fail;
  long done = 0;
  int vc = 0;
  while (done < s.steps) {
    long chunk = s.steps - done;
    if (s.moving && chunk > s.resolid) chunk = s.resolid;
    if (s.volume_change && vc < 2) {
      const long at = (vc + 1) * s.steps / 3;
      if (chunk > at - done) chunk = at - done;
    }
    if (blob && done < s.steps / 2 && chunk > s.steps / 2 - done) chunk = s.steps / 2 - done;
    if (ops->step(b, chunk, &err)) goto fail;
    done += chunk;
    if (s.moving && done < s.steps) {
      for (int i = 0; i < s.n_spheres; i++)
        for (int d = 0; d < 3; d++) s.spheres[i].center[d] += s.spheres[i].velocity[d] * chunk;
      scene_solids(&s, &sol);
      if (ops->set_solids(b, &sol, &err)) goto fail;
    }
    if (s.volume_change && vc < 2 && done == (vc + 1) * s.steps / 3) {
      if (ops->change_volume(b, vc == 0 ? s.dv : -0.5 * s.dv, &o->applied[vc], &err)) goto fail;
      vc++;
    }
    if (blob && done == s.steps / 2 && !*blob && ops->save_state(b, blob, blob_size, &err)) goto fail;
  }
  if (collect(ops, b, &s, o)) goto done;
  o->seconds = now() - t0;
  rc = 0;
  goto done;
fail:
  fprintf(stderr, "%s on %s: %s\n", s.name, ops->name, err.message);
done:
  ops->destroy(b);
  return rc;
}

/* restores blob on ops and runs the second half of the scene */
static int resume(const msc_backend_ops *ops, gpu_scene *s, const void *blob, size_t size, run_out *o) {
  msc_error err;
  msc_backend *b = NULL;
  TRY(ops->create(&s->lat, &s->plan, 0, &b, &err));
  msc_solids sol;
  scene_solids(s, &sol);
  int rc = -1;
  if (ops->set_solids(b, &sol, &err) || ops->load_state(b, blob, size, &err) ||
      ops->step(b, s->steps - s->steps / 2, &err)) {
    fprintf(stderr, "%s resume on %s: %s\n", s->name, ops->name, err.message);
  } else {
    rc = collect(ops, b, s, o);
  }
  ops->destroy(b);
  return rc;
}

static void compare(const gpu_scene *s, const char *tag, const run_out *g, const run_out *c, double tol) {
  const size_t n = scene_cells(s);
  char name[64];
  snprintf(name, sizeof name, "%s%s", s->name, tag);
  if (s->plan.phase_field) report(name, "phi", g->phi, c->phi, n, tol);
  report(name, "pressure", g->p, c->p, n, tol);
  report(name, "velocity", g->u, c->u, 3 * n, tol);
  report(name, "solid map", g->solid, c->solid, n, 0.0);
  report(name, "volume,cells", g->red, c->red, 2, tol);
  report(name, "kinetic energy", g->red + 2, c->red + 2, 1, tol);
  report(name, "max speed", g->red + 3, c->red + 3, 1, tol);
  report(name, "phi range", g->red + 4, c->red + 4, 2, tol);
  const int ns = s->n_spheres;
  if (ns) {
    report(name, "force", g->force, c->force, 3 * (size_t)ns, tol);
    report(name, "force pressure", g->force + 3 * ns, c->force + 3 * ns, 3 * (size_t)ns, tol);
    report(name, "force viscous", g->force + 6 * ns, c->force + 6 * ns, 3 * (size_t)ns, tol);
    double fmax_ = 0, rmax = 0;
    for (int i = 0; i < 3 * ns; i++) fmax_ = fmax(fmax_, fabs(c->force[i]));
    for (int i = 0; i < ns; i++) rmax = fmax(rmax, s->spheres[i].radius + 1.0);
    report_scaled(name, "torque", g->force + 9 * ns, c->force + 9 * ns, 3 * (size_t)ns, tol, fmax_ * rmax);
    report(name, "force coupling", g->force + 12 * ns, c->force + 12 * ns, 3 * (size_t)ns, tol);
    report_scaled(name, "torque coupling", g->force + 15 * ns, c->force + 15 * ns, 3 * (size_t)ns, tol,
                  fmax_ * rmax);
    printf("%-24s F_x on sphere 0: cpu %.15e gpu %.15e\n", name, c->force[0], g->force[0]);
  }
  if (s->volume_change) report(name, "volume applied", g->applied, c->applied, 2, tol);
}

int main(int argc, char **argv) {
  const msc_backend_ops *gpu = msc_backend_cuda();
  /* MSC_COMPARE_SELF=1: compare the CPU backend with itself (checks the harness and the scenes without a GPU)
   */
  const char *self = getenv("MSC_COMPARE_SELF");
  if (self && self[0] == '1') {
    printf("self-comparison: the CPU backend against itself\n");
    gpu = &msc_backend_cpu;
  } else if (!gpu) {
    printf("SKIP: built without CUDA (msc_backend_cuda() is NULL)\n");
    return 77;
  }
  msc_device_info dev[8];
  const int nd = gpu == &msc_backend_cpu ? 0 : msc_cuda_devices(dev, 8);
  if (nd < 1 && gpu != &msc_backend_cpu) {
    printf("SKIP: no CUDA device on this machine\n");
    return 77;
  }
  if (nd > 0)
    printf("device 0: %s, %.1f GiB total, %.1f GiB free\n", dev[0].name, dev[0].memory_total / 1073741824.0,
           dev[0].memory_free / 1073741824.0);
  const int only = argc > 1 ? atoi(argv[1]) : -1;
  printf("%-24s %6s %9s %9s\n", "scene", "steps", "cpu s", "gpu s");
  for (int k = 0; k < SCENE_COUNT; k++) {
    if (only >= 0 && k != only) continue;
    gpu_scene s;
    if (scene_make(k, &s)) {
      fprintf(stderr, "scene %d: set-up failed\n", k);
      failures++;
      continue;
    }
    const int ckpt = k == 0 || k == 5;
    run_out c = {0}, g = {0};
    void *blob = NULL, *cblob = NULL;
    size_t bsize = 0, cbsize = 0;
    if (run_scene(&msc_backend_cpu, &s, &c, ckpt ? &cblob : NULL, &cbsize) ||
        run_scene(gpu, &s, &g, ckpt ? &blob : NULL, &bsize)) {
      printf("%-24s FAIL: a backend returned an error\n", s.name);
      failures++;
    } else {
      printf("%-24s %6ld %9.2f %9.2f\n", s.name, s.steps, c.seconds, g.seconds);
      compare(&s, "", &g, &c, TOL);
      if (ckpt) {
        run_out gr = {0}, cr = {0};
        if (resume(gpu, &s, blob, bsize, &gr) || resume(&msc_backend_cpu, &s, blob, bsize, &cr)) {
          printf("%-24s FAIL: resume from a GPU checkpoint failed\n", s.name);
          failures++;
        } else {
          compare(&s, " gpu>gpu", &gr, &g, 0.0); /* restore continues bit-identically */
          compare(&s, " gpu>cpu", &cr, &c, TOL);
        }
        run_free(&gr), run_free(&cr);
      }
    }
    free(blob), free(cblob);
    run_free(&c), run_free(&g);
    free(s.phi);
  }
  printf("%s: %d comparison(s) failed\n", failures ? "FAIL" : "PASS", failures);
  return failures ? 1 : 0;
}
