/* The density-weighting link force (docs/model.md 3.1, "interface_force": "link") through the bulk fast path
 * of the CPU step (engine/lbm/step_bulk_kernel.h) against the generic path of step.c (cell_forces_moments):
 * every two-phase scene of tests/gpu/scenes.h with the link force switched on (drops at ratio 1000, 100 and
 * 10, D3Q27 + D3Q15 with harmonic viscosity, BGK, a sessile drop on a wall face, the layered Poiseuille
 * between walls, the bridge doublet, the volume change, a moving sphere) plus a drop in a box closed by walls
 * on all three axes, off-centre towards the x = 0 face (links beyond the x faces at the row ends: no density
 * jump), D3Q19 and D3Q27. Run with every SIMD variant this CPU has and with the generic path only.
 * Tolerance: none, the checkpoint blobs (populations, phi, step, reference density) must be byte-identical:
 * the bulk kernel does the same floating-point operations in the same order (step_bulk_kernel.h), and the
 * checkpoint restore must continue bit-identically whichever path ran (docs/model.md section 12).
 * The scenes with the link force already in scenes.h (poiseuille-link-w5, doublet-link-w5) are in
 * unit_lbm_bulk_identity. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "lbm_bulk_run.h"

/* largest |a - b| over the doubles of two blobs of one size (0 when identical) */
static double max_abs_difference(const void *a, const void *b, size_t size) {
  const double *x = a, *y = b;
  double m = 0;
  for (size_t i = 0; i < size / sizeof(double); i++) {
    const double d = fabs(x[i] - y[i]);
    if (!(d <= m)) m = d;
  }
  return m;
}

static void check_scene(const gpu_scene *s) {
  size_t ref_size = 0;
  int bulk_ref = 0, link = 0;
  void *ref = run_variant(s, NULL, MSC_LBM_KERNEL_GENERIC, &ref_size, &bulk_ref, &link);
  CHECK(ref != NULL, "%s: the generic run failed", s->name);
  if (!ref) return;
  CHECK(!bulk_ref, "%s: the generic variant must not take the bulk path", s->name);
  CHECK(link, "%s: the link force is not on", s->name);
  for (int v = 0; v < MSC_BULK_VARIANTS; v++) {
    if (!msc_lbm_bulk_supported(msc_bulk_variants[v])) {
      printf("%-24s %-7s not supported by this CPU: not run\n", s->name, msc_bulk_variant_names[v]);
      continue;
    }
    size_t size = 0;
    int bulk = 0;
    void *blob = run_variant(s, NULL, msc_bulk_variants[v], &size, &bulk, &link);
    CHECK(blob != NULL, "%s %s: run failed", s->name, msc_bulk_variant_names[v]);
    if (!blob) continue;
    CHECK(bulk, "%s %s: the bulk path is not taken with the link force", s->name, msc_bulk_variant_names[v]);
    const long d = size == ref_size ? first_difference(blob, ref, size) : 0;
    CHECK(size == ref_size && d < 0, "%s %s: checkpoint differs from the generic path (double %ld of %zu)",
          s->name, msc_bulk_variant_names[v], d, size / sizeof(double));
    printf("%-24s %-7s %s %zu bytes %s", s->name, msc_bulk_variant_names[v], bulk ? "bulk   " : "generic",
           size, d < 0 ? "identical\n" : "DIFFER");
    if (d >= 0 && size == ref_size) printf(" (max |difference| %.3g)\n", max_abs_difference(blob, ref, size));
    free(blob);
  }
  free(ref);
}

int main(void) {
  for (int k = 0; k < SCENE_COUNT; k++) {
    gpu_scene s;
    REQUIRE(scene_make(k, &s) == 0, "scene %d", k);
    if (s.lat.n_fluids == 2 && !s.lat.density_link_force) {
      s.lat.density_link_force = 1;
      check_scene(&s);
    }
    free(s.phi);
  }
  /* a drop in a box closed by walls on every axis, 4 cells from the x = 0 face (theta 60 there) */
  for (int q27 = 0; q27 < 2; q27++) {
    gpu_scene s;
    memset(&s, 0, sizeof s);
    for (int d = 0; d < 3; d++) s.face_deg[d][0] = s.face_deg[d][1] = 90;
    s.face_deg[0][0] = 60;
    s.name = q27 ? "walled-drop-link-q27" : "walled-drop-link";
    scene_lat(&s.lat, 27, 22, 20, 2, 1000, 0.1, 0.1);
    if (q27) s.lat.lattice = MSC_LATTICE_D3Q27;
    for (int d = 0; d < 3; d++) s.lat.boundary[d] = MSC_BOUNDARY_WALL;
    s.lat.density_link_force = 1;
    s.dv = 6; /* radius; the centre is moved below */
    s.phi = malloc(scene_cells(&s) * sizeof *s.phi);
    REQUIRE(s.phi != NULL, "out of memory");
    for (int z = 0; z < 20; z++)
      for (int y = 0; y < 22; y++)
        for (int x = 0; x < 27; x++) {
          const double dx = x + 0.5 - 10.0, dy = y + 0.5 - 11.0, dz = z + 0.5 - 10.0;
          s.phi[x + 27 * (y + 22 * (size_t)z)] =
              scene_profile(s.dv - sqrt(dx * dx + dy * dy + dz * dz), s.lat.width_lat);
        }
    s.steps = STEPS;
    scene_plan(&s);
    check_scene(&s);
    free(s.phi);
  }
  return msc_check_summary();
}
