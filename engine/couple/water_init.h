/* Initial water (private to the engine): the phase field phi at the start of a run, from the scene's bridges,
 * droplets and "saturated" fill (docs/observables.md, "Initial water"). */
#ifndef MSC_COUPLE_WATER_INIT_H
#define MSC_COUPLE_WATER_INIT_H

#include "meniscus/error.h"
#include "meniscus/scene.h"
#include "meniscus/units.h"

/* Whether scene wall w is part of the lattice. The six container walls of a generated packing are not: they
 * hold the grains in the DEM only (no solid slab, no wetting; docs/dem.md "Wet assemblies", docs/stability.md
 * Owed 16), so the liquid never touches them and removing them changes no lattice cell. */
bool msc_wall_in_lattice(const msc_scene *scene, int w);

/* Fills phi (lat->n[0] * n[1] * n[2] values, [z][y][x], cell i centred at origin + (i + 1/2) dx) with
 *  - saturated scenes: 1 in every fluid cell;
 *  - each bridge: the region within r_b of the segment joining the two grain centres (minimum image across
 *    periodic faces), outside the solids, with a tanh profile of width W = lat->width_lat in the signed
 *    distance; r_b is found by bisection so that the liquid it adds, sum(phi) dx^3 over fluid cells, equals
 * the bridge volume (bridges are added in order, each counting only what it adds to the field so far);
 *  - each droplet: a sphere with the same profile (its volume is what the radius gives, less any part inside
 *    solids);
 *  phi = 0 in solid cells (cell centre inside a grain, or behind a wall plane of the lattice).
 * Seeding at contacts is expected to have been turned into droplets by the caller. */
int msc_water_init_phi(const msc_scene *scene, const msc_lattice_params *lat, double *phi, msc_error *err);

/* Sum of phi over the fluid cells of the same solid rule, times dx^3 (m^3): what the run will report as the
 * liquid volume of the field at its start. */
double msc_water_volume_si(const msc_scene *scene, const msc_lattice_params *lat, const double *phi);

#endif
