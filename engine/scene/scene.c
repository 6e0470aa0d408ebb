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
  scene->saturation_region.rule = MSC_REGION_AUTO;
  for (int a = 0; a < 3; a++) scene->saturation_region.lo[a] = scene->saturation_region.hi[a] = NAN;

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

const char *msc_region_rule_name(msc_region_rule rule) {
  switch (rule) {
  case MSC_REGION_AUTO:
    return "auto";
  case MSC_REGION_DOMAIN:
    return "domain";
  case MSC_REGION_PACKING:
    return "packing";
  case MSC_REGION_BOX:
    return "box";
  }
  return "unknown";
}

/* The box of the packing's six container walls as msc_packing_generate left them (the end of compaction):
 * the wall of normal +e_a is the low face of axis a, the one of normal -e_a the high face. */
static bool packing_box(const msc_scene *s, double lo[3], double hi[3]) {
  const msc_packing *pk = &s->packing;
  if (!pk->enabled || !pk->generated) return false;
  int found = 0;
  for (int k = 0; k < 6; k++) {
    const int w = pk->container_walls[k];
    if (w < 0 || w >= s->n_walls) return false;
    const msc_wall *wl = &s->walls[w];
    for (int a = 0; a < 3; a++) {
      if (wl->normal[a] > 0.5) lo[a] = wl->offset, found |= 1 << (2 * a);
      if (wl->normal[a] < -0.5) hi[a] = -wl->offset, found |= 2 << (2 * a);
    }
  }
  return found == 63;
}

bool msc_scene_saturation_box(const msc_scene *scene, msc_region_rule *rule, double lo[3], double hi[3]) {
  msc_region_rule r = scene->saturation_region.rule;
  if (r == MSC_REGION_AUTO) r = scene->packing.enabled ? MSC_REGION_PACKING : MSC_REGION_DOMAIN;
  if (rule) *rule = r;
  for (int a = 0; a < 3; a++) lo[a] = hi[a] = NAN;
  switch (r) {
  case MSC_REGION_BOX:
    for (int a = 0; a < 3; a++) {
      lo[a] = scene->saturation_region.lo[a];
      hi[a] = scene->saturation_region.hi[a];
    }
    return true;
  case MSC_REGION_PACKING:
    if (packing_box(scene, lo, hi)) return true;
    for (int a = 0; a < 3; a++) lo[a] = hi[a] = NAN;
    return false;
  default:
    for (int a = 0; a < 3; a++) {
      lo[a] = scene->origin[a];
      hi[a] = scene->origin[a] + scene->size[a];
    }
    return true;
  }
}

/* int sqrt(rho^2 - y^2) dy */
static double chord_integral(double rho, double y) {
  const double t = fmin(fmax(y / rho, -1.0), 1.0);
  return 0.5 * (y * sqrt(fmax(rho * rho - y * y, 0.0)) + rho * rho * asin(t));
}

static int cmp_double(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* Area of the disc of radius rho about the origin inside [y0, y1] x [z0, z1], exactly: the integral over y of
 * the z-overlap min(z1, h) - max(z0, -h), h = sqrt(rho^2 - y^2), split where one bound takes over from the
 * other (h = |z0| or |z1|). */
static double disc_rect_area(double rho, double y0, double y1, double z0, double z1) {
  const double a = fmax(y0, -rho), b = fmin(y1, rho);
  if (!(rho > 0.0) || !(b > a) || !(z1 > z0)) return 0.0;
  double cut[6];
  int n = 0;
  cut[n++] = a;
  cut[n++] = b;
  const double zs[2] = {z0, z1};
  for (int k = 0; k < 2; k++)
    if (fabs(zs[k]) < rho) {
      const double y = sqrt(rho * rho - zs[k] * zs[k]);
      if (y > a && y < b) cut[n++] = y;
      if (-y > a && -y < b) cut[n++] = -y;
    }
  qsort(cut, (size_t)n, sizeof cut[0], cmp_double);
  double area = 0.0;
  for (int i = 0; i + 1 < n; i++) {
    const double ya = cut[i], yb = cut[i + 1];
    if (!(yb > ya)) continue;
    const double ym = 0.5 * (ya + yb), hm = sqrt(fmax(rho * rho - ym * ym, 0.0));
    const bool top_h = hm<z1, bottom_h = -hm> z0; /* the bound is the circle, not the rectangle */
    const double top = top_h ? hm : z1, bottom = bottom_h ? -hm : z0;
    if (!(top > bottom)) continue;
    const double h_int = chord_integral(rho, yb) - chord_integral(rho, ya);
    area += (top_h ? h_int : z1 * (yb - ya)) - (bottom_h ? -h_int : z0 * (yb - ya));
  }
  return area;
}

/* The sphere at the origin against one box, no images: the cross-section area integrated along x by
 * Gauss-Legendre over panels split where the area's derivative jumps (the section's radius reaching an edge
 * or a corner of the rectangle). Next to such a point the area goes as (distance)^(3/2); the substitution
 * x = m + h (3u - u^3) / 2 on each sub-panel makes that a polynomial in u, so the rule converges fast. */
static double sphere_box_once(double r, const double lo[3], const double hi[3]) {
  bool inside = true;
  for (int a = 0; a < 3; a++) {
    if (hi[a] <= -r || lo[a] >= r || !(hi[a] > lo[a])) return 0.0;
    if (lo[a] > -r || hi[a] < r) inside = false;
  }
  if (inside) return 4.0 / 3.0 * M_PI * r * r * r;
  const double xa = fmax(lo[0], -r), xb = fmin(hi[0], r);
  double cut[16];
  int n = 0;
  cut[n++] = xa;
  cut[n++] = xb;
  const double ys[2] = {lo[1], hi[1]}, zs[2] = {lo[2], hi[2]};
  double d[8];
  int nd = 0;
  for (int k = 0; k < 2; k++) d[nd++] = fabs(ys[k]), d[nd++] = fabs(zs[k]);
  for (int j = 0; j < 2; j++)
    for (int k = 0; k < 2; k++) d[nd++] = sqrt(ys[j] * ys[j] + zs[k] * zs[k]);
  for (int k = 0; k < nd; k++)
    if (d[k] < r) {
      const double x = sqrt(r * r - d[k] * d[k]);
      if (x > xa && x < xb) cut[n++] = x;
      if (-x > xa && -x < xb) cut[n++] = -x;
    }
  qsort(cut, (size_t)n, sizeof cut[0], cmp_double);
  /* 8-point Gauss-Legendre nodes and weights on [-1, 1] */
  static const double gx[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                               0.9602898564975363};
  static const double gw[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                               0.1012285362903763};
  const int sub = 64; /* sub-panels per panel: a cap's volume to 1e-12 (16: 6e-10; tests/unit/saturation) */
  double v = 0.0;
  for (int i = 0; i + 1 < n; i++)
    for (int s = 0; s < sub; s++) {
      const double a = cut[i] + (cut[i + 1] - cut[i]) * s / sub,
                   b = cut[i] + (cut[i + 1] - cut[i]) * (s + 1) / sub;
      const double m = 0.5 * (a + b), h = 0.5 * (b - a);
      for (int k = 0; k < 4; k++)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
          const double u = sgn * gx[k], x = m + h * (1.5 * u - 0.5 * u * u * u);
          const double rho = sqrt(fmax(r * r - x * x, 0.0));
          v += h * 1.5 * (1.0 - u * u) * gw[k] * disc_rect_area(rho, lo[1], hi[1], lo[2], hi[2]);
        }
    }
  return v;
}

double msc_sphere_box_volume(const double c[3], double r, const double lo[3], const double hi[3],
                             const bool periodic[3], const double period[3]) {
  if (!(r > 0.0)) return 0.0;
  int images[3];
  double l[3], h[3];
  for (int a = 0; a < 3; a++) {
    l[a] = lo[a] - c[a];
    h[a] = hi[a] - c[a];
    images[a] = 0;
    if (periodic && periodic[a] && period && period[a] > 0.0) {
      if (hi[a] - lo[a] >= period[a] * (1.0 - 1e-12)) { /* spans the period: every image is in, once */
        l[a] = -2.0 * r;
        h[a] = 2.0 * r;
      } else {
        images[a] = 1 + (int)ceil(2.0 * r / period[a]);
      }
    }
  }
  double v = 0.0;
  for (int i = -images[0]; i <= images[0]; i++)
    for (int j = -images[1]; j <= images[1]; j++)
      for (int k = -images[2]; k <= images[2]; k++) {
        const int ijk[3] = {i, j, k};
        double sl[3], sh[3];
        for (int a = 0; a < 3; a++) {
          const double shift = images[a] ? ijk[a] * period[a] : 0.0;
          sl[a] = l[a] - shift;
          sh[a] = h[a] - shift;
        }
        v += sphere_box_once(r, sl, sh);
      }
  return v;
}

double msc_scene_sample_pore_volume(const msc_scene *scene) {
  double lo[3], hi[3];
  if (!msc_scene_saturation_box(scene, NULL, lo, hi)) return NAN;
  bool periodic[3];
  double v = 1.0;
  for (int a = 0; a < 3; a++) {
    periodic[a] = scene->boundary[a] == MSC_BOUNDARY_PERIODIC;
    v *= hi[a] - lo[a];
  }
  /* overlaps are ignored: they are small by the overlap rule, and ignoring them errs on the strict side */
  for (int i = 0; i < scene->n_grains; i++)
    v -= msc_sphere_box_volume(scene->grains[i].center, scene->grains[i].radius, lo, hi, periodic,
                               scene->size);
  return v;
}
