/* CPU = GPU: every verification scene of scenes.h runs on both backends from the same initial fields, and
 * phi, pressure, velocity, the reductions and the per-sphere forces are compared at the end (and the volume
 * actually applied by each change_volume). The GPU runs each scene twice: with in-place streaming (the
 * default, AA pattern) and with A/B buffers; the two must agree bit for bit (the same arithmetic, only the
 * storage differs: tolerance 0), and each must agree with the CPU. A checkpoint written by the in-place GPU
 * at an odd step (the AA layout is then the "streamed" one, so the canonical conversion with the link swap
 * is exercised) is restored on a fresh in-place GPU backend and on an A/B one (both must continue
 * bit-identically), and on the CPU backend (the blob format is shared); the in-place and A/B blobs must be
 * identical byte for byte. The moving-sphere scene re-solidifies every 11 steps, so in place every
 * set_solids meets the odd layout. After each two-phase scene the record's fluid observables (cluster
 * tables, the clusters' mean pressures, suction, regime) from the CUDA backend's cluster_sums op, where only
 * per-cluster values cross, are compared with the host path of engine/protocol/observe.c on the GPU's own
 * fields ("record op=host") and on the CPU backend's ("record gpu op=cpu"): see rec_compare.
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
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "meniscus/observe.h"
#include "observe/fluid_observables.h"
#include "scenes.h"

#define TOL 1e-10

static int failures = 0;

/* engine/cuda/cuda_info.h (not on this test's include path): 1 in place (default), 0 A/B buffers */
int msc_cuda_set_streaming(msc_backend *b, int inplace, msc_error *err);
/* device cluster labelling and the device's owner map (cuda_info.h) */
int msc_cuda_clusters(msc_backend *b, bool liquid, int n_grains, bool labels, msc_clusters *out,
                      msc_error *err);
int msc_cuda_fetch_owner(msc_backend *b, int32_t *host, msc_error *err);

/* Device clusters against the CPU flood fill (engine/observe/clusters.c, the reference) on the same field:
 * the GPU's phi, solid map and owners. Count, per-cell labels (the same numbering: scan order of first
 * cells), spans, faces, touched grains must be equal; volumes within 1e-10 relative: both sum the same
 * per-cell terms in [0, 1] in another order (atomics on the device), at most (n - 1) eps ~ 1e-11 relative
 * for the 5e4 cells here, while one cell in the wrong cluster changes a volume by >= 0.5 cell. */
#define CCL_VOLUME_TOL 1e-10
static void check_clusters(const char *name, const msc_backend_ops *ops, msc_backend *b, const gpu_scene *s,
                           const double *phi, const double *solid) {
  msc_error err;
  const size_t n = scene_cells(s);
  uint8_t *sm = malloc(n);
  int32_t *own = malloc(n * sizeof *own);
  if (!sm || !own || msc_cuda_fetch_owner(b, own, &err)) {
    printf("%-24s clusters: FAIL (set-up: %s)\n", name, sm && own ? err.message : "out of memory");
    failures++;
    free(sm), free(own);
    return;
  }
  (void)ops;
  for (size_t c = 0; c < n; c++) sm[c] = solid[c] != 0.0;
  msc_cluster_grid grid;
  memset(&grid, 0, sizeof grid);
  for (int a = 0; a < 3; a++) {
    grid.n[a] = s->lat.n[a];
    grid.periodic[a] = s->lat.boundary[a] == MSC_BOUNDARY_PERIODIC;
  }
  grid.solid = sm;
  grid.solid_owner = own;
  grid.n_grains = s->n_spheres;
  for (int liquid = 1; liquid >= 0; liquid--) {
    msc_clusters c, g;
    memset(&c, 0, sizeof c), memset(&g, 0, sizeof g);
    if (msc_clusters_find(&grid, phi, liquid, &c, &err) ||
        msc_cuda_clusters(b, liquid, s->n_spheres, true, &g, &err)) {
      printf("%-24s clusters %s: FAIL (%s)\n", name, liquid ? "liquid" : "gas", err.message);
      failures++;
      msc_clusters_free(&c), msc_clusters_free(&g);
      continue;
    }
    const char *bad = NULL;
    double dv = 0;
    if (g.count != c.count) bad = "count";
    for (size_t i = 0; !bad && i < n; i++)
      if (g.label[i] != c.label[i]) bad = "labels";
    for (int l = 0; !bad && l < c.count; l++) {
      dv = fmax(dv, fabs(g.volume[l] - c.volume[l]) / fmax(1.0, c.volume[l]));
      if (!(dv <= CCL_VOLUME_TOL))
        bad = "volume";
      else if (g.spans[l] != c.spans[l])
        bad = "spans";
      else if (g.touches_boundary[l] != c.touches_boundary[l])
        bad = "touches_boundary";
      else if (g.n_grains_touched[l] != c.n_grains_touched[l] ||
               g.grains_offset[l + 1] != c.grains_offset[l + 1])
        bad = "grains touched";
    }
    for (int k = 0; !bad && k < (c.count ? c.grains_offset[c.count] : 0); k++)
      if (g.grains[k] != c.grains[k]) bad = "grain lists";
    /* the largest: the same, unless two clusters tie to rounding (the summation order decides) */
    if (!bad && g.largest != c.largest &&
        !(g.largest >= 0 && c.largest >= 0 &&
          fabs(c.volume[g.largest] - c.volume[c.largest]) <= CCL_VOLUME_TOL * fmax(1.0, c.volume[c.largest])))
      bad = "largest";
    if (!bad && !(fabs(g.total_volume - c.total_volume) <= CCL_VOLUME_TOL * fmax(1.0, c.total_volume)))
      bad = "total volume";
    if (bad) failures++;
    const int L = c.largest;
    printf(
        "%-24s clusters %-6s cpu %4d gpu %4d  largest %.6g cells spans %u grains %d  max dvol %.1e  %s%s\n",
        name, liquid ? "liquid" : "gas", c.count, g.count, L >= 0 ? c.volume[L] : 0.0,
        L >= 0 ? (unsigned)c.spans[L] : 0u, L >= 0 ? c.n_grains_touched[L] : 0, dv, bad ? "FAIL: " : "ok",
        bad ? bad : "");
    msc_clusters_free(&c), msc_clusters_free(&g);
  }
  free(sm), free(own);
}

/* The record's fluid observables as engine/protocol/observe.c builds them: the cluster tables, the clusters'
 * mean pressures and the suction, either on the host from fetched fields (the path of a backend without
 * cluster_sums: the CPU's) or from the backend's cluster_sums op (the CUDA backend: only per-cluster values
 * cross, docs/cuda.md "What crosses to the host per record"). */
typedef struct rec_obs {
  int have;
  msc_clusters phase[2]; /* liquid, gas */
  msc_cluster_pressure *pr[2];
  double suction; /* lattice units */
  msc_regime regime;
} rec_obs;

static void rec_free(rec_obs *r) {
  for (int k = 0; k < 2; k++) msc_clusters_free(&r->phase[k]), free(r->pr[k]);
  memset(r, 0, sizeof *r);
}

/* the host path from fields: msc_clusters_find, msc_fluid_suction (and the cluster pressures it averages) */
static int rec_host(const gpu_scene *s, const double *phi, const double *p, const double *solid,
                    const int32_t *owner, rec_obs *r) {
  msc_error err;
  memset(r, 0, sizeof *r);
  const size_t n = scene_cells(s);
  uint8_t *sm = malloc(n);
  if (!sm) return -1;
  for (size_t c = 0; c < n; c++) sm[c] = solid[c] != 0.0;
  msc_cluster_grid grid;
  memset(&grid, 0, sizeof grid);
  for (int a = 0; a < 3; a++) {
    grid.n[a] = s->lat.n[a];
    grid.periodic[a] = s->lat.boundary[a] == MSC_BOUNDARY_PERIODIC;
  }
  grid.solid = sm;
  grid.solid_owner = owner;
  grid.n_grains = s->n_spheres;
  int rc = 0;
  for (int k = 0; !rc && k < 2; k++) {
    rc = msc_clusters_find(&grid, phi, k == 0, &r->phase[k], &err);
    r->pr[k] = rc ? NULL : malloc((size_t)(r->phase[k].count + 1) * sizeof *r->pr[k]);
    if (!rc && !r->pr[k]) rc = -1;
    if (!rc) rc = msc_fluid_cluster_pressures(&grid, phi, p, &r->phase[k], k == 0, r->pr[k], &err);
  }
  if (!rc) rc = msc_fluid_suction(&grid, phi, p, &r->phase[0], &r->phase[1], &r->suction, &err);
  free(sm);
  if (rc) {
    fprintf(stderr, "%s: host record observables: %s\n", s->name, err.message);
    rec_free(r);
    return -1;
  }
  r->regime = msc_regime_classify(&r->phase[0], &r->phase[1]);
  r->have = 1;
  return 0;
}

/* observe.c's path through the backend's op */
static int rec_op(const msc_backend_ops *ops, msc_backend *b, const gpu_scene *s, rec_obs *r) {
  msc_error err;
  memset(r, 0, sizeof *r);
  msc_cluster_sums sums[2];
  memset(sums, 0, sizeof sums);
  int rc = 0;
  for (int k = 0; !rc && k < 2; k++) {
    rc = ops->cluster_sums(b, k == 0, s->n_spheres, &r->phase[k], &sums[k], &err);
    r->pr[k] = rc ? NULL : malloc((size_t)(r->phase[k].count + 1) * sizeof *r->pr[k]);
    if (!rc && !r->pr[k]) rc = -1;
    if (!rc && sums[k].count != r->phase[k].count) {
      rc = -1;
      snprintf(err.message, sizeof err.message, "%d sums for %d clusters", sums[k].count, r->phase[k].count);
    }
    if (!rc) msc_fluid_pressures_from_sums(&sums[k], r->pr[k]);
  }
  if (!rc)
    rc = msc_fluid_suction_from_sums(&r->phase[0], &r->phase[1], &sums[0], &sums[1], &r->suction, &err);
  msc_cluster_sums_free(&sums[0]), msc_cluster_sums_free(&sums[1]);
  if (rc) {
    fprintf(stderr, "%s: cluster_sums op: %s\n", s->name, err.message);
    rec_free(r);
    return -1;
  }
  r->regime = msc_regime_classify(&r->phase[0], &r->phase[1]);
  r->have = 1;
  return 0;
}

/* Record observables of the GPU (g, from the op) against the reference (c, host path): cluster counts,
 * spans, faces, touched grains, each cluster's averaging rule and cell count, and the regime exactly; cluster
 * volumes within TOL relative (max(1, V)); the clusters' mean pressures and the suction within TOL of the
 * pressure scale p_scale (max |p| of the reference field: the suction is a difference of two pressures, each
 * a mean of up to n values summed in another order, so its rounding is n eps |p|, not eps |suction|). On the
 * same fields only the summation order differs (at most n eps ~ 1e-11 of p for the 5e4 cells of these
 * scenes); across backends also the fields' own differences (~1e-13, the pressure rows). */
static void rec_compare(const char *name, const char *what, const rec_obs *g, const rec_obs *c,
                        double p_scale) {
  if (!g->have || !c->have) {
    printf("%-24s record %-13s FAIL: not computed\n", name, what);
    failures++;
    return;
  }
  for (int k = 0; k < 2; k++) {
    const msc_clusters *gc = &g->phase[k], *cc = &c->phase[k];
    const char *bad = NULL;
    double dv = 0, dp = 0;
    if (gc->count != cc->count) bad = "count";
    for (int l = 0; !bad && l < cc->count; l++) {
      dv = fmax(dv, fabs(gc->volume[l] - cc->volume[l]) / fmax(1.0, cc->volume[l]));
      const double d = fabs(g->pr[k][l].pressure - c->pr[k][l].pressure);
      if (isfinite(c->pr[k][l].pressure) || isfinite(g->pr[k][l].pressure))
        dp = fmax(dp, isfinite(d) ? d : INFINITY);
      if (!(dv <= TOL))
        bad = "volume";
      else if (gc->spans[l] != cc->spans[l] || gc->touches_boundary[l] != cc->touches_boundary[l])
        bad = "spans/faces";
      else if (gc->n_grains_touched[l] != cc->n_grains_touched[l])
        bad = "grains touched";
      else if (g->pr[k][l].rule != c->pr[k][l].rule || g->pr[k][l].cells != c->pr[k][l].cells)
        bad = "pressure rule/cells";
      else if (!(dp <= TOL * p_scale))
        bad = "cluster pressure";
    }
    for (int m = 0; !bad && m < (cc->count ? cc->grains_offset[cc->count] : 0); m++)
      if (gc->grains[m] != cc->grains[m]) bad = "grain lists";
    if (!bad && gc->largest != cc->largest &&
        !(gc->largest >= 0 && cc->largest >= 0 &&
          fabs(cc->volume[gc->largest] - cc->volume[cc->largest]) <=
              TOL * fmax(1.0, cc->volume[cc->largest])))
      bad = "largest";
    if (bad) failures++;
    printf("%-24s record %-13s %-6s cpu %4d gpu %4d  max dvol %.1e  max dp/p %.1e  tol %.0e  %s%s\n", name,
           what, k == 0 ? "liquid" : "gas", cc->count, gc->count, dv, p_scale > 0 ? dp / p_scale : dp, TOL,
           bad ? "FAIL: " : "ok", bad ? bad : "");
  }
  const double ds = fabs(g->suction - c->suction);
  const int both_nan = isnan(g->suction) && isnan(c->suction);
  const int ok = g->regime == c->regime && (both_nan || ds <= TOL * p_scale);
  if (!ok) failures++;
  printf("%-24s record %-13s suction cpu %.15e gpu %.15e  |d|/p %.1e  tol %.0e  regime %s/%s  %s\n", name,
         what, c->suction, g->suction, both_nan ? 0.0 : ds / (p_scale > 0 ? p_scale : 1.0), TOL,
         msc_regime_name(c->regime), msc_regime_name(g->regime),
         ok ? "ok" : (g->regime != c->regime ? "FAIL: regime" : "FAIL: suction"));
}

static double max_abs(const double *v, size_t n) {
  double m = 0;
  for (size_t i = 0; i < n; i++) m = fmax(m, fabs(v[i]));
  return m;
}

/* a periodic random field: 12 low modes, thresholded at `level` (0: two interwoven phases that wrap the box;
 * 0.9: islands of liquid) */
static void random_phi(const gpu_scene *s, double level, unsigned seed, double *phi) {
  double amp[12], ph[12];
  int kv[12][3];
  unsigned r = seed;
  for (int m = 0; m < 12; m++) {
    for (int d = 0; d < 3; d++) {
      r = r * 1103515245u + 12345u;
      kv[m][d] = (int)((r >> 16) % 7) - 3;
    }
    r = r * 1103515245u + 12345u;
    amp[m] = 0.5 + (double)((r >> 16) % 1000) / 1000.0;
    r = r * 1103515245u + 12345u;
    ph[m] = 6.283185307179586 * (double)((r >> 16) % 1000) / 1000.0;
  }
  const int nx = s->lat.n[0], ny = s->lat.n[1], nz = s->lat.n[2];
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        double f = 0;
        for (int m = 0; m < 12; m++)
          f += amp[m] * cos(6.283185307179586 * ((double)kv[m][0] * x / nx + (double)kv[m][1] * y / ny +
                                                 (double)kv[m][2] * z / nz) +
                            ph[m]);
        phi[x + (size_t)nx * (y + (size_t)ny * z)] = 0.5 + 0.5 * tanh(f / 4.0 - level);
      }
}

/* device clusters on random fields in the lattices of scenes 0 (periodic), 3 (a wall axis), 5 (spheres) */
static void ccl_random(const msc_backend_ops *gpu) {
  const int sc[3] = {0, 3, 5};
  for (int i = 0; i < 3; i++)
    for (int lv = 0; lv < 2; lv++) {
      gpu_scene s;
      msc_error err;
      if (scene_make(sc[i], &s)) {
        failures++;
        continue;
      }
      const size_t n = scene_cells(&s);
      double *phi = malloc(n * sizeof *phi), *gphi = malloc(n * sizeof *gphi),
             *solid = malloc(n * sizeof *solid);
      msc_backend *b = NULL;
      msc_solids sol;
      scene_solids(&s, &sol);
      char name[64];
      snprintf(name, sizeof name, "%s random%s", s.name, lv ? " 0.9" : "");
      if (!phi || !gphi || !solid) {
        failures++;
      } else {
        random_phi(&s, lv ? 0.9 : 0.0, 17u + (unsigned)(7 * i + lv), phi);
        if (gpu->create(&s.lat, &s.plan, 0, &b, &err) || gpu->set_solids(b, &sol, &err) ||
            gpu->init_fields(b, phi, NULL, &err) || gpu->fetch_field(b, MSC_FIELD_PHI, gphi, &err) ||
            gpu->fetch_field(b, MSC_FIELD_SOLID, solid, &err)) {
          printf("%-24s clusters: FAIL (%s)\n", name, err.message);
          failures++;
        } else {
          check_clusters(name, gpu, b, &s, gphi, solid);
        }
        if (b) gpu->destroy(b);
      }
      free(phi), free(gphi), free(solid), free(s.phi);
    }
}

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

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
  double red[8];
  double *force; /* 18 per sphere: force, pressure part, viscous part, torque, coupling force and torque */
  double applied[2];
  double seconds;
  int ccl;        /* in: also compare the device clusters with the CPU flood fill (GPU runs) */
  int32_t *owner; /* GPU runs with ccl: the device's owner map (the reference's grains, same solid map) */
  rec_obs rec;    /* GPU runs with ccl: the record observables from the backend's cluster_sums op */
} run_out;

static void run_free(run_out *o) {
  free(o->phi), free(o->p), free(o->u), free(o->solid), free(o->force), free(o->owner);
  rec_free(&o->rec);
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
  if (o->ccl && s->plan.phase_field && ops != &msc_backend_cpu) {
    check_clusters(s->name, ops, b, s, o->phi, o->solid);
    /* the record through the op, against the host path on this GPU's own fields */
    o->owner = malloc(n * sizeof *o->owner);
    rec_obs host;
    memset(&host, 0, sizeof host);
    if (!ops->cluster_sums) {
      printf("%-24s record %-13s FAIL: the backend has no cluster_sums op\n", s->name, "op=host");
      failures++;
    } else if (!o->owner || msc_cuda_fetch_owner(b, o->owner, &err) ||
               rec_host(s, o->phi, o->p, o->solid, o->owner, &host) || rec_op(ops, b, s, &o->rec)) {
      printf("%-24s record %-13s FAIL: an error (above)\n", s->name, "op=host");
      failures++;
    } else {
      rec_compare(s->name, "op=host", &o->rec, &host, max_abs(o->p, n));
    }
    rec_free(&host);
  }
  double *f = calloc((size_t)(ns ? ns : 1) * 18, sizeof(double));
  if (!f) return -1;
  msc_reduction r;
  memset(&r, 0, sizeof r);
  /* a sample region cutting cells on every face (docs/observables.md): its fluid volume, on each backend */
  for (int d = 0; d < 3; d++)
    r.region_lo[d] = s->lat.n[d] / 4 + 0.3, r.region_hi[d] = s->lat.n[d] - s->lat.n[d] / 5 - 0.6;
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
  o->red[3] = r.max_speed, o->red[4] = r.phi_min, o->red[5] = r.phi_max, o->red[6] = r.kinetic_energy_liquid;
  o->red[7] = r.volume_fluid_region;
  if (!r.finite) fprintf(stderr, "%s: %s reports non-finite values\n", s->name, ops->name);
  memcpy(o->force, f, (size_t)ns * 18 * sizeof(double));
  free(f);
  return 0;
}

/* the checkpoint step: odd (see the header) */
static long ckpt_step(const gpu_scene *s) {
  return s->steps / 2 | 1;
}

/* inplace: the GPU's streaming (ignored on the CPU); -1 leaves the backend's default */
static int set_streaming(const msc_backend_ops *ops, msc_backend *b, int inplace) {
  msc_error err;
  if (ops == &msc_backend_cpu || inplace < 0) return 0;
  TRY(msc_cuda_set_streaming(b, inplace, &err));
  return 0;
}

/* the scene's protocol on one backend; optional checkpoint at ckpt_step (blob returned) */
static int run_scene(const msc_backend_ops *ops, int inplace, gpu_scene *s0, run_out *o, void **blob,
                     size_t *blob_size) {
  msc_error err;
  gpu_scene s = *s0;
  msc_backend *b = NULL;
  const double t0 = now();
  const long half = ckpt_step(&s);
  TRY(ops->create(&s.lat, &s.plan, 0, &b, &err));
  if (set_streaming(ops, b, inplace)) {
    ops->destroy(b);
    return -1;
  }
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
    if (blob && done < half && chunk > half - done) chunk = half - done;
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
    if (blob && done == half && !*blob && ops->save_state(b, blob, blob_size, &err)) goto fail;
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
static int resume(const msc_backend_ops *ops, int inplace, gpu_scene *s, const void *blob, size_t size,
                  run_out *o) {
  msc_error err;
  msc_backend *b = NULL;
  TRY(ops->create(&s->lat, &s->plan, 0, &b, &err));
  msc_solids sol;
  scene_solids(s, &sol);
  int rc = -1;
  if (set_streaming(ops, b, inplace)) {
    ops->destroy(b);
    return -1;
  }
  if (ops->set_solids(b, &sol, &err) || ops->load_state(b, blob, size, &err) ||
      ops->step(b, s->steps - ckpt_step(s), &err)) {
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
  report(name, "liquid kinetic energy", g->red + 6, c->red + 6, 1, tol);
  report(name, "sample region cells", g->red + 7, c->red + 7, 1, tol);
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
    run_out c = {0}, g = {0}, ab = {0};
    g.ccl = 1; /* after the scene, on the in-place GPU run */
    void *blob = NULL, *cblob = NULL, *abblob = NULL;
    size_t bsize = 0, cbsize = 0, absize = 0;
    if (run_scene(&msc_backend_cpu, -1, &s, &c, ckpt ? &cblob : NULL, &cbsize) ||
        run_scene(gpu, 1, &s, &g, ckpt ? &blob : NULL, &bsize) ||
        run_scene(gpu, 0, &s, &ab, ckpt ? &abblob : NULL, &absize)) {
      printf("%-24s FAIL: a backend returned an error\n", s.name);
      failures++;
    } else {
      printf("%-24s %6ld %9.2f %9.2f (in place) %9.2f (A/B)\n", s.name, s.steps, c.seconds, g.seconds,
             ab.seconds);
      compare(&s, "", &g, &c, TOL);
      if (s.plan.phase_field && g.rec.have && g.owner) {
        /* the CUDA record (op) against the CPU backend's (host path; the grains of the GPU's owner map, the
         * solid maps being equal: "solid map" row) */
        rec_obs cr;
        if (rec_host(&s, c.phi, c.p, c.solid, g.owner, &cr)) {
          printf("%-24s record %-13s FAIL: an error (above)\n", s.name, "gpu op=cpu");
          failures++;
        } else {
          rec_compare(s.name, "gpu op=cpu", &g.rec, &cr, max_abs(c.p, scene_cells(&s)));
        }
        rec_free(&cr);
      }
      compare(&s, " a/b", &ab, &c, TOL);
      compare(&s, " inplace=a/b", &g, &ab, 0.0); /* the same arithmetic: bit for bit */
      if (ckpt) {
        const int same = bsize == absize && memcmp(blob, abblob, bsize) == 0;
        if (!same) failures++;
        printf("%-24s checkpoint at step %ld: in-place blob %s the A/B blob (%zu bytes)  %s\n", s.name,
               ckpt_step(&s), same ? "==" : "!=", bsize, same ? "ok" : "FAIL");
        run_out gr = {0}, gab = {0}, cr = {0};
        if (resume(gpu, 1, &s, blob, bsize, &gr) || resume(gpu, 0, &s, blob, bsize, &gab) ||
            resume(&msc_backend_cpu, -1, &s, blob, bsize, &cr)) {
          printf("%-24s FAIL: resume from a GPU checkpoint failed\n", s.name);
          failures++;
        } else {
          compare(&s, " gpu>gpu", &gr, &g, 0.0);      /* restore continues bit-identically */
          compare(&s, " gpu>gpu a/b", &gab, &g, 0.0); /* and on the A/B path */
          compare(&s, " gpu>cpu", &cr, &c, TOL);
        }
        run_free(&gr), run_free(&gab), run_free(&cr);
      }
    }
    free(blob), free(cblob), free(abblob);
    run_free(&c), run_free(&g), run_free(&ab);
    free(s.phi);
  }
  if (only < 0 && gpu != &msc_backend_cpu) ccl_random(gpu);
  printf("%s: %d comparison(s) failed\n", failures ? "FAIL" : "PASS", failures);
  return failures ? 1 : 0;
}
