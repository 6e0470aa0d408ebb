/* Cost of one DEM step against the grain count (issue 8: is the DEM on the critical path of a coupled GPU
 * run?). A simple-cubic array of quartz grains, each pressed 0.1 % into its six neighbours (Hertz–Mindlin,
 * friction 0.5), in a periodic box, with small random velocities; times msc_dem_step over a fixed number of
 * steps at the engine's own safe step. One thread (the DEM is serial). Prints a table:
 *   dem_step_bench [steps] [n_side ...]      (default 200 steps, n_side 6 10 14 18 22) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dem/dem_internal.h"
#include "meniscus/dem.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* One array of n^3 grains: returns the seconds per DEM step, or a negative value with the error printed. */
static double time_array(int n, int steps, int *contacts) {
  const double radius_si = 50e-6, spacing_si = 2.0 * radius_si * 0.999;
  msc_scene s;
  memset(&s, 0, sizeof s);
  for (int a = 0; a < 3; a++) {
    s.size[a] = n * spacing_si;
    s.boundary[a] = MSC_BOUNDARY_PERIODIC;
  }
  s.default_material = (msc_material){.young_modulus = 7.0e10,
                                      .poisson_ratio = 0.25,
                                      .friction = 0.5,
                                      .density = 2650.0,
                                      .restitution = 0.5,
                                      .rolling_friction = 0.0,
                                      .contact_law = MSC_CONTACT_HERTZ_MINDLIN,
                                      .stiffness_normal = NAN};
  s.n_grains = n * n * n;
  s.grains = calloc((size_t)s.n_grains, sizeof *s.grains);
  if (!s.grains) return -1.0;
  unsigned long long rng = 12345;
  for (int k = 0; k < n; k++)
    for (int j = 0; j < n; j++)
      for (int i = 0; i < n; i++) {
        msc_grain *g = &s.grains[(k * n + j) * n + i];
        const int idx[3] = {i, j, k};
        for (int a = 0; a < 3; a++) {
          g->center[a] = (idx[a] + 0.5) * spacing_si;
          rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
          g->velocity[a] = 1e-4 * ((double)(rng >> 11) / 9007199254740992.0 - 0.5); /* m/s */
        }
        g->radius = radius_si;
        g->material = s.default_material;
        g->contact_angle_deg = NAN;
      }
  msc_error err;
  msc_dem *d = NULL;
  if (msc_dem_create(&s, &d, &err)) {
    fprintf(stderr, "n %d: create failed: %s\n", n, err.message);
    free(s.grains);
    return -1.0;
  }
  const double dt_si = MSC_DEM_SAFETY * msc_dem_critical_step(d);
  double t_s = -1.0;
  if (msc_dem_step(d, dt_si, NULL, NULL, &err) == 0) { /* first step builds the pair lists */
    const double t0 = now();
    int i = 0;
    for (; i < steps; i++)
      if (msc_dem_step(d, dt_si, NULL, NULL, &err)) break;
    if (i == steps) t_s = (now() - t0) / steps;
  }
  if (t_s < 0) fprintf(stderr, "n %d: step failed: %s\n", n, err.message);
  *contacts = msc_dem_n_contacts(d);
  msc_dem_destroy(d);
  free(s.grains);
  return t_s;
}

int main(int argc, char **argv) {
  if (argc > 1 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
    printf("usage: dem_step_bench [steps] [n_side ...]\n"
           "Times one DEM step (serial) for n_side^3 grains in contact; default 200 steps, n_side 6 10 14 18 "
           "22.\n");
    return 0;
  }
  const int steps = argc > 1 ? atoi(argv[1]) : 200;
  int sides[16] = {6, 10, 14, 18, 22}, n_sides = 5;
  if (argc > 2) {
    n_sides = 0;
    for (int a = 2; a < argc && n_sides < 16; a++) sides[n_sides++] = atoi(argv[a]);
  }
  printf("| grains | contacts | DEM step (us) | per grain (ns) |\n|---|---|---|---|\n");
  for (int k = 0; k < n_sides; k++) {
    int contacts = 0;
    const double t = time_array(sides[k], steps, &contacts);
    if (t < 0) return 1;
    const int ng = sides[k] * sides[k] * sides[k];
    printf("| %d | %d | %.1f | %.1f |\n", ng, contacts, 1e6 * t, 1e9 * t / ng);
  }
  return 0;
}
