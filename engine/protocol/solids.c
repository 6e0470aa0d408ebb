/* Grains and walls as the lattice sees them: lattice units (cells, cells/step) and the owner map that tells
 * which grain each solid cell belongs to (for the clusters' "grains touched"). The backend builds its own
 * solid map with the same rule: a cell is solid when its centre lies inside a sphere (docs/model.md,
 * "Solids"). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "couple/water_init.h"
#include "protocol/run_ctx.h"

int msc_run_build_solids(msc_run_ctx *c, msc_error *err) {
  const msc_scene *s = &c->scene;
  const msc_lattice_params *lat = &c->lat;
  const double dx = lat->dx_si;
  if (c->n_grains > 0 && !c->spheres) {
    c->spheres = calloc((size_t)c->n_grains, sizeof *c->spheres);
    if (!c->spheres) return msc_error_set(err, "", "out of memory for %d grains", c->n_grains);
  }
  /* with a DEM the free grains spin as it integrates them (also right after a restore, before the first
   * step): the scene's angular velocity is only their start; a fixed grain keeps the scene's (a rotating
   * wall, as in scenes without free grains; the DEM holds it at 0) */
  const double *omega_si = c->dem ? msc_dem_angular_velocities(c->dem) : NULL;
  for (int g = 0; g < c->n_grains; g++) {
    msc_solid_sphere *sp = &c->spheres[g];
    for (int a = 0; a < 3; a++) {
      sp->center[a] = (c->position_si[3 * g + a] - lat->origin[a]) / dx;
      sp->velocity[a] = c->velocity_si[3 * g + a] / lat->velocity_scale_si;
      const bool free_spin = omega_si && !s->grains[g].fixed;
      sp->angular_velocity[a] =
          (free_spin ? omega_si[3 * g + a] : s->grains[g].angular_velocity[a]) * lat->dt_si;
    }
    sp->radius = s->grains[g].radius / dx;
    sp->contact_angle_deg = msc_scene_grain_contact_angle(s, g);
  }
  if (s->n_walls > 0 && !c->planes) {
    c->planes = calloc((size_t)s->n_walls, sizeof *c->planes);
    if (!c->planes) return msc_error_set(err, "", "out of memory for %d walls", s->n_walls);
  }
  for (int w = 0; w < s->n_walls; w++) {
    const msc_wall *wall = &s->walls[w];
    msc_solid_plane *pl = &c->planes[w];
    /* with a DEM the wall is where the DEM has moved it (servo, compaction): the scene's offset and velocity
     * are only its start */
    double offset_si = wall->offset,
           velocity_si[3] = {wall->velocity[0], wall->velocity[1], wall->velocity[2]};
    int active = 1;
    if (c->dem) {
      msc_dem_wall_state(c->dem, w, NULL, &offset_si, NULL, &active);
      msc_dem_wall_velocity(c->dem, w, velocity_si);
    }
    double n_dot_origin = 0.0;
    for (int a = 0; a < 3; a++) {
      pl->normal[a] = wall->normal[a];
      pl->velocity[a] = velocity_si[a] / lat->velocity_scale_si;
      n_dot_origin += wall->normal[a] * lat->origin[a];
    }
    pl->offset = (offset_si - n_dot_origin) / dx;
    pl->contact_angle_deg = isnan(wall->contact_angle_deg) ? s->contact_angle_deg : wall->contact_angle_deg;
    /* a removed wall moves to infinity behind the domain: no cell is behind the plane n.x = -inf. A packing's
     * container walls are never in the lattice (msc_wall_in_lattice). Why (docs/stability.md Owed 16): taken
     * away at once, a container wall's slab of solid cells turned fluid in one step, refilled with phi = 0
     * where no neighbour was fluid, next to the liquid that wetted the wall; the sharp step undershot phi
     * below -rho_g / (rho_l - rho_g) (-0.0012 at a lattice density ratio of 833) in the next step, the
     * mixture density went to zero and the fluid speed to 6e5 cells/step. Withdrawn gradually instead
     * (0.02 cells/step), the wall opened one-cell wedges at the grains pressed against it, which diverged
     * the same way (phi -0.007 in a one-cell gap). */
    if ((c->wall_removed && c->wall_removed[w]) || !active || !msc_wall_in_lattice(s, w))
      pl->offset = -INFINITY;
  }
  c->solids.spheres = c->spheres;
  c->solids.n_spheres = c->n_grains;
  c->solids.planes = c->planes;
  c->solids.n_planes = s->n_walls;
  for (int a = 0; a < 3; a++)
    for (int side = 0; side < 2; side++) c->solids.face_contact_angle_deg[a][side] = s->contact_angle_deg;
  return 0;
}

static int wrap(int i, int n) {
  i %= n;
  return i < 0 ? i + n : i;
}

/* Marks each solid cell with the index of the grain whose sphere contains its centre (periodic images
 * included); walls and other solids get -1. Loops over each sphere's bounding box only. */
void msc_run_owner_map(msc_run_ctx *c) {
  if (!c->owner) return;
  const int *n = c->lat.n;
  for (size_t i = 0; i < c->cells; i++) c->owner[i] = -1;
  for (int g = 0; g < c->n_grains; g++) {
    const msc_solid_sphere *sp = &c->spheres[g];
    int lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
      lo[a] = (int)floor(sp->center[a] - sp->radius - 0.5);
      hi[a] = (int)ceil(sp->center[a] + sp->radius - 0.5);
      if (c->lat.boundary[a] != MSC_BOUNDARY_PERIODIC) {
        if (lo[a] < 0) lo[a] = 0;
        if (hi[a] > n[a] - 1) hi[a] = n[a] - 1;
      }
    }
    const double r2 = sp->radius * sp->radius;
    for (int k = lo[2]; k <= hi[2]; k++) {
      const double dz = k + 0.5 - sp->center[2];
      for (int j = lo[1]; j <= hi[1]; j++) {
        const double dy = j + 0.5 - sp->center[1];
        for (int i = lo[0]; i <= hi[0]; i++) {
          const double dxc = i + 0.5 - sp->center[0];
          if (dxc * dxc + dy * dy + dz * dz >= r2) continue;
          const size_t cell = ((size_t)wrap(k, n[2]) * (size_t)n[1] + (size_t)wrap(j, n[1])) * (size_t)n[0] +
                              (size_t)wrap(i, n[0]);
          c->owner[cell] = g;
        }
      }
    }
  }
}
