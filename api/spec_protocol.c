/* Job spec v1: "numerics", "protocol", "record" and "device". */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "spec_internal.h"

void sp_parse_numerics(sp_ctx *c, const json_t *o, msc_scene *s) {
  const char *path = "/numerics";
  static const char *const keys[] = {"cells_per_radius",
                                     "dx",
                                     "interface_width_cells",
                                     "lattice",
                                     "phase_lattice",
                                     "collision",
                                     "viscosity_interpolation",
                                     "equilibrium_tolerance",
                                     "max_steps_per_stage",
                                     "surface_tension_lattice",
                                     "tau_liquid",
                                     "mobility_lattice",
                                     "density_ratio_lattice",
                                     "interface_force",
                                     "runaway_speed_lat",
                                     NULL};
  static const char *const lattices[] = {"D3Q19", "D3Q27", NULL};
  static const char *const phase_lattices[] = {"D3Q7", "D3Q15", NULL};
  static const char *const collisions[] = {"mrt", "bgk", NULL};
  static const char *const interps[] = {"linear", "harmonic", NULL};
  static const char *const interface_forces[] = {"standard", "link", NULL};
  msc_numerics *n = &s->numerics;
  sp_check_keys(c, o, path, keys);
  int has_cpr = sp_number(c, o, path, "cells_per_radius", &n->cells_per_radius);
  int has_dx = sp_number(c, o, path, "dx", &n->dx);
  if (has_cpr != 0 && has_dx != 0)
    sp_err(c, "/numerics/dx", "give cells_per_radius or dx, not both (dx sets the resolution directly)");
  (void)sp_number(c, o, path, "interface_width_cells", &n->interface_width_cells);
  int k;
  if (sp_enum(c, o, path, "lattice", lattices, &k) == 1)
    n->lattice = k == 0 ? MSC_LATTICE_D3Q19 : MSC_LATTICE_D3Q27;
  if (sp_enum(c, o, path, "phase_lattice", phase_lattices, &k) == 1)
    n->phase_lattice = k == 0 ? MSC_LATTICE_D3Q7 : MSC_LATTICE_D3Q15;
  if (sp_enum(c, o, path, "collision", collisions, &k) == 1)
    n->collision = k == 0 ? MSC_COLLISION_MRT : MSC_COLLISION_BGK;
  if (sp_enum(c, o, path, "viscosity_interpolation", interps, &k) == 1)
    n->viscosity_interpolation = k == 0 ? MSC_VISC_LINEAR : MSC_VISC_HARMONIC;
  if (sp_enum(c, o, path, "interface_force", interface_forces, &k) == 1) n->link_force = k == 1;
  (void)sp_number(c, o, path, "equilibrium_tolerance", &n->equilibrium_tolerance);
  long long steps;
  if (sp_integer(c, o, path, "max_steps_per_stage", 1, 1000000000000LL, &steps) == 1)
    n->max_steps_per_stage = (long)steps;
  (void)sp_number(c, o, path, "surface_tension_lattice", &n->surface_tension_lattice);
  (void)sp_number(c, o, path, "tau_liquid", &n->tau_liquid);
  (void)sp_number(c, o, path, "mobility_lattice", &n->mobility_lattice);
  (void)sp_number(c, o, path, "density_ratio_lattice", &n->density_ratio_lattice);
  (void)sp_number(c, o, path, "runaway_speed_lat", &n->runaway_speed_lat);
}

/* Stage keywords in msc_stage_kind order. */
static const char *const stage_words[] = {
    "equilibrate",  "run",     "hold",         "condense",    "evaporate",
    "remove_walls", "compact", "wetting_path", "drying_path", NULL};

/* The keys each stage kind takes besides stage, name, tolerance and max_steps. */
static const char *const *stage_keys(msc_stage_kind k) {
  static const char *const k_equil[] = {"stage", "name", "tolerance", "max_steps", NULL};
  static const char *const k_run[] = {"stage", "name", "tolerance", "max_steps", "duration", "steps", NULL};
  static const char *const k_volume[] = {"stage",     "name",          "tolerance",  "max_steps",
                                         "to_volume", "to_saturation", "increments", NULL};
  static const char *const k_remove[] = {"stage", "name", "tolerance", "max_steps", "walls", NULL};
  static const char *const k_compact[] = {"stage", "name", "tolerance", "max_steps", "stress", NULL};
  static const char *const k_path[] = {"stage",       "name",       "tolerance", "max_steps",
                                       "saturations", "increments", NULL};
  switch (k) {
  case MSC_STAGE_EQUILIBRATE:
    return k_equil;
  case MSC_STAGE_RUN:
  case MSC_STAGE_HOLD:
    return k_run;
  case MSC_STAGE_CONDENSE:
  case MSC_STAGE_EVAPORATE:
    return k_volume;
  case MSC_STAGE_REMOVE_WALLS:
    return k_remove;
  case MSC_STAGE_COMPACT:
    return k_compact;
  case MSC_STAGE_WETTING_PATH:
  case MSC_STAGE_DRYING_PATH:
    return k_path;
  }
  return k_equil;
}

static void stage_defaults(msc_stage *st, msc_stage_kind kind) {
  memset(st, 0, sizeof *st);
  st->kind = kind;
  snprintf(st->name, sizeof st->name, "%s", msc_stage_kind_name(kind));
  st->to_volume = NAN;
  st->to_saturation = NAN;
  st->increments = 4;
  st->duration = NAN;
  st->steps = 0;
  st->walls = NULL;
  st->n_walls = 0;
  st->saturations = NULL;
  st->n_saturations = 0;
  st->stress = NAN;
  st->tolerance = NAN;
  st->max_steps = 0;
}

static void parse_stage_walls(sp_ctx *c, const json_t *v, const char *path, msc_stage *st) {
  if (json_is_string(v)) {
    if (strcmp(json_string_value(v), "all") == 0) {
      st->walls = NULL;
      st->n_walls = -1;
    } else {
      sp_err(c, path, "expected \"all\" or an array of wall indices (got \"%.40s\")", json_string_value(v));
    }
    return;
  }
  if (!json_is_array(v) || json_array_size(v) == 0) {
    sp_err(c, path, "expected \"all\" or a non-empty array of wall indices (got %s)", sp_type_name(v));
    return;
  }
  size_t n = json_array_size(v);
  if (n > 1000000) {
    sp_err(c, path, "%zu wall indices; the limit is 1000000", n);
    return;
  }
  st->walls = calloc(n, sizeof *st->walls);
  if (!st->walls) {
    sp_err(c, path, "out of memory");
    return;
  }
  st->n_walls = (int)n;
  for (size_t i = 0; i < n; i++) {
    char p[SP_PATH_MAX];
    sp_path_index(p, path, i);
    long long idx = -1;
    if (sp_integer_of(c, json_array_get(v, i), p, 0, 1000000000LL, &idx) == 1) st->walls[i] = (int)idx;
  }
}

static void parse_stage_saturations(sp_ctx *c, const json_t *v, const char *path, msc_stage *st) {
  if (!json_is_array(v) || json_array_size(v) == 0) {
    sp_err(c, path, "expected a non-empty array of degrees of saturation in [0, 1] (got %s)",
           sp_type_name(v));
    return;
  }
  size_t n = json_array_size(v);
  if (n > 100000) {
    sp_err(c, path, "%zu saturations; the limit is 100000", n);
    return;
  }
  st->saturations = calloc(n, sizeof *st->saturations);
  if (!st->saturations) {
    sp_err(c, path, "out of memory");
    return;
  }
  st->n_saturations = (int)n;
  for (size_t i = 0; i < n; i++) {
    char p[SP_PATH_MAX];
    sp_path_index(p, path, i);
    st->saturations[i] = NAN;
    (void)sp_number_of(c, json_array_get(v, i), p, &st->saturations[i]);
  }
}

static void parse_stage(sp_ctx *c, const json_t *o, const char *path, msc_stage *st) {
  /* every key any stage takes: used to check keys when the stage word itself is wrong */
  static const char *const all_keys[] = {
      "stage",         "name",       "tolerance", "max_steps", "duration",    "steps", "to_volume",
      "to_saturation", "increments", "walls",     "stress",    "saturations", NULL};
  stage_defaults(st, MSC_STAGE_EQUILIBRATE);
  if (!sp_is_object(c, o, path)) return;
  json_t *w = sp_require(c, o, path, "stage", "the stage keyword, e.g. \"equilibrate\"");
  int k = -1;
  if (w) {
    char p[SP_PATH_MAX];
    sp_path(p, path, "stage");
    (void)sp_enum_of(c, w, p, stage_words, &k);
  }
  if (k < 0) {
    sp_check_keys(c, o, path, all_keys);
    return;
  }
  stage_defaults(st, (msc_stage_kind)k);
  const char *const *keys = stage_keys(st->kind);
  /* a key another stage kind takes gets its own message: the user mixed up stages, not a typo */
  const char *key;
  json_t *value;
  json_object_foreach((json_t *)o, key, value) {
    (void)value;
    bool mine = false, other = false;
    for (int i = 0; keys[i] && !mine; i++) mine = strcmp(key, keys[i]) == 0;
    for (int i = 0; all_keys[i] && !other; i++) other = strcmp(key, all_keys[i]) == 0;
    if (mine || !other) continue;
    char p[SP_PATH_MAX];
    sp_path(p, path, key);
    sp_err(c, p, "\"%s\" is not used by stage \"%s\"", key, stage_words[k]);
  }
  /* keys no stage takes: the usual unknown-key message with a suggestion */
  json_t *filtered = json_object();
  if (filtered) {
    json_object_foreach((json_t *)o, key, value) {
      bool other = false;
      for (int i = 0; all_keys[i] && !other; i++) other = strcmp(key, all_keys[i]) == 0;
      if (!other) json_object_set(filtered, key, value);
    }
    sp_check_keys(c, filtered, path, keys);
    json_decref(filtered);
  } else {
    sp_err(c, path, "out of memory");
  }

  const char *name = NULL;
  if (sp_string(c, o, path, "name", &name) == 1) {
    size_t n = strlen(name);
    char p[SP_PATH_MAX];
    sp_path(p, path, "name");
    if (n == 0 || n >= sizeof st->name)
      sp_err(c, p, "name must be 1 to %zu characters (got %zu)", sizeof st->name - 1, n);
    else
      snprintf(st->name, sizeof st->name, "%s", name);
  }
  (void)sp_number(c, o, path, "tolerance", &st->tolerance);
  long long ll;
  if (sp_integer(c, o, path, "max_steps", 1, 1000000000000LL, &ll) == 1) st->max_steps = (long)ll;
  json_t *v;
  switch (st->kind) {
  case MSC_STAGE_EQUILIBRATE:
    break;
  case MSC_STAGE_RUN:
  case MSC_STAGE_HOLD: {
    int hd = sp_number(c, o, path, "duration", &st->duration);
    int hs = sp_integer(c, o, path, "steps", 1, 1000000000000LL, &ll);
    if (hs == 1) st->steps = (long)ll;
    if (hd == 1 && hs == 1) {
      char p[SP_PATH_MAX];
      sp_path(p, path, "steps");
      sp_err(c, p, "give duration (s) or steps, not both");
    }
    break;
  }
  case MSC_STAGE_CONDENSE:
  case MSC_STAGE_EVAPORATE:
  case MSC_STAGE_WETTING_PATH:
  case MSC_STAGE_DRYING_PATH:
    if (sp_integer(c, o, path, "increments", 1, 100000, &ll) == 1) st->increments = (int)ll;
    if (st->kind == MSC_STAGE_WETTING_PATH || st->kind == MSC_STAGE_DRYING_PATH) {
      if ((v = sp_require(c, o, path, "saturations", "a list of degrees of saturation"))) {
        char p[SP_PATH_MAX];
        sp_path(p, path, "saturations");
        parse_stage_saturations(c, v, p, st);
      }
    } else {
      int hv = sp_number(c, o, path, "to_volume", &st->to_volume);
      int hs = sp_number(c, o, path, "to_saturation", &st->to_saturation);
      if (hv == 0 && hs == 0) {
        sp_err(c, path, "\"%s\" needs a target: to_volume (m^3) or to_saturation", stage_words[k]);
      } else if (hv == 1 && hs == 1) {
        char p[SP_PATH_MAX];
        sp_path(p, path, "to_saturation");
        sp_err(c, p, "give to_volume or to_saturation, not both");
      }
    }
    break;
  case MSC_STAGE_REMOVE_WALLS:
    if ((v = json_object_get(o, "walls"))) {
      char p[SP_PATH_MAX];
      sp_path(p, path, "walls");
      parse_stage_walls(c, v, p, st);
    } else {
      st->n_walls = -1; /* default: all */
    }
    break;
  case MSC_STAGE_COMPACT:
    if (sp_require(c, o, path, "stress", "target confining stress in Pa"))
      (void)sp_number(c, o, path, "stress", &st->stress);
    break;
  }
}

void sp_parse_protocol(sp_ctx *c, const json_t *arr, msc_scene *s) {
  size_t n = json_array_size(arr);
  if (n == 0) {
    sp_err(c, "/protocol", "must hold at least one stage (leave it out for a single \"equilibrate\")");
    return;
  }
  if (n > 100000) {
    sp_err(c, "/protocol", "%zu stages; the limit is 100000", n);
    return;
  }
  s->stages = calloc(n, sizeof *s->stages);
  if (!s->stages) {
    sp_err(c, "/protocol", "out of memory");
    return;
  }
  s->n_stages = (int)n;
  for (size_t i = 0; i < n; i++) {
    char p[SP_PATH_MAX];
    sp_path_index(p, "/protocol", i);
    parse_stage(c, json_array_get(arr, i), p, &s->stages[i]);
  }
}

void sp_parse_record(sp_ctx *c, const json_t *o, msc_scene *s) {
  const char *path = "/record";
  static const char *const keys[] = {"every_steps", "snapshots", "grains", "clusters", "stress", NULL};
  static const char *const snap_keys[] = {"at", "every_steps", "fields", NULL};
  static const char *const at_words[] = {"stage_end", NULL};
  static const char *const field_words[] = {"phi", "pressure", "velocity", "solid", NULL};
  static const unsigned field_bits[] = {MSC_FIELD_PHI, MSC_FIELD_PRESSURE, MSC_FIELD_VELOCITY,
                                        MSC_FIELD_SOLID};
  msc_record_spec *r = &s->record;
  sp_check_keys(c, o, path, keys);
  long long ll;
  if (sp_integer(c, o, path, "every_steps", 1, 1000000000000LL, &ll) == 1) r->every_steps = (long)ll;
  (void)sp_bool(c, o, path, "grains", &r->grains);
  (void)sp_bool(c, o, path, "clusters", &r->clusters);
  (void)sp_bool(c, o, path, "stress", &r->stress);
  json_t *snap = json_object_get(o, "snapshots");
  if (!snap) return;
  const char *ps = "/record/snapshots";
  if (!sp_is_object(c, snap, ps)) return;
  sp_check_keys(c, snap, ps, snap_keys);
  int k;
  int has_at = sp_enum(c, snap, ps, "at", at_words, &k);
  int has_every = sp_integer(c, snap, ps, "every_steps", 1, 1000000000000LL, &ll);
  if (has_at == 1) r->snapshot_mode = MSC_SNAPSHOT_STAGE_END;
  if (has_every == 1) {
    r->snapshot_mode = MSC_SNAPSHOT_EVERY;
    r->snapshot_every_steps = (long)ll;
  }
  if (has_at == 0 && has_every == 0) sp_err(c, ps, "needs \"at\": \"stage_end\" or \"every_steps\": N");
  if (has_at != 0 && has_every != 0)
    sp_err(c, "/record/snapshots/every_steps", "give \"at\" or \"every_steps\", not both");
  r->snapshot_fields = MSC_FIELD_PHI; /* default: the phase field alone, the smallest useful snapshot */
  json_t *fields = json_object_get(snap, "fields");
  if (!fields) return;
  const char *pf = "/record/snapshots/fields";
  if (!json_is_array(fields) || json_array_size(fields) == 0) {
    sp_err(c, pf, "expected a non-empty array of field names (got %s)", sp_type_name(fields));
    return;
  }
  r->snapshot_fields = 0;
  for (size_t i = 0; i < json_array_size(fields); i++) {
    char p[SP_PATH_MAX];
    sp_path_index(p, pf, i);
    if (sp_enum_of(c, json_array_get(fields, i), p, field_words, &k) == 1)
      r->snapshot_fields |= field_bits[k];
  }
}

void sp_parse_device(sp_ctx *c, const json_t *v, msc_scene *s) {
  const char *path = "/device";
  if (!json_is_string(v)) {
    sp_err(c, path, "expected a string: \"auto\", \"cpu\", \"cuda\" or \"cuda:N\" (got %s)", sp_type_name(v));
    return;
  }
  const char *d = json_string_value(v);
  if (strcmp(d, "auto") == 0) {
    s->device.kind = MSC_DEVICE_AUTO;
  } else if (strcmp(d, "cpu") == 0) {
    s->device.kind = MSC_DEVICE_CPU;
  } else if (strcmp(d, "cuda") == 0) {
    s->device.kind = MSC_DEVICE_CUDA;
    s->device.index = -1;
  } else if (strncmp(d, "cuda:", 5) == 0) {
    const char *num = d + 5;
    size_t n = strlen(num);
    bool digits = n >= 1 && n <= 4;
    for (size_t i = 0; i < n && digits; i++) digits = num[i] >= '0' && num[i] <= '9';
    if (!digits) {
      sp_err(c, path, "\"cuda:N\" needs a device number N >= 0 (got \"%.40s\")", d);
      return;
    }
    s->device.kind = MSC_DEVICE_CUDA;
    s->device.index = atoi(num);
  } else {
    static const char *const words[] = {"auto", "cpu", "cuda", NULL};
    const char *near = sp_closest(d, words);
    if (near)
      sp_err(c, path,
             "must be \"auto\", \"cpu\", \"cuda\" or \"cuda:N\" (got \"%.40s\"; did you mean \"%s\"?)", d,
             near);
    else
      sp_err(c, path, "must be \"auto\", \"cpu\", \"cuda\" or \"cuda:N\" (got \"%.40s\")", d);
  }
}
