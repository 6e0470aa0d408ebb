/* The Young-Laplace bridge oracle on the command line, for bench/error_vs_time:
 *   yl_oracle R GAP THETA_DEG VOLUME SIGMA
 * prints one JSON object {force, force_pressure, force_tension, suction, half_filling_angle_deg, neck_radius}
 * (attractive force positive, SI when the input is SI). Exit 1 when no bridge exists. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "young_laplace.h"

int main(int argc, char **argv) {
  if (argc == 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
    printf(
        "usage: %s R GAP THETA_DEG VOLUME SIGMA   (SI)\n"
        "The exact pendular bridge between two equal spheres (Young-Laplace, tests/physics/oracle): prints\n"
        "its force, the pressure and tension parts, the suction and the half-filling angle as JSON.\n",
        argv[0]);
    return 0;
  }
  if (argc != 6) {
    fprintf(stderr, "usage: %s R GAP THETA_DEG VOLUME SIGMA\n", argv[0]);
    return 2;
  }
  msc_yl_input in = {.radius = atof(argv[1]),
                     .separation = atof(argv[2]),
                     .contact_angle_deg = atof(argv[3]),
                     .volume = atof(argv[4]),
                     .surface_tension = atof(argv[5])};
  msc_yl_solution sol;
  msc_error err;
  if (msc_yl_bridge_solve(&in, &sol, &err)) {
    fprintf(stderr, "yl_oracle: %s\n", err.message);
    return 1;
  }
  printf("{\"force\": %.10g, \"force_pressure\": %.10g, \"force_tension\": %.10g, \"suction\": %.10g, "
         "\"half_filling_angle_deg\": %.10g, \"neck_radius\": %.10g}\n",
         sol.force_total, sol.force_pressure, sol.force_tension, sol.suction,
         sol.half_filling_angle_rad * 180.0 / 3.14159265358979323846, sol.neck_radius);
  return 0;
}
