/* Small verification scenes shared by the CPU = GPU comparison and the GPU sanity checks: lattice parameters,
 * plans, solids and initial phi filled by hand in lattice units (docs/model.md), so the backends are tested
 * alone. */
#ifndef MSC_TEST_GPU_SCENES_H
#define MSC_TEST_GPU_SCENES_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "meniscus/backend.h"

typedef struct gpu_scene {
  const char *name;
  msc_lattice_params lat;
  msc_plan plan;
  msc_solid_sphere spheres[4];
  int n_spheres;
  msc_solid_plane planes[2];
  int n_planes;
  double face_deg[3][2];
  double *phi; /* initial phase field, NULL for one fluid */
  long steps;
  int moving; /* spheres move by their velocity; set_solids every `resolid` steps */
  int resolid;
  int volume_change; /* change_volume(+dv) at steps/3 and (-dv/2) at 2 steps/3 */
  double dv;
} gpu_scene;

static inline double scene_profile(double s, double width) {
  return 0.5 * (1.0 + tanh(2.0 * s / width));
}

static inline void scene_lat(msc_lattice_params *l, int nx, int ny, int nz, int n_fluids, double ratio,
                             double nu_l, double nu_g) {
  memset(l, 0, sizeof *l);
  l->n[0] = nx, l->n[1] = ny, l->n[2] = nz;
  l->dx_si = 1, l->dt_si = 1;
  l->n_fluids = n_fluids;
  l->rho_liquid_lat = 1.0;
  l->rho_gas_lat = n_fluids == 2 ? 1.0 / ratio : 1.0;
  l->nu_liquid_lat = nu_l;
  l->nu_gas_lat = n_fluids == 2 ? nu_g : nu_l;
  l->tau_liquid = 3 * nu_l + 0.5;
  l->tau_gas = 3 * l->nu_gas_lat + 0.5;
  l->sigma_lat = 0.01;
  l->width_lat = 4;
  l->mobility_lat = 0.05;
  l->tau_phase = l->mobility_lat / 0.25 + 0.5;
  l->beta_lat = 12 * l->sigma_lat / l->width_lat;
  l->kappa_lat = 1.5 * l->sigma_lat * l->width_lat;
  l->lattice = MSC_LATTICE_D3Q19;
  l->phase_lattice = MSC_LATTICE_D3Q7;
  l->collision = MSC_COLLISION_MRT;
  l->viscosity_interpolation = MSC_VISC_LINEAR;
}

static inline void scene_plan(gpu_scene *s) {
  msc_plan *p = &s->plan;
  const msc_lattice_params *l = &s->lat;
  memset(p, 0, sizeof *p);
  p->lattice = true;
  p->phase_field = l->n_fluids == 2;
  p->solids = s->n_spheres + s->n_planes > 0;
  int walls = 0;
  for (int d = 0; d < 3; d++) walls |= l->boundary[d] == MSC_BOUNDARY_WALL;
  p->wetting = p->phase_field && (p->solids || walls);
  p->grain_forces = s->n_spheres > 0;
  p->moving_solids = s->moving;
  p->volume_change = s->volume_change;
  p->body_force = l->gravity_lat[0] != 0 || l->gravity_lat[1] != 0 || l->gravity_lat[2] != 0;
  p->q_hydro = l->lattice == MSC_LATTICE_D3Q27 ? 27 : 19;
  p->q_phase = p->phase_field ? (l->phase_lattice == MSC_LATTICE_D3Q15 ? 15 : 7) : 0;
  p->cells = (size_t)l->n[0] * l->n[1] * l->n[2];
}

static inline size_t scene_cells(const gpu_scene *s) {
  return (size_t)s->lat.n[0] * s->lat.n[1] * s->lat.n[2];
}

static inline void scene_solids(const gpu_scene *s, msc_solids *out) {
  memset(out, 0, sizeof *out);
  out->spheres = s->spheres;
  out->n_spheres = s->n_spheres;
  out->planes = s->planes;
  out->n_planes = s->n_planes;
  memcpy(out->face_contact_angle_deg, s->face_deg, sizeof s->face_deg);
}

/* phi from a signed distance function evaluated at each cell centre */
typedef double (*scene_sdf)(const gpu_scene *s, double x, double y, double z);
static inline double *scene_fill_phi(gpu_scene *s, scene_sdf f) {
  const int nx = s->lat.n[0], ny = s->lat.n[1], nz = s->lat.n[2];
  double *phi = malloc(scene_cells(s) * sizeof *phi);
  if (!phi) return NULL;
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++)
        phi[x + (size_t)nx * (y + (size_t)ny * z)] =
            scene_profile(f(s, x + 0.5, y + 0.5, z + 0.5), s->lat.width_lat);
  return phi;
}

static double sdf_drop_centre(const gpu_scene *s, double x, double y, double z) {
  const double cx = s->lat.n[0] / 2.0, cy = s->lat.n[1] / 2.0, cz = s->lat.n[2] / 2.0;
  return s->dv - sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz)); /* dv holds R here */
}

static double sdf_sessile(const gpu_scene *s, double x, double y, double z) {
  const double cx = s->lat.n[0] / 2.0, cy = s->lat.n[1] / 2.0;
  return 9.0 - sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - 2.0) * (z - 2.0));
}

static double sdf_layer(const gpu_scene *s, double x, double y, double z) {
  (void)x, (void)z;
  return s->lat.n[1] / 2.0 - y; /* liquid below the middle */
}

static double sdf_bridge(const gpu_scene *s, double x, double y, double z) {
  /* a liquid cylinder of radius 6 along x between the two sphere centres */
  const double cy = s->spheres[0].center[1], cz = s->spheres[0].center[2];
  const double r = sqrt((y - cy) * (y - cy) + (z - cz) * (z - cz));
  const double x0 = s->spheres[0].center[0], x1 = s->spheres[1].center[0];
  const double ax = x < x0 ? x0 - x : x > x1 ? x - x1 : 0;
  return 6.0 - fmax(r, 6.0 + ax);
}

enum { SCENE_COUNT = 11 };

/* the interface width W (the engine's default is 5 since 2026-12-12) with the free-energy coefficients */
static inline void scene_width(msc_lattice_params *l, double w) {
  l->width_lat = w;
  l->beta_lat = 12 * l->sigma_lat / w;
  l->kappa_lat = 1.5 * l->sigma_lat * w;
}

/* Builds scene k (0 .. SCENE_COUNT-1); returns 0 on success. Sizes are small: both backends run them in
 * seconds. */
static inline int scene_make(int k, gpu_scene *s) {
  memset(s, 0, sizeof *s);
  for (int d = 0; d < 3; d++) s->face_deg[d][0] = s->face_deg[d][1] = 90;
  switch (k) {
  case 0: /* Laplace drop, density ratio 1000 */
    s->name = "laplace-1000";
    scene_lat(&s->lat, 32, 32, 32, 2, 1000, 0.1, 0.1);
    s->dv = 8; /* radius */
    s->phi = scene_fill_phi(s, sdf_drop_centre);
    s->steps = 300;
    break;
  case 1: /* the other kernel variants: D3Q27 + D3Q15, harmonic viscosity */
    s->name = "laplace-q27-q15";
    scene_lat(&s->lat, 24, 24, 24, 2, 100, 0.05, 0.2);
    s->lat.lattice = MSC_LATTICE_D3Q27;
    s->lat.phase_lattice = MSC_LATTICE_D3Q15;
    s->lat.tau_phase = s->lat.mobility_lat * 3.0 + 0.5; /* cs2 = 1/3 */
    s->lat.viscosity_interpolation = MSC_VISC_HARMONIC;
    s->dv = 6;
    s->phi = scene_fill_phi(s, sdf_drop_centre);
    s->steps = 200;
    break;
  case 2: /* BGK collision (fallback) at a moderate density ratio */
    s->name = "laplace-bgk-10";
    scene_lat(&s->lat, 24, 24, 24, 2, 10, 0.1, 0.1);
    s->lat.collision = MSC_COLLISION_BGK;
    s->dv = 6;
    s->phi = scene_fill_phi(s, sdf_drop_centre);
    s->steps = 200;
    break;
  case 3: /* sessile drop on the low z face (wall axis), theta = 60 there */
    s->name = "sessile-wall-60";
    scene_lat(&s->lat, 32, 32, 20, 2, 1000, 0.1, 0.1);
    s->lat.boundary[2] = MSC_BOUNDARY_WALL;
    s->face_deg[2][0] = 60;
    s->phi = scene_fill_phi(s, sdf_sessile);
    s->steps = 300;
    break;
  case 4: /* layered Poiseuille: walls in y, liquid below gas, uniform drive along x, gravity along -y */
    s->name = "poiseuille-layered";
    scene_lat(&s->lat, 4, 32, 4, 2, 10, 0.1, 0.05);
    s->lat.boundary[1] = MSC_BOUNDARY_WALL;
    s->lat.body_force_lat[0] = 1e-6;
    s->lat.gravity_lat[1] = -1e-6;
    s->phi = scene_fill_phi(s, sdf_layer);
    s->steps = 400;
    break;
  case 5: /* fixed-sphere doublet with a liquid bridge, theta = 40 on the spheres */
    s->name = "doublet-bridge";
    scene_lat(&s->lat, 48, 32, 32, 2, 1000, 0.1, 0.1);
    s->n_spheres = 2;
    for (int i = 0; i < 2; i++) {
      s->spheres[i].center[0] = i ? 33.5 : 14.5;
      s->spheres[i].center[1] = 16.0;
      s->spheres[i].center[2] = 16.0;
      s->spheres[i].radius = 8.0;
      s->spheres[i].contact_angle_deg = 40;
    }
    s->phi = scene_fill_phi(s, sdf_bridge);
    s->steps = 300;
    break;
  case 6: /* the doublet under condensation then evaporation (volume change operator) */
    if (scene_make(5, s)) return -1;
    s->name = "doublet-volume-change";
    s->volume_change = 1;
    s->dv = 300;
    s->steps = 300;
    break;
  case 7: /* one fluid: channel between a plane and a wall face, a fixed sphere in the flow (drag) */
    s->name = "single-phase-sphere";
    scene_lat(&s->lat, 32, 24, 24, 1, 1, 0.1, 0.1);
    s->lat.boundary[2] = MSC_BOUNDARY_WALL;
    s->lat.body_force_lat[0] = 1e-5;
    s->n_spheres = 1;
    s->spheres[0].center[0] = 16, s->spheres[0].center[1] = 12, s->spheres[0].center[2] = 12;
    s->spheres[0].radius = 5;
    s->n_planes = 1;
    s->planes[0].normal[1] = 1.0; /* y > 2 is fluid */
    s->planes[0].offset = 2.0;
    s->steps = 300;
    break;
  case 8: /* a moving sphere through a liquid layer: moving walls, uncovered cells refilled */
    s->name = "moving-sphere";
    scene_lat(&s->lat, 32, 24, 24, 2, 10, 0.1, 0.1);
    s->n_spheres = 1;
    s->spheres[0].center[0] = 10.3, s->spheres[0].center[1] = 12.2, s->spheres[0].center[2] = 12.1;
    s->spheres[0].radius = 5;
    s->spheres[0].velocity[0] = 0.02;
    s->spheres[0].angular_velocity[2] = 0.002;
    s->spheres[0].contact_angle_deg = 70;
    s->moving = 1;
    s->resolid =
        11; /* odd: in place, each set_solids meets the ODD layout (the link swap with the old map) */
    s->phi = scene_fill_phi(s, sdf_layer);
    s->steps = 300;
    break;
  case 9: /* the layered Poiseuille with the density-weighting link force (walls: the wrap pull), W = 5 */
    if (scene_make(4, s)) return -1;
    free(s->phi);
    s->name = "poiseuille-link-w5";
    s->lat.density_link_force = 1;
    scene_width(&s->lat, 5);
    s->phi = scene_fill_phi(s, sdf_layer);
    break;
  case 10: /* the doublet with the link force (solid links: the masked pull), W = 5 */
    if (scene_make(5, s)) return -1;
    free(s->phi);
    s->name = "doublet-link-w5";
    s->lat.density_link_force = 1;
    scene_width(&s->lat, 5);
    s->phi = scene_fill_phi(s, sdf_bridge);
    break;
  default:
    return -1;
  }
  scene_plan(s);
  return s->lat.n_fluids == 2 && !s->phi ? -1 : 0;
}

#endif
