/* The bulk fast path of the CPU step (engine/lbm/step_bulk.c) against the generic path of step.c: every scene
 * of tests/gpu/scenes.h (periodic drops at ratio 1000 and 100, D3Q27 + D3Q15 with harmonic viscosity, BGK, a
 * sessile drop on a wall face, layered Poiseuille between walls, a sphere doublet with a bridge, the volume
 * change operator, a single-phase channel with a sphere, a plane and a wall, a moving sphere) plus a
 * single-phase fluid at rest from p* = 0 (signed zeros), a single-phase pressure pulse and the sessile drop
 * on a lattice large enough for several threads (the fused phi gather of step.c), run with every
 * SIMD variant this CPU has and with the generic path only. Tolerance: none, the checkpoint blobs
 * (populations, phi, step, reference density) must be byte-identical, because the CUDA backend is compared
 * against the CPU step and checkpoint restore must continue bit-identically (docs/model.md section 12). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "lbm_bulk_run.h"

static int check_scene(const gpu_scene *s, const double *pressure) {
  size_t ref_size = 0;
  int bulk_ref = 0, link = 0;
  void *ref = run_variant(s, pressure, MSC_LBM_KERNEL_GENERIC, &ref_size, &bulk_ref, &link);
  REQUIRE(ref != NULL, "%s: the generic run failed", s->name);
  CHECK(!bulk_ref, "%s: the generic variant must not take the bulk path", s->name);
  for (int v = 0; v < MSC_BULK_VARIANTS; v++) {
    if (!msc_lbm_bulk_supported(msc_bulk_variants[v])) {
      printf("%-24s %-7s not supported by this CPU: not run\n", s->name, msc_bulk_variant_names[v]);
      continue;
    }
    size_t size = 0;
    int bulk = 0;
    void *blob = run_variant(s, pressure, msc_bulk_variants[v], &size, &bulk, &link);
    CHECK(blob != NULL, "%s %s: run failed", s->name, msc_bulk_variant_names[v]);
    if (!blob) continue;
    /* every scene takes the bulk path, the link-force option (docs/model.md 3.1) included */
    CHECK(bulk, "%s %s: bulk path not taken", s->name, msc_bulk_variant_names[v]);
    const long d = size == ref_size ? first_difference(blob, ref, size) : 0;
    CHECK(size == ref_size && d < 0, "%s %s: checkpoint differs from the generic path (double %ld of %zu)",
          s->name, msc_bulk_variant_names[v], d, size / sizeof(double));
    printf("%-24s %-7s %s %zu bytes %s\n", s->name, msc_bulk_variant_names[v], bulk ? "bulk   " : "generic",
           size, d < 0 ? "identical" : "DIFFER");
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
  /* the sessile drop on a wall face above MSC_LBM_OMP_MIN_CELLS: the fused gather + sweep of step.c splits
   * the planes among the threads (slab ends and the wall's z halo planes filled across the split) */
  gpu_scene s;
  REQUIRE(scene_make(3, &s) == 0, "scene 3");
  free(s.phi);
  s.name = "sessile-wall-threads";
  s.lat.n[0] = 40, s.lat.n[1] = 36, s.lat.n[2] = 29;
  scene_plan(&s);
  s.phi = scene_fill_phi(&s, sdf_sessile);
  REQUIRE(s.phi != NULL && scene_cells(&s) >= MSC_LBM_OMP_MIN_CELLS, "sessile-wall-threads");
  s.steps = 12;
  check_scene(&s, NULL);
  free(s.phi);
  /* one fluid at rest from p* = 0: every population stays a (signed) zero */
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
