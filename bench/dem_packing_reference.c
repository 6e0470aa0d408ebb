/* The reference sample of the study (issue 5): 3,750 grains with uniform diameters 80-108 um, packed by
 * msc_packing_generate (confining stress or porosity), then liquid bridges seeded at contacts and near
 * contacts closer than 5 um. Prints the packing time, porosity, stresses and the number of bridges.
 *   dem_packing_reference [stress_pa | p<porosity>] [count] [seed] */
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

int main(int argc, char **argv) {
  if (argc > 1 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
    printf(
        "usage: dem_packing_reference [stress_pa | p<porosity>] [count] [seed]\n"
        "Packs the reference sample (default 3750 grains, diameters 80-108 um, confining stress 1e4 Pa) and\n"
        "seeds bridges at contacts closer than 0, 2, 5 and 10 um; prints times, porosity, stresses, "
        "counts.\n");
    return 0;
  }
  msc_scene s;
  memset(&s, 0, sizeof s);
  for (int a = 0; a < 3; a++) {
    s.size[a] = 2.0e-3;
    s.boundary[a] = MSC_BOUNDARY_WALL;
  }
  msc_material m = {.young_modulus = 7.0e10,
                    .poisson_ratio = 0.25,
                    .friction = 0.5,
                    .density = 2650.0,
                    .restitution = 0.5,
                    .rolling_friction = 0.0,
                    .contact_law = MSC_CONTACT_HERTZ_MINDLIN,
                    .stiffness_normal = NAN};
  s.default_material = m;
  s.packing.enabled = true;
  s.packing.count = argc > 2 ? atoi(argv[2]) : 3750;
  s.packing.diameter_min = 80e-6;
  s.packing.diameter_max = 108e-6;
  s.packing.seed = argc > 3 ? strtoull(argv[3], NULL, 10) : 1;
  s.packing.target_porosity = NAN;
  s.packing.confining_stress = NAN;
  if (argc > 1 && argv[1][0] == 'p')
    s.packing.target_porosity = atof(argv[1] + 1);
  else
    s.packing.confining_stress = argc > 1 ? atof(argv[1]) : 1.0e4;
  msc_error err;
  double t0 = now();
  msc_packing_stats st;
  memset(&st, 0, sizeof st);
  if (msc_packing__generate_ex(&s, &st, &err)) {
    fprintf(stderr, "packing failed: %s (%s)\n", err.message, err.path);
    return 1;
  }
  double t_pack = now() - t0;
  msc_dem *d = NULL;
  if (msc_dem_create(&s, &d, &err)) {
    fprintf(stderr, "create failed: %s\n", err.message);
    return 1;
  }
  double lo[3], hi[3], tot[9], con[9];
  double vbox = msc_dem_sample_box(d, lo, hi), vg = 0.0;
  for (int i = 0; i < s.n_grains; i++) vg += 4.0 / 3.0 * M_PI * pow(s.grains[i].radius, 3);
  msc_dem_stress(d, tot, con);
  printf("grains %d, packing time %.1f s (wall clock)\n", s.n_grains, t_pack);
  printf("compaction: %ld steps of %.3g s (E_pack %.3g Pa); relaxation: %ld steps of %.3g s\n",
         st.steps_compaction, st.dt_compaction, st.e_pack, st.steps_relaxation, st.dt_relaxation);
  printf("box %.4f x %.4f x %.4f mm, porosity %.4f, contacts %d (coordination %.2f)\n", 1e3 * (hi[0] - lo[0]),
         1e3 * (hi[1] - lo[1]), 1e3 * (hi[2] - lo[2]), 1.0 - vg / vbox, msc_dem_n_contacts(d),
         2.0 * msc_dem_n_contacts(d) / s.n_grains);
  printf("wall stress %.5g %.5g %.5g Pa, Love-Weber %.5g %.5g %.5g Pa\n", tot[0], tot[4], tot[8], con[0],
         con[4], con[8]);
  double cut[4] = {0.0, 2e-6, 5e-6, 10e-6};
  for (int k = 0; k < 4; k++) {
    s.seed_at_contacts.enabled = true;
    s.seed_at_contacts.cutoff = cut[k];
    s.seed_at_contacts.volume_each = 1e-14;
    s.seed_at_contacts.target_saturation = NAN;
    msc_bridge *b = NULL;
    int nb = 0;
    double t1 = now();
    if (msc_dem_seed_at_contacts(&s, &b, &nb, &err)) {
      fprintf(stderr, "seeding failed: %s\n", err.message);
      return 1;
    }
    printf("seeding cutoff %.1f um: %d bridges (%.2f per grain) in %.3f s\n", 1e6 * cut[k], nb,
           (double)nb / s.n_grains, now() - t1);
    free(b);
  }
  msc_dem_destroy(d);
  free(s.grains);
  free(s.walls);
  return 0;
}
