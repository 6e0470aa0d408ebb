/* The bulk fast path of the CPU step (engine/lbm/step_bulk.c) against the generic path of step.c: every scene
 * of tests/gpu/scenes.h (periodic drops at ratio 1000 and 100, D3Q27 + D3Q15 with harmonic viscosity, BGK, a
 * sessile drop on a wall face, layered Poiseuille between walls, a sphere doublet with a bridge, the volume
 * change operator, a single-phase channel with a sphere, a plane and a wall, a moving sphere) plus a
 * single-phase fluid at rest from p* = 0 (signed zeros) and a single-phase pressure pulse, run with every
 * SIMD variant this CPU has and with the generic path only. Tolerance: none, the checkpoint blobs
 * (populations, phi, step, reference density) must be byte-identical, because the CUDA backend is compared
 * against the CPU step and checkpoint restore must continue bit-identically (docs/model.md section 12). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../gpu/scenes.h"
#include "check.h"
#include "lbm/cpu_state.h"
#include "lbm/kernel_params.h"
#include "lbm/step_bulk.h"

#define STEPS                                                                                                \
  30 /* every population streams through several blocks, row ends and (moving scene) re-solidings */

/* runs scene s (its protocol, at most STEPS steps) with one kernel variant; returns the checkpoint blob */
static void *run_variant(const gpu_scene *s0, const double *pressure, int variant, size_t *size, int *bulk_on,
                         int *link_force) {
  gpu_scene s = *s0;
  const msc_backend_ops *ops = &msc_backend_cpu;
  msc_backend *b = NULL;
  msc_error err;
  void *blob = NULL;
  const long steps = s.steps < STEPS ? s.steps : STEPS;
  if (ops->create(&s.lat, &s.plan, 0, &b, &err)) {
    fprintf(stderr, "%s: create: %s\n", s.name, err.message);
    return NULL;
  }
  b->kernel_variant = variant;
  msc_solids sol;
  scene_solids(&s, &sol);
  if (ops->set_solids(b, &sol, &err) || ops->init_fields(b, s.phi, pressure, &err)) goto fail;
  msc_bulk bk;
  *bulk_on = msc_lbm_bulk_prepare(b, &bk);
  msc_kparams k;
  msc_kparams_make(b, &k);
  *link_force = k.link_force;
  long done = 0;
  int vc = 0;
  while (done < steps) {
    long chunk = steps - done;
    if (s.moving && chunk > s.resolid) chunk = s.resolid;
    if (s.volume_change && vc < 2) {
      const long at = (vc + 1) * steps / 3;
      if (chunk > at - done) chunk = at - done;
    }
    if (ops->step(b, chunk, &err)) goto fail;
    done += chunk;
    if (s.moving && done < steps) {
      for (int i = 0; i < s.n_spheres; i++)
        for (int d = 0; d < 3; d++) s.spheres[i].center[d] += s.spheres[i].velocity[d] * chunk;
      scene_solids(&s, &sol);
      if (ops->set_solids(b, &sol, &err)) goto fail;
    }
    if (s.volume_change && vc < 2 && done == (vc + 1) * steps / 3) {
      double applied;
      if (ops->change_volume(b, vc == 0 ? s.dv : -0.5 * s.dv, &applied, &err)) goto fail;
      vc++;
    }
  }
  if (ops->save_state(b, &blob, size, &err)) goto fail;
  ops->destroy(b);
  return blob;
fail:
  fprintf(stderr, "%s: %s\n", s.name, err.message);
  ops->destroy(b);
  free(blob);
  return NULL;
}

/* number of the first differing double of the blobs (header included), -1 if equal */
static long first_difference(const void *a, const void *b, size_t size) {
  const unsigned char *x = a, *y = b;
  for (size_t i = 0; i < size; i++)
    if (x[i] != y[i]) return (long)(i / sizeof(double));
  return -1;
}

static int check_scene(const gpu_scene *s, const double *pressure) {
  size_t ref_size = 0;
  int bulk_ref = 0, link = 0;
  void *ref = run_variant(s, pressure, MSC_LBM_KERNEL_GENERIC, &ref_size, &bulk_ref, &link);
  REQUIRE(ref != NULL, "%s: the generic run failed", s->name);
  CHECK(!bulk_ref, "%s: the generic variant must not take the bulk path", s->name);
  /* avx512s: the streaming stores of large lattices (step_bulk.h), forced on these small ones */
  const int variants[4] = {MSC_LBM_KERNEL_SSE2, MSC_LBM_KERNEL_AVX2, MSC_LBM_KERNEL_AVX512,
                           MSC_LBM_KERNEL_AVX512_STREAM};
  const char *names[4] = {"sse2", "avx2", "avx512", "avx512s"};
  for (int v = 0; v < 4; v++) {
    if (!msc_lbm_bulk_supported(variants[v])) {
      printf("%-24s %-7s not supported by this CPU: not run\n", s->name, names[v]);
      continue;
    }
    size_t size = 0;
    int bulk = 0;
    void *blob = run_variant(s, pressure, variants[v], &size, &bulk, &link);
    CHECK(blob != NULL, "%s %s: run failed", s->name, names[v]);
    if (!blob) continue;
    /* every scene takes the bulk path, the link-force option (docs/model.md 3.1) included */
    const int want_bulk = 1;
    (void)link;
    CHECK(bulk == want_bulk, "%s %s: bulk path %s", s->name, names[v], bulk ? "taken" : "not taken");
    const long d = size == ref_size ? first_difference(blob, ref, size) : 0;
    CHECK(size == ref_size && d < 0, "%s %s: checkpoint differs from the generic path (double %ld of %zu)",
          s->name, names[v], d, size / sizeof(double));
    printf("%-24s %-7s %s %zu bytes %s\n", s->name, names[v], bulk ? "bulk   " : "generic", size,
           d < 0 ? "identical" : "DIFFER");
    free(blob);
  }
  free(ref);
  return 0;
}

int main(void) {
  for (int k = 0; k < SCENE_COUNT; k++) {
    gpu_scene s;
    REQUIRE(scene_make(k, &s) == 0, "scene %d", k);
    check_scene(&s, NULL);
    free(s.phi);
  }
  /* one fluid at rest from p* = 0: every population stays a (signed) zero */
  gpu_scene s;
  memset(&s, 0, sizeof s);
  s.name = "single-phase-rest";
  scene_lat(&s.lat, 20, 18, 16, 1, 1, 0.1, 0.1);
  s.steps = STEPS;
  scene_plan(&s);
  check_scene(&s, NULL);
  /* one fluid, periodic, a Gaussian pressure pulse off-centre (non-zero velocities everywhere) */
  s.name = "single-phase-pulse";
  scene_lat(&s.lat, 37, 21, 19, 1, 1, 0.05, 0.05);
  scene_plan(&s);
  const size_t n = scene_cells(&s);
  double *p = malloc(n * sizeof *p);
  REQUIRE(p != NULL, "out of memory");
  for (int z = 0; z < 19; z++)
    for (int y = 0; y < 21; y++)
      for (int x = 0; x < 37; x++) {
        const double r2 = (x - 11.3) * (x - 11.3) + (y - 9.7) * (y - 9.7) + (z - 8.1) * (z - 8.1);
        p[x + 37 * (y + 21 * (size_t)z)] = 1e-3 * exp(-r2 / 20.0);
      }
  check_scene(&s, p);
  free(p);
  return msc_check_summary();
}
