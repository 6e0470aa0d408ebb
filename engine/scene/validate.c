/* Physical sanity of a filled scene. The spec parser (api/spec.c) checks shapes and types; this file checks
 * what only makes sense with the whole scene in view: grains inside the domain, overlaps, volumes against the
 * pore space, stage targets against the water present. It stops at the first problem (the contract returns
 * one msc_error) and names the JSON pointer of the field, its value and the limit.
 *
 * Overlap rule (docs/spec.md): fixed grains may interpenetrate by up to 20 % of the smaller radius (10 % of
 * its diameter): they feel no contact force, and the reference triplet overlaps by 0.5 mm at R = 4.4 mm
 * (11.4 % of R). A pair with a free grain may overlap by at most 5 % of the smaller radius: deeper, the first
 * DEM step would fire the grains apart. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "meniscus/scene.h"

#define FIXED_OVERLAP_MAX_FRACTION 0.20 /* of the smaller radius */
#define FREE_OVERLAP_MAX_FRACTION 0.05  /* of the smaller radius */
#define WALL_OVERLAP_MAX_FRACTION 0.05  /* of the radius, free grain against a wall */

/* snprintf for JSON pointers; through vsnprintf so the compiler does not flag the (intended) truncation of
 * absurdly long paths */
static void pathf(char *dst, size_t n, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void pathf(char *dst, size_t n, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(dst, n, fmt, ap);
  va_end(ap);
}

static const char *axis_name(int a) {
  static const char *const names[3] = {"x", "y", "z"};
  return names[a];
}

static int check_finite(const char *path, double v, msc_error *err) {
  if (!isfinite(v)) return msc_error_set(err, path, "must be a finite number (got %g)", v);
  return 0;
}

static int check_positive(const char *path, double v, msc_error *err) {
  if (!isfinite(v) || !(v > 0.0)) return msc_error_set(err, path, "must be > 0 (got %g)", v);
  return 0;
}

static int check_range(const char *path, double v, double lo, double hi, msc_error *err) {
  if (!isfinite(v) || v < lo || v > hi)
    return msc_error_set(err, path, "must be in [%g, %g] (got %g)", lo, hi, v);
  return 0;
}

static int check_vec_finite(const char *path, const double v[3], msc_error *err) {
  char p[256];
  for (int a = 0; a < 3; a++) {
    pathf(p, sizeof p, "%s/%d", path, a);
    if (check_finite(p, v[a], err)) return -1;
  }
  return 0;
}

static int check_material(const char *path, const msc_material *m, msc_error *err) {
  char p[256];
  pathf(p, sizeof p, "%s/young_modulus", path);
  if (check_positive(p, m->young_modulus, err)) return -1;
  pathf(p, sizeof p, "%s/poisson_ratio", path);
  /* thermodynamic bounds of an isotropic solid: -1 < nu < 0.5 */
  if (!isfinite(m->poisson_ratio) || m->poisson_ratio <= -1.0 || m->poisson_ratio >= 0.5)
    return msc_error_set(err, p, "must be in (-1, 0.5) (got %g)", m->poisson_ratio);
  pathf(p, sizeof p, "%s/friction", path);
  if (check_range(p, m->friction, 0.0, 10.0, err)) return -1;
  pathf(p, sizeof p, "%s/density", path);
  if (check_positive(p, m->density, err)) return -1;
  pathf(p, sizeof p, "%s/restitution", path);
  if (!isfinite(m->restitution) || m->restitution <= 0.0 || m->restitution > 1.0)
    return msc_error_set(err, p, "must be in (0, 1] (got %g)", m->restitution);
  pathf(p, sizeof p, "%s/rolling_friction", path);
  if (check_range(p, m->rolling_friction, 0.0, 10.0, err)) return -1;
  return 0;
}

static int check_angle(const char *path, double deg, bool optional, msc_error *err) {
  if (optional && isnan(deg)) return 0;
  if (!isfinite(deg) || deg < 0.0 || deg > 180.0)
    return msc_error_set(err, path, "must be in [0, 180] degrees (got %g)", deg);
  return 0;
}

/* Separation vector b - a with the minimum-image convention on periodic axes. */
static double pair_distance(const msc_scene *s, const double a[3], const double b[3]) {
  double d2 = 0.0;
  for (int k = 0; k < 3; k++) {
    double d = b[k] - a[k];
    if (s->boundary[k] == MSC_BOUNDARY_PERIODIC) d -= s->size[k] * round(d / s->size[k]);
    d2 += d * d;
  }
  return sqrt(d2);
}

static int validate_domain(const msc_scene *s, msc_error *err) {
  char p[256];
  for (int a = 0; a < 3; a++) {
    pathf(p, sizeof p, "/scene/domain/size/%d", a);
    if (check_positive(p, s->size[a], err)) return -1;
    pathf(p, sizeof p, "/scene/domain/boundary/%d", a);
    if (s->boundary[a] != MSC_BOUNDARY_PERIODIC && s->boundary[a] != MSC_BOUNDARY_WALL)
      return msc_error_set(err, p, "must be \"periodic\" or \"wall\" (got %d)", (int)s->boundary[a]);
  }
  if (check_vec_finite("/scene/domain/origin", s->origin, err)) return -1;
  if (check_vec_finite("/scene/gravity", s->gravity, err)) return -1;
  return 0;
}

static int validate_fluids(const msc_scene *s, msc_error *err) {
  if (s->n_fluids < 0 || s->n_fluids > 2)
    return msc_error_set(err, "/scene/fluids", "n_fluids must be 0, 1 or 2 (got %d)", s->n_fluids);
  if (s->n_fluids >= 1) {
    if (check_positive("/scene/fluids/liquid/density", s->liquid.density, err)) return -1;
    if (check_positive("/scene/fluids/liquid/viscosity", s->liquid.viscosity, err)) return -1;
  }
  if (s->n_fluids == 2) {
    if (check_positive("/scene/fluids/gas/density", s->gas.density, err)) return -1;
    if (check_positive("/scene/fluids/gas/viscosity", s->gas.viscosity, err)) return -1;
    if (!(s->gas.density < s->liquid.density))
      return msc_error_set(err, "/scene/fluids/gas/density",
                           "the gas must be lighter than the liquid (got %g kg/m^3, liquid %g kg/m^3)",
                           s->gas.density, s->liquid.density);
    if (isnan(s->surface_tension))
      return msc_error_set(err, "/scene/fluids/surface_tension",
                           "is required with two fluids (liquid and gas), in N/m");
    if (check_positive("/scene/fluids/surface_tension", s->surface_tension, err)) return -1;
  } else if (!isnan(s->surface_tension)) {
    return msc_error_set(err, "/scene/fluids/surface_tension",
                         "needs two fluids: this scene has %d (got %g N/m)", s->n_fluids, s->surface_tension);
  }
  return 0;
}

static int validate_grains(const msc_scene *s, msc_error *err) {
  char p[256];
  if (s->n_grains > 0 && !s->grains) return msc_error_set(err, "/scene/grains", "grain array missing");
  for (int i = 0; i < s->n_grains; i++) {
    const msc_grain *g = &s->grains[i];
    pathf(p, sizeof p, "/scene/grains/%d/radius", i);
    if (check_positive(p, g->radius, err)) return -1;
    pathf(p, sizeof p, "/scene/grains/%d/center", i);
    if (check_vec_finite(p, g->center, err)) return -1;
    pathf(p, sizeof p, "/scene/grains/%d/velocity", i);
    if (check_vec_finite(p, g->velocity, err)) return -1;
    pathf(p, sizeof p, "/scene/grains/%d/angular_velocity", i);
    if (check_vec_finite(p, g->angular_velocity, err)) return -1;
    pathf(p, sizeof p, "/scene/grains/%d/contact_angle_deg", i);
    if (check_angle(p, g->contact_angle_deg, true, err)) return -1;
    pathf(p, sizeof p, "/scene/grains/%d/material", i);
    if (check_material(p, &g->material, err)) return -1;
    for (int a = 0; a < 3; a++) {
      double lo = s->origin[a], hi = s->origin[a] + s->size[a], c = g->center[a], r = g->radius;
      pathf(p, sizeof p, "/scene/grains/%d/center/%d", i, a);
      if (s->boundary[a] == MSC_BOUNDARY_PERIODIC) {
        if (c < lo || c >= hi)
          return msc_error_set(err, p, "centre %s = %g m is outside the periodic domain [%g, %g) m",
                               axis_name(a), c, lo, hi);
        if (2.0 * r > s->size[a])
          return msc_error_set(err, p,
                               "grain diameter %g m exceeds the periodic domain length %g m along %s: it "
                               "would touch its own image",
                               2.0 * r, s->size[a], axis_name(a));
      } else if (c - r < lo || c + r > hi) {
        return msc_error_set(
            err, p,
            "the sphere (centre %s = %g m, radius %g m) crosses the wall faces of the domain "
            "[%g, %g] m",
            axis_name(a), c, r, lo, hi);
      }
    }
  }
  /* pairwise overlaps: O(n^2) is a few tens of milliseconds for the reference 3,750 grains */
  for (int i = 0; i < s->n_grains; i++) {
    for (int j = i + 1; j < s->n_grains; j++) {
      const msc_grain *a = &s->grains[i], *b = &s->grains[j];
      double d = pair_distance(s, a->center, b->center);
      double overlap = a->radius + b->radius - d;
      if (overlap <= 0.0) continue;
      double r_small = fmin(a->radius, b->radius);
      bool both_fixed = a->fixed && b->fixed;
      double frac = both_fixed ? FIXED_OVERLAP_MAX_FRACTION : FREE_OVERLAP_MAX_FRACTION;
      if (overlap > frac * r_small) {
        pathf(p, sizeof p, "/scene/grains/%d/center", j);
        return msc_error_set(
            err, p,
            "grains %d and %d overlap by %g m (%.1f %% of the smaller radius %g m); the limit "
            "is %.0f %% for %s",
            i, j, overlap, 100.0 * overlap / r_small, r_small, 100.0 * frac,
            both_fixed ? "two fixed grains" : "a pair with a free grain");
      }
    }
  }
  return 0;
}

static int validate_walls(const msc_scene *s, msc_error *err) {
  char p[256];
  if (s->n_walls > 0 && !s->walls) return msc_error_set(err, "/scene/walls", "wall array missing");
  for (int w = 0; w < s->n_walls; w++) {
    const msc_wall *wl = &s->walls[w];
    pathf(p, sizeof p, "/scene/walls/%d/normal", w);
    if (check_vec_finite(p, wl->normal, err)) return -1;
    double nn =
        sqrt(wl->normal[0] * wl->normal[0] + wl->normal[1] * wl->normal[1] + wl->normal[2] * wl->normal[2]);
    if (fabs(nn - 1.0) > 1e-9) return msc_error_set(err, p, "must be a unit vector (got |n| = %g)", nn);
    pathf(p, sizeof p, "/scene/walls/%d/offset", w);
    if (check_finite(p, wl->offset, err)) return -1;
    pathf(p, sizeof p, "/scene/walls/%d/velocity", w);
    if (check_vec_finite(p, wl->velocity, err)) return -1;
    if (wl->servo) {
      pathf(p, sizeof p, "/scene/walls/%d/servo_stress", w);
      if (check_positive(p, wl->servo_stress, err)) return -1;
    }
    pathf(p, sizeof p, "/scene/walls/%d/contact_angle_deg", w);
    if (check_angle(p, wl->contact_angle_deg, true, err)) return -1;
    pathf(p, sizeof p, "/scene/walls/%d/material", w);
    if (check_material(p, &wl->material, err)) return -1;
    for (int i = 0; i < s->n_grains; i++) {
      const msc_grain *g = &s->grains[i];
      double h = wl->normal[0] * g->center[0] + wl->normal[1] * g->center[1] + wl->normal[2] * g->center[2] -
                 wl->offset;
      double allowed = (g->fixed ? FIXED_OVERLAP_MAX_FRACTION : WALL_OVERLAP_MAX_FRACTION) * g->radius;
      if (h < g->radius - allowed) {
        pathf(p, sizeof p, "/scene/grains/%d/center", i);
        return msc_error_set(
            err, p,
            "grain %d is %g m from wall %d on its side (n.x - offset), less than its radius %g m "
            "minus the allowed overlap %g m",
            i, h, w, g->radius, allowed);
      }
    }
  }
  return 0;
}

static int validate_packing(const msc_scene *s, msc_error *err) {
  const msc_packing *pk = &s->packing;
  if (!pk->enabled) return 0;
  if (s->n_grains > 0 && !pk->generated) /* (dem) generated: the grains are the packing's output */
    return msc_error_set(err, "/scene/packing",
                         "a generated packing and an explicit grain list are exclusive (got %d grains)",
                         s->n_grains);
  if (pk->count <= 0) return msc_error_set(err, "/scene/packing/count", "must be > 0 (got %d)", pk->count);
  if (check_positive("/scene/packing/diameter_min", pk->diameter_min, err)) return -1;
  if (check_positive("/scene/packing/diameter_max", pk->diameter_max, err)) return -1;
  if (pk->diameter_max < pk->diameter_min)
    return msc_error_set(err, "/scene/packing/diameter_max", "must be >= diameter_min %g m (got %g m)",
                         pk->diameter_min, pk->diameter_max);
  double side_min = fmin(s->size[0], fmin(s->size[1], s->size[2]));
  if (pk->diameter_max >= side_min)
    return msc_error_set(err, "/scene/packing/diameter_max",
                         "must be smaller than the shortest domain side %g m (got %g m)", side_min,
                         pk->diameter_max);
  if (!isnan(pk->target_porosity) && !isnan(pk->confining_stress))
    return msc_error_set(err, "/scene/packing", "give target_porosity or confining_stress, not both");
  if (!isnan(pk->target_porosity) &&
      (!isfinite(pk->target_porosity) || pk->target_porosity <= 0.0 || pk->target_porosity >= 1.0))
    return msc_error_set(err, "/scene/packing/target_porosity", "must be in (0, 1) (got %g)",
                         pk->target_porosity);
  if (!isnan(pk->confining_stress) &&
      check_positive("/scene/packing/confining_stress", pk->confining_stress, err))
    return -1;
  /* the solids alone must fit: a solid fraction above random close packing (~0.64) cannot be generated */
  double v_box = s->size[0] * s->size[1] * s->size[2];
  double d_mean = 0.5 * (pk->diameter_min + pk->diameter_max);
  double v_solid = pk->count * M_PI / 6.0 * d_mean * d_mean * d_mean;
  if (v_solid > 0.64 * v_box)
    return msc_error_set(err, "/scene/packing/count",
                         "%d grains of mean diameter %g m fill %.0f %% of the domain; random close packing "
                         "allows at most 64 %%",
                         pk->count, d_mean, 100.0 * v_solid / v_box);
  return 0;
}

/* The DEM's cell list (engine/dem/dem.c) needs every periodic axis to hold two cells of 2 R_max + skin (skin
 * = 0.1 R_min): a shorter axis fails when the run starts, so it is refused here (docs/stability.md, Owed 11).
 * Only with free grains (explicit or a generated packing): fixed grains never enter the DEM. */
#define DEM_SKIN_FRACTION 0.1 /* of the smallest radius, as engine/dem/dem.c */
static int validate_dem_box(const msc_scene *s, msc_error *err) {
  bool free_grains = s->packing.enabled && s->packing.count > 0;
  double r_max = 0.0, r_min = INFINITY;
  for (int i = 0; i < s->n_grains; i++) {
    free_grains |= !s->grains[i].fixed;
    r_max = fmax(r_max, s->grains[i].radius);
    r_min = fmin(r_min, s->grains[i].radius);
  }
  if (s->packing.enabled && s->packing.count > 0) {
    r_max = fmax(r_max, 0.5 * s->packing.diameter_max);
    r_min = fmin(r_min, 0.5 * s->packing.diameter_min);
  }
  if (!free_grains || !isfinite(r_min)) return 0;
  const double need = 2.0 * (2.0 * r_max + DEM_SKIN_FRACTION * r_min);
  char p[64];
  for (int a = 0; a < 3; a++) {
    if (s->boundary[a] != MSC_BOUNDARY_PERIODIC || s->size[a] >= need) continue;
    pathf(p, sizeof p, "/scene/domain/size/%d", a);
    return msc_error_set(err, p,
                         "periodic axis %s is %g m long: with free grains the DEM cell list needs at least "
                         "2 (2 R_max + skin) = %g m (R_max %g m, skin %g m)",
                         axis_name(a), s->size[a], need, r_max, DEM_SKIN_FRACTION * r_min);
  }
  return 0;
}

/* The sample region of S_r and theta_w (docs/observables.md): an explicit box lies in the domain and holds
 * some volume; "packing" needs a packing. */
static int validate_saturation_region(const msc_scene *s, msc_error *err) {
  const msc_saturation_region *r = &s->saturation_region;
  const char *P = "/scene/saturation_region";
  char p[64];
  switch (r->rule) {
  case MSC_REGION_AUTO:
  case MSC_REGION_DOMAIN:
    return 0;
  case MSC_REGION_PACKING:
    if (!s->packing.enabled)
      return msc_error_set(err, P,
                           "\"packing\" is the box of the scene's packing: this scene has no packing");
    return 0;
  case MSC_REGION_BOX:
    break;
  default:
    return msc_error_set(err, P, "unknown region rule %d", (int)r->rule);
  }
  if (check_vec_finite("/scene/saturation_region/lo", r->lo, err)) return -1;
  if (check_vec_finite("/scene/saturation_region/hi", r->hi, err)) return -1;
  for (int a = 0; a < 3; a++) {
    const double lo = s->origin[a], hi = s->origin[a] + s->size[a], tol = 1e-9 * s->size[a];
    pathf(p, sizeof p, "%s/hi/%d", P, a);
    if (!(r->hi[a] > r->lo[a]))
      return msc_error_set(err, p, "the box is empty along %s: hi %g m must exceed lo %g m", axis_name(a),
                           r->hi[a], r->lo[a]);
    if (r->hi[a] > hi + tol)
      return msc_error_set(err, p, "%s = %g m is outside the domain [%g, %g] m", axis_name(a), r->hi[a], lo,
                           hi);
    pathf(p, sizeof p, "%s/lo/%d", P, a);
    if (r->lo[a] < lo - tol)
      return msc_error_set(err, p, "%s = %g m is outside the domain [%g, %g] m", axis_name(a), r->lo[a], lo,
                           hi);
  }
  return 0;
}

/* Pore volume of the whole domain: the bound of a liquid volume. */
static double pore_volume(const msc_scene *s) {
  double v = s->size[0] * s->size[1] * s->size[2];
  /* overlaps are ignored: they are small by the overlap rule, and ignoring them errs on the strict side */
  for (int i = 0; i < s->n_grains; i++) {
    double r = s->grains[i].radius;
    v -= 4.0 / 3.0 * M_PI * r * r * r;
  }
  return v;
}

/* Liquid volume at the start, when it is known from the spec (NAN when it depends on a generated packing or
 * on seeding at contacts). */
static double initial_liquid_volume(const msc_scene *s) {
  if (s->n_fluids < 2) return NAN;
  if (s->packing.enabled || s->seed_at_contacts.enabled) return NAN;
  if (s->saturated) return pore_volume(s);
  double v = 0.0;
  for (int b = 0; b < s->n_bridges; b++) v += s->bridges[b].volume;
  for (int d = 0; d < s->n_droplets; d++) v += 4.0 / 3.0 * M_PI * pow(s->droplets[d].radius, 3);
  return v;
}

static int validate_water(const msc_scene *s, msc_error *err) {
  char p[256];
  bool any = s->n_bridges > 0 || s->n_droplets > 0 || s->seed_at_contacts.enabled || s->saturated;
  if (!any) return 0;
  if (s->n_fluids < 2)
    return msc_error_set(err, "/scene/water",
                         "initial water needs two fluids (liquid and gas); this scene has %d", s->n_fluids);
  if (s->saturated && (s->n_bridges > 0 || s->n_droplets > 0 || s->seed_at_contacts.enabled))
    return msc_error_set(
        err, "/scene/water/fill",
        "\"saturated\" fills every pore: it cannot be combined with bridges, droplets or seeding");
  for (int b = 0; b < s->n_bridges; b++) {
    const msc_bridge *br = &s->bridges[b];
    for (int k = 0; k < 2; k++) {
      pathf(p, sizeof p, "/scene/water/bridges/%d/grains/%d", b, k);
      if (br->grains[k] < 0 || br->grains[k] >= s->n_grains)
        return msc_error_set(err, p, "grain index %d out of range [0, %d)", br->grains[k], s->n_grains);
    }
    if (br->grains[0] == br->grains[1]) {
      pathf(p, sizeof p, "/scene/water/bridges/%d/grains/1", b);
      return msc_error_set(err, p, "a bridge joins two distinct grains (got %d twice)", br->grains[0]);
    }
    pathf(p, sizeof p, "/scene/water/bridges/%d/volume", b);
    if (check_positive(p, br->volume, err)) return -1;
    /* a bridge cannot span a gap wider than its rupture distance, (1 + theta/2) V^(1/3) (Lian, Thornton &
     * Adams 1993, theta in radians): such a spec describes two separate drops, not a bridge */
    const msc_grain *ga = &s->grains[br->grains[0]], *gb = &s->grains[br->grains[1]];
    double gap = pair_distance(s, ga->center, gb->center) - ga->radius - gb->radius;
    double theta_rad =
        0.5 *
        (msc_scene_grain_contact_angle(s, br->grains[0]) + msc_scene_grain_contact_angle(s, br->grains[1])) *
        M_PI / 180.0;
    double rupture = (1.0 + 0.5 * theta_rad) * cbrt(br->volume);
    if (gap > rupture)
      return msc_error_set(
          err, p,
          "a bridge of %g m^3 between grains %d and %d cannot span their surface gap of %g m: it "
          "ruptures beyond (1 + theta/2) V^(1/3) = %g m",
          br->volume, br->grains[0], br->grains[1], gap, rupture);
  }
  for (int d = 0; d < s->n_droplets; d++) {
    const msc_droplet *dr = &s->droplets[d];
    pathf(p, sizeof p, "/scene/water/droplets/%d/radius", d);
    if (check_positive(p, dr->radius, err)) return -1;
    pathf(p, sizeof p, "/scene/water/droplets/%d/center", d);
    if (check_vec_finite(p, dr->center, err)) return -1;
    for (int a = 0; a < 3; a++) {
      double lo = s->origin[a], hi = s->origin[a] + s->size[a];
      pathf(p, sizeof p, "/scene/water/droplets/%d/center/%d", d, a);
      if (dr->center[a] < lo || dr->center[a] > hi)
        return msc_error_set(err, p, "centre %s = %g m is outside the domain [%g, %g] m", axis_name(a),
                             dr->center[a], lo, hi);
    }
  }
  const msc_seed_at_contacts *sc = &s->seed_at_contacts;
  if (sc->enabled) {
    if (!isfinite(sc->cutoff) || sc->cutoff < 0.0)
      return msc_error_set(err, "/scene/water/seed_at_contacts/cutoff", "must be >= 0 (got %g)", sc->cutoff);
    bool has_v = !isnan(sc->volume_each), has_s = !isnan(sc->target_saturation);
    if (has_v == has_s)
      return msc_error_set(err, "/scene/water/seed_at_contacts",
                           "give exactly one of volume_each (m^3) or target_saturation");
    if (has_v && check_positive("/scene/water/seed_at_contacts/volume_each", sc->volume_each, err)) return -1;
    if (has_s &&
        (!isfinite(sc->target_saturation) || sc->target_saturation <= 0.0 || sc->target_saturation > 1.0))
      return msc_error_set(err, "/scene/water/seed_at_contacts/target_saturation",
                           "must be in (0, 1] (got %g)", sc->target_saturation);
  }
  double v0 = initial_liquid_volume(s), vp = pore_volume(s);
  if (!s->saturated && isfinite(v0) && v0 > vp)
    return msc_error_set(
        err, "/scene/water",
        "the initial liquid volume %g m^3 exceeds the pore volume %g m^3 (domain minus grains)", v0, vp);
  return 0;
}

static int validate_numerics(const msc_scene *s, msc_error *err) {
  const msc_numerics *n = &s->numerics;
  if (isnan(n->dx)) {
    if (check_range("/numerics/cells_per_radius", n->cells_per_radius, 1.0, 1000.0, err)) return -1;
  } else if (check_positive("/numerics/dx", n->dx, err)) {
    return -1;
  }
  if (check_range("/numerics/interface_width_cells", n->interface_width_cells, 1.0, 32.0, err)) return -1;
  if (n->lattice != MSC_LATTICE_D3Q19 && n->lattice != MSC_LATTICE_D3Q27)
    return msc_error_set(err, "/numerics/lattice", "must be D3Q19 or D3Q27");
  if (n->phase_lattice != MSC_LATTICE_D3Q7 && n->phase_lattice != MSC_LATTICE_D3Q15)
    return msc_error_set(err, "/numerics/phase_lattice", "must be D3Q7 or D3Q15");
  if (n->collision != MSC_COLLISION_MRT && n->collision != MSC_COLLISION_BGK)
    return msc_error_set(err, "/numerics/collision", "must be mrt or bgk");
  if (n->viscosity_interpolation != MSC_VISC_LINEAR && n->viscosity_interpolation != MSC_VISC_HARMONIC)
    return msc_error_set(err, "/numerics/viscosity_interpolation", "must be linear or harmonic");
  if (!(n->runaway_speed_lat > 0.0 && n->runaway_speed_lat <= 1.0)) /* NaN fails too */
    return msc_error_set(err, "/numerics/runaway_speed_lat", "must be in (0, 1] cells/step (got %g)",
                         n->runaway_speed_lat);
  if (!isfinite(n->equilibrium_tolerance) || n->equilibrium_tolerance <= 0.0 ||
      n->equilibrium_tolerance >= 1.0)
    return msc_error_set(err, "/numerics/equilibrium_tolerance", "must be in (0, 1) (got %g)",
                         n->equilibrium_tolerance);
  if (n->max_steps_per_stage <= 0)
    return msc_error_set(err, "/numerics/max_steps_per_stage", "must be > 0 (got %ld)",
                         n->max_steps_per_stage);
  if (check_positive("/numerics/surface_tension_lattice", n->surface_tension_lattice, err)) return -1;
  if (!isfinite(n->tau_liquid) || n->tau_liquid <= 0.5)
    return msc_error_set(err, "/numerics/tau_liquid", "must be > 0.5 (positive viscosity) (got %g)",
                         n->tau_liquid);
  if (check_positive("/numerics/mobility_lattice", n->mobility_lattice, err)) return -1;
  if (!isnan(n->density_ratio_lattice) &&
      (!isfinite(n->density_ratio_lattice) || n->density_ratio_lattice < 1.0))
    return msc_error_set(err, "/numerics/density_ratio_lattice", "must be >= 1 (got %g)",
                         n->density_ratio_lattice);
  return 0;
}

static bool stage_needs_two_fluids(msc_stage_kind k) {
  return k == MSC_STAGE_CONDENSE || k == MSC_STAGE_EVAPORATE || k == MSC_STAGE_WETTING_PATH ||
         k == MSC_STAGE_DRYING_PATH;
}

static int validate_stages(const msc_scene *s, msc_error *err) {
  char p[256];
  if (s->n_stages > 0 && !s->stages) return msc_error_set(err, "/protocol", "stage array missing");
  /* vp bounds a liquid volume; vs, the sample region's pore volume (NAN until a packing is generated),
   * converts a degree of saturation S_r = V_w / vs into a volume (docs/observables.md). The liquid so far is
   * followed as a volume (v_now) and as a saturation (s_now), each NAN when unknown: a check is skipped
   * when its side is. */
  const double vp = pore_volume(s), vs = msc_scene_sample_pore_volume(s);
  double v_now = initial_liquid_volume(s);
  double s_now = isfinite(v_now) && vs > 0.0 ? v_now / vs : NAN;
  for (int k = 0; k < s->n_stages; k++) {
    const msc_stage *st = &s->stages[k];
    const char *kw = msc_stage_kind_name(st->kind);
    pathf(p, sizeof p, "/protocol/%d/stage", k);
    if (strcmp(kw, "unknown") == 0) return msc_error_set(err, p, "unknown stage kind %d", (int)st->kind);
    if (stage_needs_two_fluids(st->kind) && s->n_fluids < 2)
      return msc_error_set(err, p,
                           "\"%s\" changes the liquid volume: it needs two fluids (this scene has %d)", kw,
                           s->n_fluids);
    if (!isnan(st->tolerance)) {
      pathf(p, sizeof p, "/protocol/%d/tolerance", k);
      if (!isfinite(st->tolerance) || st->tolerance <= 0.0 || st->tolerance >= 1.0)
        return msc_error_set(err, p, "must be in (0, 1) (got %g)", st->tolerance);
    }
    if (st->max_steps < 0) {
      pathf(p, sizeof p, "/protocol/%d/max_steps", k);
      return msc_error_set(err, p, "must be > 0 (got %ld)", st->max_steps);
    }
    switch (st->kind) {
    case MSC_STAGE_EQUILIBRATE:
      break;
    case MSC_STAGE_RUN:
    case MSC_STAGE_HOLD: {
      bool has_d = !isnan(st->duration), has_s = st->steps > 0;
      if (has_d == has_s) {
        pathf(p, sizeof p, "/protocol/%d", k);
        return msc_error_set(err, p, "\"%s\" needs exactly one of duration (s) or steps", kw);
      }
      if (has_d) {
        pathf(p, sizeof p, "/protocol/%d/duration", k);
        if (check_positive(p, st->duration, err)) return -1;
      }
      break;
    }
    case MSC_STAGE_CONDENSE:
    case MSC_STAGE_EVAPORATE: {
      bool cond = st->kind == MSC_STAGE_CONDENSE;
      bool has_v = !isnan(st->to_volume), has_s = !isnan(st->to_saturation);
      if (has_v == has_s) {
        pathf(p, sizeof p, "/protocol/%d", k);
        return msc_error_set(err, p, "\"%s\" needs exactly one of to_volume (m^3) or to_saturation", kw);
      }
      if (st->increments < 1) {
        pathf(p, sizeof p, "/protocol/%d/increments", k);
        return msc_error_set(err, p, "must be >= 1 (got %d)", st->increments);
      }
      double target, target_s;
      if (has_v) {
        pathf(p, sizeof p, "/protocol/%d/to_volume", k);
        if (!isfinite(st->to_volume) || st->to_volume < 0.0)
          return msc_error_set(err, p, "must be >= 0 m^3 (got %g)", st->to_volume);
        /* evaporating to exactly nothing leaves no interface for the volume operator to move (docs/model.md):
         * measured to end in NaN (docs/stability.md, case evaporate_to_zero), so it is refused */
        if (st->to_volume <= 0.0)
          return msc_error_set(err, p,
                               "must be > 0 m^3 (got %g): the volume operator moves the interface, so some "
                               "liquid must remain",
                               st->to_volume);
        if (st->to_volume > vp)
          return msc_error_set(err, p, "%g m^3 exceeds the pore volume %g m^3", st->to_volume, vp);
        target = st->to_volume;
        target_s = vs > 0.0 ? target / vs : NAN;
      } else {
        pathf(p, sizeof p, "/protocol/%d/to_saturation", k);
        if (check_range(p, st->to_saturation, 0.0, 1.0, err)) return -1;
        if (st->to_saturation <= 0.0)
          return msc_error_set(err, p, "must be > 0 (got %g): some liquid must remain", st->to_saturation);
        target_s = st->to_saturation;
        target = target_s * vs;
      }
      if (!(isfinite(v_now) && isfinite(target)) && isfinite(s_now) && isfinite(target_s)) {
        /* compare as saturations: the sample's pore volume is not known yet (a packing) */
        if (cond ? !(target_s > s_now) : !(target_s < s_now))
          return msc_error_set(err, p,
                               "%s must %s the degree of saturation: target %g is not %s the saturation "
                               "before this stage, %g",
                               kw, cond ? "raise" : "lower", target_s, cond ? "above" : "below", s_now);
      } else if (isfinite(v_now) && isfinite(target)) {
        if (cond && !(target > v_now))
          return msc_error_set(
              err, p,
              "condense must raise the liquid volume: target %g m^3 is not above the volume before "
              "this stage, %g m^3",
              target, v_now);
        if (!cond && !(target < v_now))
          return msc_error_set(
              err, p,
              "evaporate must lower the liquid volume: target %g m^3 is not below the volume "
              "before this stage, %g m^3",
              target, v_now);
      }
      /* with a known pore volume the target is known even when the start was not */
      v_now = target;
      s_now = target_s;
      break;
    }
    case MSC_STAGE_REMOVE_WALLS:
      pathf(p, sizeof p, "/protocol/%d/walls", k);
      /* (dem) a packing brings six container walls (appended when it is generated) */
      if (s->n_walls == 0 && s->packing.count <= 0)
        return msc_error_set(err, p, "the scene has no walls to remove");
      if (st->n_walls == -1) break;
      if (st->n_walls <= 0 || !st->walls)
        return msc_error_set(err, p, "must list at least one wall or be \"all\"");
      for (int i = 0; i < st->n_walls; i++) {
        pathf(p, sizeof p, "/protocol/%d/walls/%d", k, i);
        if (st->walls[i] < 0 || st->walls[i] >= s->n_walls)
          return msc_error_set(err, p, "wall index %d out of range [0, %d)", st->walls[i], s->n_walls);
        for (int j = 0; j < i; j++)
          if (st->walls[j] == st->walls[i])
            return msc_error_set(err, p, "wall %d listed twice", st->walls[i]);
      }
      break;
    case MSC_STAGE_COMPACT:
      pathf(p, sizeof p, "/protocol/%d/stress", k);
      if (isnan(st->stress)) return msc_error_set(err, p, "is required for \"compact\" (Pa)");
      if (check_positive(p, st->stress, err)) return -1;
      if (s->n_walls == 0 && !s->packing.enabled)
        return msc_error_set(err, p, "\"compact\" pushes walls: the scene has no walls and no packing");
      break;
    case MSC_STAGE_WETTING_PATH:
    case MSC_STAGE_DRYING_PATH: {
      bool wet = st->kind == MSC_STAGE_WETTING_PATH;
      pathf(p, sizeof p, "/protocol/%d/saturations", k);
      if (st->n_saturations <= 0 || !st->saturations)
        return msc_error_set(err, p, "must list at least one degree of saturation");
      double prev = s_now;
      for (int i = 0; i < st->n_saturations; i++) {
        double sr = st->saturations[i];
        pathf(p, sizeof p, "/protocol/%d/saturations/%d", k, i);
        if (check_range(p, sr, 0.0, 1.0, err)) return -1;
        if (!isnan(prev) && (wet ? !(sr > prev) : !(sr < prev)))
          return msc_error_set(err, p, "a %s path must %s: %g follows %g", wet ? "wetting" : "drying",
                               wet ? "increase the saturation" : "decrease the saturation", sr, prev);
        prev = sr;
      }
      s_now = prev;
      v_now = prev * vs;
      break;
    }
    }
  }
  return 0;
}

static int validate_record_device(const msc_scene *s, msc_error *err) {
  const msc_record_spec *r = &s->record;
  if (r->every_steps <= 0)
    return msc_error_set(err, "/record/every_steps", "must be > 0 (got %ld)", r->every_steps);
  if (r->snapshot_mode == MSC_SNAPSHOT_EVERY && r->snapshot_every_steps <= 0)
    return msc_error_set(err, "/record/snapshots/every_steps", "must be > 0 (got %ld)",
                         r->snapshot_every_steps);
  if (r->snapshot_mode != MSC_SNAPSHOT_NONE && r->snapshot_fields == 0)
    return msc_error_set(err, "/record/snapshots/fields", "must name at least one field");
  if (r->snapshot_mode != MSC_SNAPSHOT_NONE && s->n_fluids == 0 &&
      (r->snapshot_fields & ~(unsigned)MSC_FIELD_SOLID))
    return msc_error_set(err, "/record/snapshots/fields", "a dry scene has no lattice fields to snapshot");
  if (s->device.kind != MSC_DEVICE_AUTO && s->device.kind != MSC_DEVICE_CPU &&
      s->device.kind != MSC_DEVICE_CUDA)
    return msc_error_set(err, "/device", "unknown device kind %d", (int)s->device.kind);
  if (s->device.index < -1)
    return msc_error_set(err, "/device", "device index must be >= 0 (got %d)", s->device.index);
  if (s->ranks < 1) return msc_error_set(err, "/ranks", "must be >= 1 (got %d)", s->ranks);
  return 0;
}

int msc_scene_validate(const msc_scene *scene, msc_error *err) {
  if (!scene) return msc_error_set(err, "", "no scene");
  msc_error_clear(err);
  if (validate_domain(scene, err)) return -1;
  if (validate_fluids(scene, err)) return -1;
  if (check_angle("/scene/contact_angle_deg", scene->contact_angle_deg, false, err)) return -1;
  if (check_material("/scene/materials/default", &scene->default_material, err)) return -1;
  if (validate_grains(scene, err)) return -1;
  if (validate_walls(scene, err)) return -1;
  if (validate_packing(scene, err)) return -1;
  if (validate_dem_box(scene, err)) return -1;
  if (scene->n_fluids == 0 && scene->n_grains == 0 && !scene->packing.enabled)
    return msc_error_set(err, "/scene",
                         "a dry scene (no fluids) needs grains or a packing: there is nothing to simulate");
  if (validate_saturation_region(scene, err)) return -1;
  if (validate_water(scene, err)) return -1;
  if (validate_numerics(scene, err)) return -1;
  if (validate_stages(scene, err)) return -1;
  if (validate_record_device(scene, err)) return -1;
  return 0;
}
