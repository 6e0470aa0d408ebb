/* msc_fluid_sharp_volume (engine/observe/fluid_observables.c) on fields with a known sharp volume: drops with
 * the equilibrium tanh profile phi = (1 - tanh(2 d / W)) / 2 of radius r (d = |x - c| - r), off-lattice
 * centres, W = 4 and 5, r = 6 ... 16 cells; and a drop cut by a solid plane. Expected: 4/3 pi r^3 (the part
 * outside the solid for the cut drop). Tolerance 1 %: the estimator's own curvature term is 1 / (4 r^2) of
 * the volume (0.7 % at r = 6, first moment l^2 / 24 of the unit clamp, docs/observables.md) plus the
 * lattice's aliasing; sum(phi) is printed next to it (its excess pi^2 W^2 / (16 r^2): 4-43 % here). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "observe/fluid_observables.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static int drop_case(double r, double w, const double c[3], double plane_z) {
  const int n = (int)ceil(2.0 * r + 6.0 * w) + 2;
  const size_t cells = (size_t)n * n * n;
  double *phi = malloc(cells * sizeof *phi);
  uint8_t *solid = calloc(cells, 1);
  REQUIRE(phi && solid, "out of memory");
  double sum = 0.0;
  for (int z = 0; z < n; z++)
    for (int y = 0; y < n; y++)
      for (int x = 0; x < n; x++) {
        const size_t i = ((size_t)z * n + y) * n + x;
        const double dx = x + 0.5 - c[0], dy = y + 0.5 - c[1], dz = z + 0.5 - c[2];
        const double d = sqrt(dx * dx + dy * dy + dz * dz) - r;
        solid[i] = z + 0.5 < plane_z;
        phi[i] = solid[i] ? 0.0 : 0.5 * (1.0 - tanh(2.0 * d / w));
        if (!solid[i]) sum += phi[i];
      }
  msc_cluster_grid g;
  memset(&g, 0, sizeof g);
  g.n[0] = g.n[1] = g.n[2] = n;
  g.solid = solid;
  double v = 0.0;
  msc_error err;
  REQUIRE(msc_fluid_sharp_volume(&g, phi, w, &v, &err) == 0, "%s", err.message);
  /* exact: the ball of radius r above the plane z = plane_z (a spherical cap removed below) */
  const double h = plane_z - (c[2] - r); /* height of the removed cap */
  double exact = 4.0 / 3.0 * M_PI * r * r * r;
  if (h > 0.0) exact -= M_PI * h * h * (3.0 * r - h) / 3.0;
  printf("r %5.2f W %g plane z %5.1f: sharp %9.2f exact %9.2f (%+.2f %%); sum(phi) %9.2f (%+.1f %%)\n", r, w,
         plane_z, v, exact, 100.0 * (v / exact - 1.0), sum, 100.0 * (sum / exact - 1.0));
  CHECK_REL(v, exact, 0.01, "sharp volume of the drop");
  free(phi);
  free(solid);
  return 0;
}

int main(void) {
  const double radii[] = {6.0, 8.3, 12.0, 16.0};
  for (int k = 0; k < 4; k++)
    for (int iw = 0; iw < 2; iw++) {
      const double w = iw ? 5.0 : 4.0, r = radii[k];
      const int n = (int)ceil(2.0 * r + 6.0 * w) + 2;
      const double c[3] = {0.5 * n + 0.31, 0.5 * n - 0.17, 0.5 * n + 0.43};
      REQUIRE(drop_case(r, w, c, -1.0) == 0, "drop case");
    }
  /* a drop cut by a solid floor through its lower half (the phi profile is not changed by the solid here:
   * the estimator only has to ignore solid cells) */
  const double w = 5.0, r = 10.0;
  const int n = (int)ceil(2.0 * r + 6.0 * w) + 2;
  const double c[3] = {0.5 * n + 0.2, 0.5 * n + 0.1, 0.5 * n - 0.3};
  /* the plane on a cell face, so the staircase solid is exactly the half-space z < plane */
  REQUIRE(drop_case(r, w, c, floor(c[2] - 4.0)) == 0, "cut drop case");
  return msc_check_summary();
}
