/* The scene model's life cycle (defaults, deep copy, free) and small helpers shared by validation, units and
 * plan. Defaults live here, in one place, so a scene built in C and one parsed from JSON agree. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "meniscus/scene.h"

static void material_defaults(msc_material *m) {
  m->young_modulus = 7.0e10; /* Pa, glass/quartz-like */
  m->poisson_ratio = 0.25;
  m->friction = 0.5;
  m->density = 2650.0; /* kg/m^3, quartz */
  m->restitution = 0.5;
  m->rolling_friction = 0.0;
}

void msc_scene_init(msc_scene *scene) {
  if (!scene) return;
  memset(scene, 0, sizeof *scene);
  strcpy(scene->name, "unnamed");
  for (int a = 0; a < 3; a++) {
    scene->size[a] = 1.0e-3; /* m: a 1 mm periodic box */
    scene->origin[a] = 0.0;
    scene->boundary[a] = MSC_BOUNDARY_PERIODIC;
    scene->gravity[a] = 0.0;
  }
  scene->n_fluids = 0;
  scene->liquid.density = 1000.0; /* kg/m^3, water: only read when n_fluids >= 1 */
  scene->liquid.viscosity = 1.0e-3;
  scene->gas.density = 1.2; /* kg/m^3, air: only read when n_fluids == 2 */
  scene->gas.viscosity = 1.8e-5;
  scene->surface_tension = NAN; /* N/m: must be given with two fluids */
  material_defaults(&scene->default_material);
  scene->contact_angle_deg = 90.0;
  scene->packing.enabled = false;
  scene->packing.seed = 1;
  scene->packing.diameter_min = NAN;
  scene->packing.diameter_max = NAN;
  scene->packing.target_porosity = NAN;
  scene->packing.confining_stress = NAN;
  scene->seed_at_contacts.enabled = false;
  scene->seed_at_contacts.cutoff = NAN;
  scene->seed_at_contacts.volume_each = NAN;
  scene->seed_at_contacts.target_saturation = NAN;
  scene->saturated = false;

  msc_numerics *nu = &scene->numerics;
  nu->cells_per_radius = 8.0; /* measured for bridge forces at W = 4 (docs/spec.md) */
  nu->dx = NAN;
  nu->interface_width_cells = 5.0; /* W = 4 misses the Laplace law by 3-5 % (docs/model.md 11) */
  nu->lattice = MSC_LATTICE_D3Q19;
  nu->phase_lattice = MSC_LATTICE_D3Q7;
  nu->collision = MSC_COLLISION_MRT;
  nu->viscosity_interpolation = MSC_VISC_LINEAR;
  nu->equilibrium_tolerance = 1.0e-4;
  nu->max_steps_per_stage = 20000;
  nu->runaway_speed_lat = 0.35; /* cells/step: Mach ~0.6 on D3Q19, far above the stability report's 0.173 */
  nu->surface_tension_lattice = 0.01;
  nu->tau_liquid = 0.8;
  nu->mobility_lattice = 0.05;
  nu->density_ratio_lattice = NAN;

  scene->record.every_steps = 200;
  scene->record.snapshot_mode = MSC_SNAPSHOT_NONE;
  scene->record.snapshot_every_steps = 0;
  scene->record.snapshot_fields = 0;
  /* "true" means "when applicable": the plan only records grains/stress with grains and clusters with two
   * fluids. The spec parser narrows these to what the scene has when the user leaves them out. */
  scene->record.grains = true;
  scene->record.clusters = true;
  scene->record.stress = true;

  scene->device.kind = MSC_DEVICE_AUTO;
  scene->device.index = -1;
  scene->ranks = 1;
  scene->spec_json = NULL;
}

static void free_stages(msc_stage *stages, int n) {
  if (!stages) return;
  for (int i = 0; i < n; i++) {
    free(stages[i].walls);
    free(stages[i].saturations);
  }
  free(stages);
}

void msc_scene_free(msc_scene *scene) {
  if (!scene) return;
  free(scene->grains);
  free(scene->walls);
  free(scene->bridges);
  free(scene->droplets);
  free_stages(scene->stages, scene->n_stages);
  free(scene->spec_json);
  msc_scene_init(scene);
}

/* Copies n elements of size sz; NULL (and success) for an empty array. */
static int dup_array(void **dst, const void *src, size_t n, size_t sz) {
  *dst = NULL;
  if (n == 0 || !src) return 0;
  *dst = malloc(n * sz);
  if (!*dst) return -1;
  memcpy(*dst, src, n * sz);
  return 0;
}

int msc_scene_copy(msc_scene *dst, const msc_scene *src, msc_error *err) {
  if (!dst || !src) return msc_error_set(err, "", "msc_scene_copy: NULL argument");
  msc_scene tmp = *src;
  tmp.grains = NULL;
  tmp.walls = NULL;
  tmp.bridges = NULL;
  tmp.droplets = NULL;
  tmp.stages = NULL;
  tmp.n_stages = 0;
  tmp.spec_json = NULL;
  int rc = 0;
  rc |= dup_array((void **)&tmp.grains, src->grains, src->n_grains > 0 ? (size_t)src->n_grains : 0,
                  sizeof *src->grains);
  rc |= dup_array((void **)&tmp.walls, src->walls, src->n_walls > 0 ? (size_t)src->n_walls : 0,
                  sizeof *src->walls);
  rc |= dup_array((void **)&tmp.bridges, src->bridges, src->n_bridges > 0 ? (size_t)src->n_bridges : 0,
                  sizeof *src->bridges);
  rc |= dup_array((void **)&tmp.droplets, src->droplets, src->n_droplets > 0 ? (size_t)src->n_droplets : 0,
                  sizeof *src->droplets);
  if (rc == 0 && src->n_stages > 0 && src->stages) {
    tmp.stages = calloc((size_t)src->n_stages, sizeof *tmp.stages);
    if (!tmp.stages) {
      rc = -1;
    } else {
      tmp.n_stages = src->n_stages;
      for (int i = 0; i < src->n_stages && rc == 0; i++) {
        tmp.stages[i] = src->stages[i];
        tmp.stages[i].walls = NULL;
        tmp.stages[i].saturations = NULL;
        rc |= dup_array((void **)&tmp.stages[i].walls, src->stages[i].walls,
                        src->stages[i].n_walls > 0 ? (size_t)src->stages[i].n_walls : 0, sizeof(int));
        rc |= dup_array((void **)&tmp.stages[i].saturations, src->stages[i].saturations,
                        src->stages[i].n_saturations > 0 ? (size_t)src->stages[i].n_saturations : 0,
                        sizeof(double));
      }
    }
  }
  if (rc == 0 && src->spec_json) {
    size_t n = strlen(src->spec_json);
    tmp.spec_json = malloc(n + 1);
    if (!tmp.spec_json)
      rc = -1;
    else
      memcpy(tmp.spec_json, src->spec_json, n + 1);
  }
  if (rc != 0) {
    msc_scene_free(&tmp);
    return msc_error_set(err, "", "msc_scene_copy: out of memory");
  }
  *dst = tmp;
  return 0;
}

double msc_scene_min_radius(const msc_scene *scene) {
  if (!scene) return NAN;
  double r_min = NAN;
  for (int i = 0; i < scene->n_grains; i++) {
    double r = scene->grains[i].radius;
    if (isnan(r_min) || r < r_min) r_min = r;
  }
  /* a generated packing's smallest grain counts too: the lattice must resolve it */
  if (scene->packing.enabled && isfinite(scene->packing.diameter_min)) {
    double r = 0.5 * scene->packing.diameter_min;
    if (isnan(r_min) || r < r_min) r_min = r;
  }
  return r_min;
}

double msc_scene_grain_contact_angle(const msc_scene *scene, int grain) {
  if (!scene) return NAN;
  if (grain >= 0 && grain < scene->n_grains && !isnan(scene->grains[grain].contact_angle_deg))
    return scene->grains[grain].contact_angle_deg;
  return scene->contact_angle_deg;
}

const char *msc_stage_kind_name(msc_stage_kind kind) {
  switch (kind) {
  case MSC_STAGE_EQUILIBRATE:
    return "equilibrate";
  case MSC_STAGE_RUN:
    return "run";
  case MSC_STAGE_HOLD:
    return "hold";
  case MSC_STAGE_CONDENSE:
    return "condense";
  case MSC_STAGE_EVAPORATE:
    return "evaporate";
  case MSC_STAGE_REMOVE_WALLS:
    return "remove_walls";
  case MSC_STAGE_COMPACT:
    return "compact";
  case MSC_STAGE_WETTING_PATH:
    return "wetting_path";
  case MSC_STAGE_DRYING_PATH:
    return "drying_path";
  }
  return "unknown";
}

bool msc_scene_has_free_grains(const msc_scene *scene) {
  if (!scene) return false;
  if (scene->packing.enabled && scene->packing.count > 0) return true; /* generated grains are free */
  for (int i = 0; i < scene->n_grains; i++)
    if (!scene->grains[i].fixed) return true;
  return false;
}
