/* Job spec v1: the "scene" object (domain, fluids, materials, grains, walls, packing, water, gravity). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "spec_internal.h"

#define SP_MAX_ITEMS 50000000 /* grains, walls, drops: beyond this a spec is a mistake, not a scene */

static const char *const material_keys[] = {"young_modulus", "poisson_ratio",    "friction",
                                            "density",       "restitution",      "rolling_friction",
                                            "contact_law",   "stiffness_normal", NULL};
/* in msc_contact_law order (engine/include/meniscus/scene.h, docs/dem.md) */
static const char *const contact_law_words[] = {"hertz_mindlin", "linear", NULL};

/* Fields given override base (the scene's default material). */
static void parse_material_object(sp_ctx *c, const json_t *obj, const char *path, msc_material *m) {
  sp_check_keys(c, obj, path, material_keys);
  (void)sp_number(c, obj, path, "young_modulus", &m->young_modulus);
  (void)sp_number(c, obj, path, "poisson_ratio", &m->poisson_ratio);
  (void)sp_number(c, obj, path, "friction", &m->friction);
  (void)sp_number(c, obj, path, "density", &m->density);
  (void)sp_number(c, obj, path, "restitution", &m->restitution);
  (void)sp_number(c, obj, path, "rolling_friction", &m->rolling_friction);
  int law = (int)m->contact_law;
  if (sp_enum(c, obj, path, "contact_law", contact_law_words, &law) == 1)
    m->contact_law = (msc_contact_law)law;
  (void)sp_number(c, obj, path, "stiffness_normal", &m->stiffness_normal);
}

/* A grain's or wall's "material": the name of an entry of scene.materials or an inline object. */
static void parse_material_ref(sp_ctx *c, const json_t *v, const char *path, const msc_material *base,
                               msc_material *m) {
  *m = *base;
  if (!v) return;
  if (json_is_object(v)) {
    parse_material_object(c, v, path, m);
    return;
  }
  if (!json_is_string(v)) {
    sp_err(c, path, "expected a material name (string) or a material object (got %s)", sp_type_name(v));
    return;
  }
  const char *name = json_string_value(v);
  for (int i = 0; i < c->n_materials; i++) {
    if (strcmp(c->materials[i].name, name) == 0) {
      *m = c->materials[i].material;
      return;
    }
  }
  const char *known[65];
  int n = 0;
  for (int i = 0; i < c->n_materials && n < 64; i++) known[n++] = c->materials[i].name;
  known[n] = NULL;
  const char *near = sp_closest(name, known);
  if (near)
    sp_err(c, path, "unknown material \"%.40s\" (did you mean \"%s\"?)", name, near);
  else
    sp_err(c, path, "unknown material \"%.40s\": define it under /scene/materials", name);
}

static void parse_materials(sp_ctx *c, const json_t *obj, msc_scene *s) {
  const char *path = "/scene/materials";
  if (!sp_is_object(c, obj, path)) return;
  size_t n = json_object_size(obj);
  if (n == 0) return;
  c->materials = calloc(n, sizeof *c->materials);
  if (!c->materials) {
    sp_err(c, path, "out of memory");
    return;
  }
  /* "default" first: the other entries start from it, whatever their order in the text */
  const json_t *def = json_object_get(obj, "default");
  if (def) {
    if (sp_is_object(c, def, "/scene/materials/default"))
      parse_material_object(c, def, "/scene/materials/default", &s->default_material);
  }
  const char *key;
  json_t *value;
  json_object_foreach((json_t *)obj, key, value) {
    char p[SP_PATH_MAX];
    sp_path(p, path, key);
    sp_named_material *nm = &c->materials[c->n_materials++];
    nm->name = key;
    nm->material = s->default_material;
    if (strcmp(key, "default") == 0) continue;
    if (sp_is_object(c, value, p)) parse_material_object(c, value, p, &nm->material);
  }
}

static void parse_domain(sp_ctx *c, const json_t *d, msc_scene *s) {
  const char *path = "/scene/domain";
  static const char *const keys[] = {"size", "boundary", "origin", NULL};
  static const char *const words[] = {"periodic", "wall", NULL};
  if (!sp_is_object(c, d, path)) return;
  sp_check_keys(c, d, path, keys);
  if (sp_require(c, d, path, "size", "[Lx, Ly, Lz] in m")) (void)sp_vec3(c, d, path, "size", s->size);
  (void)sp_vec3(c, d, path, "origin", s->origin);
  json_t *b = json_object_get(d, "boundary");
  if (!b) return;
  if (json_is_string(b)) { /* one word for every axis */
    int k;
    if (sp_enum_of(c, b, "/scene/domain/boundary", words, &k) == 1)
      for (int a = 0; a < 3; a++) s->boundary[a] = (msc_boundary)k;
    return;
  }
  if (!json_is_array(b) || json_array_size(b) != 3) {
    sp_err(c, "/scene/domain/boundary",
           "expected an array of 3 words, each \"periodic\" or \"wall\" (got %s%s)", sp_type_name(b),
           json_is_array(b) ? " of another length" : "");
    return;
  }
  for (size_t a = 0; a < 3; a++) {
    char p[SP_PATH_MAX];
    sp_path_index(p, "/scene/domain/boundary", a);
    int k;
    if (sp_enum_of(c, json_array_get(b, a), p, words, &k) == 1) s->boundary[a] = (msc_boundary)k;
  }
}

static void parse_fluid(sp_ctx *c, const json_t *f, const char *path, msc_fluid *out) {
  static const char *const keys[] = {"density", "viscosity", NULL};
  if (!sp_is_object(c, f, path)) return;
  sp_check_keys(c, f, path, keys);
  if (sp_require(c, f, path, "density", "kg/m^3")) (void)sp_number(c, f, path, "density", &out->density);
  if (sp_require(c, f, path, "viscosity", "dynamic, Pa s"))
    (void)sp_number(c, f, path, "viscosity", &out->viscosity);
}

static void parse_fluids(sp_ctx *c, const json_t *f, msc_scene *s) {
  const char *path = "/scene/fluids";
  static const char *const keys[] = {"liquid", "gas", "surface_tension", NULL};
  if (!sp_is_object(c, f, path)) return;
  sp_check_keys(c, f, path, keys);
  json_t *liquid = sp_require(c, f, path, "liquid", "{\"density\", \"viscosity\"}");
  if (liquid) {
    s->n_fluids = 1;
    parse_fluid(c, liquid, "/scene/fluids/liquid", &s->liquid);
  }
  json_t *gas = json_object_get(f, "gas");
  if (gas) {
    if (!liquid) sp_err(c, "/scene/fluids/gas", "a gas needs a liquid beside it");
    s->n_fluids = 2;
    parse_fluid(c, gas, "/scene/fluids/gas", &s->gas);
  }
  (void)sp_number(c, f, path, "surface_tension", &s->surface_tension);
}

/* Checks that v is an array and allocates n elements of sz (NULL for an empty array). Returns n or -1. */
static long alloc_items(sp_ctx *c, const json_t *v, const char *path, size_t sz, void **out) {
  *out = NULL;
  if (!sp_is_array(c, v, path)) return -1;
  size_t n = json_array_size(v);
  if (n > SP_MAX_ITEMS) {
    sp_err(c, path, "%zu entries; the limit is %d", n, SP_MAX_ITEMS);
    return -1;
  }
  if (n == 0) return 0;
  *out = calloc(n, sz);
  if (!*out) {
    sp_err(c, path, "out of memory for %zu entries", n);
    return -1;
  }
  return (long)n;
}

static void parse_grains(sp_ctx *c, const json_t *arr, msc_scene *s) {
  static const char *const keys[] = {"center", "radius",   "velocity",          "angular_velocity",
                                     "fixed",  "material", "contact_angle_deg", NULL};
  long n = alloc_items(c, arr, "/scene/grains", sizeof *s->grains, (void **)&s->grains);
  if (n <= 0) return;
  s->n_grains = (int)n;
  for (long i = 0; i < n; i++) {
    char path[SP_PATH_MAX];
    sp_path_index(path, "/scene/grains", (size_t)i);
    msc_grain *g = &s->grains[i];
    g->radius = NAN;
    g->fixed = false;
    g->contact_angle_deg = NAN;
    g->material = s->default_material;
    for (int a = 0; a < 3; a++) g->center[a] = NAN;
    const json_t *o = json_array_get(arr, (size_t)i);
    if (!sp_is_object(c, o, path)) continue;
    sp_check_keys(c, o, path, keys);
    if (sp_require(c, o, path, "center", "[x, y, z] in m")) (void)sp_vec3(c, o, path, "center", g->center);
    if (sp_require(c, o, path, "radius", "m")) (void)sp_number(c, o, path, "radius", &g->radius);
    (void)sp_vec3(c, o, path, "velocity", g->velocity);
    (void)sp_vec3(c, o, path, "angular_velocity", g->angular_velocity);
    (void)sp_bool(c, o, path, "fixed", &g->fixed);
    (void)sp_number(c, o, path, "contact_angle_deg", &g->contact_angle_deg);
    char pm[SP_PATH_MAX];
    sp_path(pm, path, "material");
    parse_material_ref(c, json_object_get(o, "material"), pm, &s->default_material, &g->material);
  }
}

static void parse_walls(sp_ctx *c, const json_t *arr, msc_scene *s) {
  static const char *const keys[] = {
      "normal", "offset", "velocity", "servo_stress", "material", "contact_angle_deg", NULL};
  long n = alloc_items(c, arr, "/scene/walls", sizeof *s->walls, (void **)&s->walls);
  if (n <= 0) return;
  s->n_walls = (int)n;
  for (long i = 0; i < n; i++) {
    char path[SP_PATH_MAX];
    sp_path_index(path, "/scene/walls", (size_t)i);
    msc_wall *w = &s->walls[i];
    w->normal[0] = 1.0;
    w->offset = NAN;
    w->servo = false;
    w->servo_stress = NAN;
    w->contact_angle_deg = NAN;
    w->material = s->default_material;
    const json_t *o = json_array_get(arr, (size_t)i);
    if (!sp_is_object(c, o, path)) continue;
    sp_check_keys(c, o, path, keys);
    if (sp_require(c, o, path, "normal", "unit vector into the grains' side") &&
        sp_vec3(c, o, path, "normal", w->normal) == 1) {
      double nn =
          sqrt(w->normal[0] * w->normal[0] + w->normal[1] * w->normal[1] + w->normal[2] * w->normal[2]);
      char p[SP_PATH_MAX];
      sp_path(p, path, "normal");
      if (!(nn > 1e-12)) {
        sp_err(c, p, "must not be the zero vector");
      } else {
        for (int a = 0; a < 3; a++) w->normal[a] /= nn; /* normalised, as documented */
      }
    }
    if (sp_require(c, o, path, "offset", "m, the plane is n.x = offset"))
      (void)sp_number(c, o, path, "offset", &w->offset);
    (void)sp_vec3(c, o, path, "velocity", w->velocity);
    if (sp_number(c, o, path, "servo_stress", &w->servo_stress) == 1) w->servo = true;
    (void)sp_number(c, o, path, "contact_angle_deg", &w->contact_angle_deg);
    char pm[SP_PATH_MAX];
    sp_path(pm, path, "material");
    parse_material_ref(c, json_object_get(o, "material"), pm, &s->default_material, &w->material);
  }
}

static void parse_packing(sp_ctx *c, const json_t *o, msc_scene *s) {
  const char *path = "/scene/packing";
  static const char *const keys[] = {
      "count", "diameter_min", "diameter_max", "seed", "target_porosity", "confining_stress", NULL};
  if (!sp_is_object(c, o, path)) return;
  sp_check_keys(c, o, path, keys);
  msc_packing *pk = &s->packing;
  pk->enabled = true;
  long long count = 0, seed = 1;
  if (sp_require(c, o, path, "count", "number of grains") &&
      sp_integer(c, o, path, "count", 1, SP_MAX_ITEMS, &count) == 1)
    pk->count = (int)count;
  if (sp_require(c, o, path, "diameter_min", "m"))
    (void)sp_number(c, o, path, "diameter_min", &pk->diameter_min);
  if (sp_require(c, o, path, "diameter_max", "m"))
    (void)sp_number(c, o, path, "diameter_max", &pk->diameter_max);
  if (sp_integer(c, o, path, "seed", 0, 9007199254740991LL, &seed) == 1) pk->seed = (uint64_t)seed;
  int has_p = sp_number(c, o, path, "target_porosity", &pk->target_porosity);
  int has_s = sp_number(c, o, path, "confining_stress", &pk->confining_stress);
  if (has_p == 1 && has_s == 1)
    sp_err(c, "/scene/packing/confining_stress", "give target_porosity or confining_stress, not both");
}

static void parse_bridges(sp_ctx *c, const json_t *arr, msc_scene *s) {
  static const char *const keys[] = {"grains", "volume", NULL};
  long n = alloc_items(c, arr, "/scene/water/bridges", sizeof *s->bridges, (void **)&s->bridges);
  if (n <= 0) return;
  s->n_bridges = (int)n;
  for (long i = 0; i < n; i++) {
    char path[SP_PATH_MAX];
    sp_path_index(path, "/scene/water/bridges", (size_t)i);
    msc_bridge *b = &s->bridges[i];
    b->grains[0] = b->grains[1] = -1;
    b->volume = NAN;
    const json_t *o = json_array_get(arr, (size_t)i);
    if (!sp_is_object(c, o, path)) continue;
    sp_check_keys(c, o, path, keys);
    json_t *g = sp_require(c, o, path, "grains", "[i, j], indices into /scene/grains");
    if (g) {
      char pg[SP_PATH_MAX];
      sp_path(pg, path, "grains");
      if (!json_is_array(g) || json_array_size(g) != 2) {
        sp_err(c, pg, "expected an array of 2 grain indices [i, j] (got %s)", sp_type_name(g));
      } else {
        for (size_t k = 0; k < 2; k++) {
          char pk[SP_PATH_MAX];
          sp_path_index(pk, pg, k);
          long long idx;
          if (sp_integer_of(c, json_array_get(g, k), pk, -2147483648LL, 2147483647LL, &idx) == 1)
            b->grains[k] = (int)idx;
        }
      }
    }
    if (sp_require(c, o, path, "volume", "m^3")) (void)sp_number(c, o, path, "volume", &b->volume);
  }
}

static void parse_droplets(sp_ctx *c, const json_t *arr, msc_scene *s) {
  static const char *const keys[] = {"center", "radius", NULL};
  long n = alloc_items(c, arr, "/scene/water/droplets", sizeof *s->droplets, (void **)&s->droplets);
  if (n <= 0) return;
  s->n_droplets = (int)n;
  for (long i = 0; i < n; i++) {
    char path[SP_PATH_MAX];
    sp_path_index(path, "/scene/water/droplets", (size_t)i);
    msc_droplet *d = &s->droplets[i];
    d->radius = NAN;
    for (int a = 0; a < 3; a++) d->center[a] = NAN;
    const json_t *o = json_array_get(arr, (size_t)i);
    if (!sp_is_object(c, o, path)) continue;
    sp_check_keys(c, o, path, keys);
    if (sp_require(c, o, path, "center", "[x, y, z] in m")) (void)sp_vec3(c, o, path, "center", d->center);
    if (sp_require(c, o, path, "radius", "m")) (void)sp_number(c, o, path, "radius", &d->radius);
  }
}

static void parse_water(sp_ctx *c, const json_t *w, msc_scene *s) {
  const char *path = "/scene/water";
  static const char *const keys[] = {"bridges", "droplets", "seed_at_contacts", "fill", NULL};
  static const char *const seed_keys[] = {"cutoff", "volume_each", "target_saturation", NULL};
  static const char *const fill_words[] = {"saturated", NULL};
  if (!sp_is_object(c, w, path)) return;
  sp_check_keys(c, w, path, keys);
  json_t *v;
  if ((v = json_object_get(w, "bridges"))) parse_bridges(c, v, s);
  if ((v = json_object_get(w, "droplets"))) parse_droplets(c, v, s);
  if ((v = json_object_get(w, "seed_at_contacts"))) {
    const char *ps = "/scene/water/seed_at_contacts";
    if (sp_is_object(c, v, ps)) {
      sp_check_keys(c, v, ps, seed_keys);
      msc_seed_at_contacts *sc = &s->seed_at_contacts;
      sc->enabled = true;
      if (sp_require(c, v, ps, "cutoff", "m, largest surface gap that gets a drop"))
        (void)sp_number(c, v, ps, "cutoff", &sc->cutoff);
      int hv = sp_number(c, v, ps, "volume_each", &sc->volume_each);
      int hs = sp_number(c, v, ps, "target_saturation", &sc->target_saturation);
      if (hv == 0 && hs == 0)
        sp_err(c, ps, "needs volume_each (m^3) or target_saturation");
      else if (hv == 1 && hs == 1)
        sp_err(c, "/scene/water/seed_at_contacts/target_saturation",
               "give volume_each or target_saturation, not both");
    }
  }
  int k;
  if (sp_enum(c, w, path, "fill", fill_words, &k) == 1) s->saturated = true;
}

/* "saturation_region": "domain", "packing" or {"lo": [x, y, z], "hi": [x, y, z]} in m (docs/spec.md) */
static void parse_saturation_region(sp_ctx *c, const json_t *v, msc_scene *s) {
  const char *path = "/scene/saturation_region";
  static const char *const words[] = {"domain", "packing", NULL};
  static const char *const keys[] = {"lo", "hi", NULL};
  msc_saturation_region *r = &s->saturation_region;
  if (json_is_string(v)) {
    int k;
    if (sp_enum_of(c, v, path, words, &k) == 1) r->rule = k == 0 ? MSC_REGION_DOMAIN : MSC_REGION_PACKING;
    return;
  }
  if (!json_is_object(v)) {
    sp_err(c, path,
           "expected \"domain\", \"packing\" or {\"lo\": [x, y, z], \"hi\": [x, y, z]} in m (got %s)",
           sp_type_name(v));
    return;
  }
  sp_check_keys(c, v, path, keys);
  r->rule = MSC_REGION_BOX;
  if (sp_require(c, v, path, "lo", "[x, y, z] in m, the low corner")) (void)sp_vec3(c, v, path, "lo", r->lo);
  if (sp_require(c, v, path, "hi", "[x, y, z] in m, the high corner")) (void)sp_vec3(c, v, path, "hi", r->hi);
}

void sp_parse_scene(sp_ctx *c, const json_t *o, msc_scene *s) {
  static const char *const keys[] = {"domain",
                                     "fluids",
                                     "grains",
                                     "walls",
                                     "packing",
                                     "materials",
                                     "contact_angle_deg",
                                     "water",
                                     "gravity",
                                     "saturation_region",
                                     NULL};
  sp_check_keys(c, o, "/scene", keys);
  json_t *v;
  /* materials first: grains and walls refer to them by name */
  if ((v = json_object_get(o, "materials"))) parse_materials(c, v, s);
  if ((v = sp_require(c, o, "/scene", "domain", "{\"size\": [Lx, Ly, Lz]}"))) parse_domain(c, v, s);
  if ((v = json_object_get(o, "fluids"))) parse_fluids(c, v, s);
  (void)sp_number(c, o, "/scene", "contact_angle_deg", &s->contact_angle_deg);
  if ((v = json_object_get(o, "grains"))) parse_grains(c, v, s);
  if ((v = json_object_get(o, "walls"))) parse_walls(c, v, s);
  if ((v = json_object_get(o, "packing"))) parse_packing(c, v, s);
  if ((v = json_object_get(o, "water"))) parse_water(c, v, s);
  if ((v = json_object_get(o, "saturation_region"))) parse_saturation_region(c, v, s);
  (void)sp_vec3(c, o, "/scene", "gravity", s->gravity);
}
