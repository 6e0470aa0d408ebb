/* The cells the condensation operator may change (engine/lbm/volume_mask.c, docs/model.md section 8):
 *   1. the separable Chebyshev dilation equals a brute-force one on random flags, for periodic and clipped
 *      axes and windows wider than the axis (exact: boolean);
 *   2. on a CPU lattice with a drop and a haze of phi = 0.02 (gas) / 0.98 (liquid slab interior) more than
 *      2 W away from every interface, change_volume(+V) and (-V) add exactly V (to 1e-9 of it, the
 *      operator's own passes) and leave every haze cell bit for bit as it was, while the drop's interface
 *      moves. Before the mask the haze was scaled by k = e^(4A/W) per call (docs/stability.md item 22). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "lbm/volume_mask.h"
#include "lbm_setup.h"
#include "observe/dilate.h"

static int brute_check(unsigned seed) {
  int failures = 0;
  for (int trial = 0; trial < 40; trial++) {
    seed = seed * 1103515245u + 12345u;
    const int n[3] = {3 + (int)(seed >> 8) % 9, 2 + (int)(seed >> 12) % 8, 1 + (int)(seed >> 16) % 7};
    const bool periodic[3] = {(seed >> 3) & 1, (seed >> 4) & 1, (seed >> 5) & 1};
    const int r = 1 + (int)(seed >> 20) % 5;
    const size_t cells = (size_t)n[0] * n[1] * n[2];
    uint8_t *flags = calloc(cells, 1), *orig = calloc(cells, 1), *tmp = calloc(cells, 1),
            *mask = calloc(cells, 1);
    for (size_t c = 0; c < cells; c++) {
      seed = seed * 1103515245u + 12345u;
      orig[c] = flags[c] = ((seed >> 16) % 23) == 0;
    }
    const size_t count = msc_dilate_chebyshev(flags, tmp, n, periodic, r, 0, n[2], mask);
    size_t want_count = 0, wrong = 0;
    for (int z = 0; z < n[2]; z++)
      for (int y = 0; y < n[1]; y++)
        for (int x = 0; x < n[0]; x++) {
          const int p[3] = {x, y, z};
          uint8_t want = 0;
          for (size_t c = 0; c < cells && !want; c++) {
            const int q[3] = {(int)(c % n[0]), (int)(c / n[0] % n[1]), (int)(c / ((size_t)n[0] * n[1]))};
            if (!orig[c]) continue;
            int far = 0;
            for (int d = 0; d < 3; d++) {
              int dist = abs(p[d] - q[d]);
              if (periodic[d] && n[d] - dist < dist) dist = n[d] - dist;
              far |= dist > r;
            }
            want = !far;
          }
          want_count += want;
          wrong += mask[((size_t)z * n[1] + y) * n[0] + x] != want;
        }
    if (wrong || count != want_count) {
      printf("dilation %dx%dx%d periodic %d%d%d r %d: %zu cells differ from brute force\n", n[0], n[1], n[2],
             periodic[0], periodic[1], periodic[2], r, wrong);
      failures++;
    }
    free(flags);
    free(orig);
    free(tmp);
    free(mask);
  }
  printf("dilation against brute force: 40 random cases, %d wrong\n", failures);
  return failures;
}

int main(void) {
  CHECK(brute_check(7u) == 0, "the separable dilation differs from the brute-force one");

  /* 96 x 24 x 24 periodic, W = 4 (mask radius 8): a drop of R = 6 at x = 12 and a liquid slab x in [56, 92)
   * whose interior holds phi = 0.98 haze; the gas beyond 10 cells of every interface holds phi = 0.02 */
  const int nx = 96, ny = 24, nz = 24;
  const double W = 4, R = 6;
  msc_lattice_params l;
  lbm_test_lat(&l, nx, ny, nz, 1000, 0.01, 0.15, 0.01, W, 0.05);
  msc_plan p;
  lbm_test_plan(&p, &l, 1, 0);
  msc_error err;
  msc_backend *b;
  LBM_TRY(msc_backend_cpu.create(&l, &p, 0, &b, &err));
  const size_t n = (size_t)nx * ny * nz;
  double *phi = malloc(n * sizeof *phi), *after = malloc(n * sizeof *after);
  uint8_t *haze = calloc(n, 1);
  size_t n_haze = 0;
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        const size_t c = x + (size_t)nx * (y + (size_t)ny * z);
        const double r = sqrt(pow(x + 0.5 - 12, 2) + pow(y + 0.5 - 12, 2) + pow(z + 0.5 - 12, 2));
        /* distance into the slab from its nearer face (positive inside) */
        const double ds = fmin(x + 0.5 - 56, 92 - (x + 0.5));
        double v = fmax(lbm_test_profile(R - r, W), lbm_test_profile(ds, W));
        /* Chebyshev distance to the drop's and the slab's interfaces above 2 W + 2: haze */
        const double far_drop = fmax(fmax(fabs(x + 0.5 - 12), fabs(y + 0.5 - 12)), fabs(z + 0.5 - 12)) - R;
        const bool gas_far = far_drop > 2 * W + 2 && fabs(ds) > 2 * W + 2 && ds < 0;
        const bool liquid_far = ds > 2 * W + 2;
        if (gas_far) v = 0.02;
        if (liquid_far) v = 0.98;
        haze[c] = gas_far || liquid_far;
        n_haze += haze[c];
        phi[c] = v;
      }
  LBM_TRY(msc_backend_cpu.init_fields(b, phi, NULL, &err));
  printf("%zu haze cells of %zu\n", n_haze, n);
  CHECK(n_haze > n / 10, "the scene has too few haze cells (%zu)", n_haze);
  const double dv[2] = {+40.0, -40.0};
  for (int k = 0; k < 2; k++) {
    msc_reduction r0 = {0}, r1 = {0};
    LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_PHI, phi, &err));
    LBM_TRY(msc_backend_cpu.reduce(b, &r0, &err));
    double applied = 0;
    LBM_TRY(msc_backend_cpu.change_volume(b, dv[k], &applied, &err));
    LBM_TRY(msc_backend_cpu.reduce(b, &r1, &err));
    LBM_TRY(msc_backend_cpu.fetch_field(b, MSC_FIELD_PHI, after, &err));
    size_t haze_changed = 0, moved = 0;
    for (size_t c = 0; c < n; c++) {
      if (haze[c] && after[c] != phi[c]) haze_changed++;
      if (!haze[c] && fabs(after[c] - phi[c]) > 1e-3) moved++;
    }
    printf("change_volume(%+.0f): applied %.12g, sum(phi) changed by %.12g; haze cells changed %zu, "
           "interface cells moved by > 1e-3: %zu\n",
           dv[k], applied, r1.volume_liquid - r0.volume_liquid, haze_changed, moved);
    CHECK(fabs(applied - dv[k]) < 1e-9 * fabs(dv[k]), "applied %.12g of %g", applied, dv[k]);
    CHECK(fabs(r1.volume_liquid - r0.volume_liquid - dv[k]) < 1e-8, "sum(phi) changed by %.12g",
          r1.volume_liquid - r0.volume_liquid);
    CHECK(haze_changed == 0, "%zu haze cells far from every interface changed", haze_changed);
    CHECK(moved > 100, "only %zu cells near the interfaces moved", moved);
  }
  msc_backend_cpu.destroy(b);
  free(phi);
  free(after);
  free(haze);
  return msc_check_summary();
}
