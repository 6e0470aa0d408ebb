/* Packing generator: random insertion in a loose box, compaction by six servo walls on a softened
 * frictionless copy of the material, relaxation with the real material (docs/dem.md, "Packing"). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem/dem_internal.h"

/* ---- PRNG: xoshiro256** seeded by splitmix64 (Blackman & Vigna) ---- */

static uint64_t splitmix64(uint64_t *x) {
  uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void msc_rng_seed(msc_rng *g, uint64_t seed) {
  uint64_t x = seed;
  for (int k = 0; k < 4; k++) g->s[k] = splitmix64(&x);
}

static inline uint64_t rotl(uint64_t x, int k) {
  return (x << k) | (x >> (64 - k));
}

uint64_t msc_rng_next(msc_rng *g) {
  uint64_t *s = g->s;
  uint64_t result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = rotl(s[3], 45);
  return result;
}

double msc_rng_uniform(msc_rng *g) {
  return (double)(msc_rng_next(g) >> 11) * 0x1.0p-53;
}

/* ---- random sequential insertion ---- */

typedef struct ins_grid {
  int nc[3];
  double lo[3], cell;
  int *head, *next; /* linked lists per cell */
} ins_grid;

static int ins_cell(const ins_grid *g, const double *x, int *c) {
  for (int a = 0; a < 3; a++) {
    c[a] = (int)floor((x[a] - g->lo[a]) / g->cell);
    if (c[a] < 0) c[a] = 0;
    if (c[a] >= g->nc[a]) c[a] = g->nc[a] - 1;
  }
  return (c[2] * g->nc[1] + c[1]) * g->nc[0] + c[0];
}

static int ins_overlaps(const ins_grid *g, const double *xs, const double *rs, const double *x, double r) {
  int c[3];
  ins_cell(g, x, c);
  for (int dz = -1; dz <= 1; dz++)
    for (int dy = -1; dy <= 1; dy++)
      for (int dx = -1; dx <= 1; dx++) {
        int q[3] = {c[0] + dx, c[1] + dy, c[2] + dz};
        if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= g->nc[0] || q[1] >= g->nc[1] || q[2] >= g->nc[2])
          continue;
        for (int j = g->head[(q[2] * g->nc[1] + q[1]) * g->nc[0] + q[0]]; j >= 0; j = g->next[j]) {
          double d0 = xs[3 * j] - x[0], d1 = xs[3 * j + 1] - x[1], d2 = xs[3 * j + 2] - x[2];
          double rr = rs[j] + r;
          if (d0 * d0 + d1 * d1 + d2 * d2 < rr * rr) return 1;
        }
      }
  return 0;
}

/* ---- helpers on the private DEM ---- */

static double wall_sigma(const msc_dem *d, int w) {
  return msc_dem_wall_normal_stress(d, w);
}

/* Quasi-static: kinetic energy small against the elastic energy and the net forces small against the contact
 * forces (the unbalanced-force ratio). */
static int is_relaxed(msc_dem *d, double ke_ratio, double force_ratio) {
  /* rattlers (no contact force at all) keep whatever velocity they had: freeze them, they carry no stress */
  for (int i = 0; i < d->n; i++) {
    const double *f = d->f + 3 * i;
    if (f[0] == 0.0 && f[1] == 0.0 && f[2] == 0.0)
      for (int a = 0; a < 3; a++) d->v[3 * i + a] = d->w[3 * i + a] = 0.0;
  }
  double ke = msc_dem_kinetic_energy(d), ee = msc_dem_elastic_energy(d);
  double fnet = 0.0, fc = 0.0;
  for (int k = 0; k < d->n_pairs; k++)
    if (d->pairs[k].in_contact) {
      const double *f = d->pairs[k].f;
      fc += 2.0 * sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    }
  for (int i = 0; i < d->n; i++) {
    const double *f = d->f + 3 * i;
    fnet += sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  }
  if (fc <= 0.0) return ke <= 0.0 || ee <= 0.0 ? ke < 1e-30 : 0;
  return ke <= ke_ratio * ee && fnet <= force_ratio * fc;
}

int msc_packing__generate_ex(msc_scene *scene, msc_packing_stats *stats, msc_error *err) {
  msc_packing *pk = &scene->packing;
  const char *P = "/scene/packing";
  if (pk->count < 1)
    return msc_error_set(err, "/scene/packing/count", "packing count must be >= 1 (got %d)", pk->count);
  if (!(pk->diameter_min > 0.0) || !(pk->diameter_max >= pk->diameter_min))
    return msc_error_set(err, "/scene/packing/diameter_min",
                         "packing needs 0 < diameter_min <= diameter_max (got %g, %g)", pk->diameter_min,
                         pk->diameter_max);
  int by_stress = isfinite(pk->confining_stress), by_porosity = isfinite(pk->target_porosity);
  if (by_stress == by_porosity)
    return msc_error_set(err, P, "packing needs exactly one of target_porosity and confining_stress");
  if (by_stress && !(pk->confining_stress > 0.0))
    return msc_error_set(err, "/scene/packing/confining_stress", "confining_stress must be > 0 Pa (got %g)",
                         pk->confining_stress);
  if (by_porosity && !(pk->target_porosity > 0.2 && pk->target_porosity < 0.75))
    return msc_error_set(err, "/scene/packing/target_porosity",
                         "target_porosity must be in (0.2, 0.75) for a random sphere packing (got %g)",
                         pk->target_porosity);
  if (scene->n_grains > 0)
    return msc_error_set(err, P,
                         "packing generates the grains: the scene must not list grains too (it has %d)",
                         scene->n_grains);
  int n = pk->count;
  const msc_material real = scene->default_material;
  { /* validate the material once, with a readable path */
    msc_dem_pair_params pp;
    if (msc_dem__pair_params(&real, &real, &pp, err)) {
      char msg[sizeof err->message];
      snprintf(msg, sizeof msg, "%s", err ? err->message : "");
      return msc_error_set(err, "/scene/materials/default", "packing material: %s", msg);
    }
  }

  /* radii, uniform diameters */
  double *rad = malloc((size_t)n * sizeof *rad), *pos = malloc((size_t)n * 3 * sizeof *pos);
  msc_grain *grains = calloc((size_t)n, sizeof *grains);
  if (!rad || !pos || !grains) {
    free(rad);
    free(pos);
    free(grains);
    return msc_error_set(err, P, "packing: out of memory (%d grains)", n);
  }
  msc_rng rng;
  msc_rng_seed(&rng, pk->seed);
  double vgrains = 0.0, rmax = 0.0, rmin = INFINITY;
  for (int i = 0; i < n; i++) {
    rad[i] = 0.5 * (pk->diameter_min + (pk->diameter_max - pk->diameter_min) * msc_rng_uniform(&rng));
    vgrains += 4.0 / 3.0 * M_PI * rad[i] * rad[i] * rad[i];
    rmax = fmax(rmax, rad[i]);
    rmin = fmin(rmin, rad[i]);
  }
  /* the loose box: the domain's aspect ratio, solid fraction 0.25 (0.8 x that after each failed insertion),
   * centred on the domain */
  double centre[3], side[3], lo[3];
  int inserted = 0;
  for (int attempt_box = 0; attempt_box < 8 && !inserted; attempt_box++) {
    double phi0 = 0.25 * pow(0.8, attempt_box);
    double scale = cbrt(vgrains / phi0 / (scene->size[0] * scene->size[1] * scene->size[2]));
    for (int a = 0; a < 3; a++) {
      centre[a] = scene->origin[a] + 0.5 * scene->size[a];
      side[a] = fmax(scene->size[a] * scale, 4.0 * rmax);
      lo[a] = centre[a] - 0.5 * side[a];
    }
    ins_grid g;
    g.cell = 2.0 * rmax;
    long ncell = 1;
    for (int a = 0; a < 3; a++) {
      g.lo[a] = lo[a];
      g.nc[a] = (int)fmax(1.0, floor(side[a] / g.cell));
      ncell *= g.nc[a];
    }
    g.head = malloc((size_t)ncell * sizeof *g.head);
    g.next = malloc((size_t)n * sizeof *g.next);
    if (!g.head || !g.next) {
      free(g.head);
      free(g.next);
      free(rad);
      free(pos);
      free(grains);
      return msc_error_set(err, P, "packing: out of memory (insertion grid)");
    }
    for (long c = 0; c < ncell; c++) g.head[c] = -1;
    inserted = 1;
    for (int i = 0; i < n && inserted; i++) {
      int placed = 0;
      for (int attempt = 0; attempt < 20000 && !placed; attempt++) {
        double x[3];
        for (int a = 0; a < 3; a++) x[a] = lo[a] + rad[i] + (side[a] - 2.0 * rad[i]) * msc_rng_uniform(&rng);
        if (ins_overlaps(&g, pos, rad, x, rad[i])) continue;
        memcpy(pos + 3 * i, x, sizeof x);
        int c[3], id = ins_cell(&g, x, c);
        g.next[i] = g.head[id];
        g.head[id] = i;
        placed = 1;
      }
      if (!placed) inserted = 0;
    }
    free(g.head);
    free(g.next);
  }
  if (!inserted) {
    free(rad);
    free(pos);
    free(grains);
    return msc_error_set(err, P, "packing: could not insert %d grains without overlap in a loose box", n);
  }

  /* the private DEM: soft, frictionless, strongly damped copy of the material */
  msc_material soft = real;
  double e_pack =
      by_stress ? fmin(real.young_modulus, 2.0e4 * pk->confining_stress) : fmin(real.young_modulus, 1.0e8);
  soft.young_modulus = e_pack;
  soft.friction = 0.0;
  soft.rolling_friction = 0.0;
  soft.restitution = 0.1;
  soft.contact_law = MSC_CONTACT_HERTZ_MINDLIN;
  for (int i = 0; i < n; i++) {
    memcpy(grains[i].center, pos + 3 * i, sizeof grains[i].center);
    grains[i].radius = rad[i];
    grains[i].material = soft;
    grains[i].contact_angle_deg = NAN;
  }
  msc_wall walls[6];
  memset(walls, 0, sizeof walls);
  for (int a = 0; a < 3; a++) {
    walls[2 * a].normal[a] = 1.0;
    walls[2 * a].offset = lo[a];
    walls[2 * a + 1].normal[a] = -1.0;
    walls[2 * a + 1].offset = -(lo[a] + side[a]);
    for (int s = 0; s < 2; s++) {
      walls[2 * a + s].material = soft;
      walls[2 * a + s].servo_stress = NAN;
      walls[2 * a + s].contact_angle_deg = NAN;
    }
  }
  msc_scene ps;
  memset(&ps, 0, sizeof ps);
  for (int a = 0; a < 3; a++) {
    ps.size[a] = side[a];
    ps.origin[a] = lo[a];
    ps.boundary[a] = MSC_BOUNDARY_WALL; /* not periodic; the six walls are explicit */
  }
  ps.grains = grains;
  ps.n_grains = n;
  ps.walls = walls;
  ps.n_walls = 6;
  ps.default_material = soft;
  msc_dem *d = NULL;
  int rc = msc_dem__create_ex(&ps, MSC_DEM_NO_DOMAIN_WALLS, &d, err);
  free(pos);
  if (rc) {
    free(rad);
    free(grains);
    return -1;
  }
  d->local_damping = 0.3;
  double dt = MSC_DEM_SAFETY * msc_dem_critical_step(d), dt_a = dt;
  double vcap = 2.0e-3 * rmin / dt;
  /* a porosity is approached with a small servo stress, raised when the sample jams looser than the target */
  double sigma = by_stress ? pk->confining_stress : 1.0e-5 * e_pack;
  for (int w = 0; w < 6; w++) msc_dem_set_wall_servo(d, w, sigma, vcap, NULL);

  /* phase A: compaction */
  const long max_steps = 3000000L;
  long step = 0;
  int done = 0;
  double porosity = 1.0;
  while (!done) {
    if (step >= max_steps) {
      double s0 = wall_sigma(d, 0);
      msc_dem_destroy(d);
      free(rad);
      free(grains);
      return msc_error_set(
          err, P, "packing: compaction did not converge in %ld steps (porosity %.4f, wall stress %.4g Pa)",
          max_steps, porosity, s0);
    }
    if (msc_dem_step(d, dt, NULL, NULL, err)) {
      msc_dem_destroy(d);
      free(rad);
      free(grains);
      return -1;
    }
    step++;
    double blo[3], bhi[3];
    porosity = 1.0 - vgrains / msc_dem_sample_box(d, blo, bhi);
    if (by_porosity) {
      if (porosity <= pk->target_porosity) {
        double zero[3] = {0, 0, 0};
        for (int w = 0; w < 6; w++) msc_dem_set_wall_velocity(d, w, zero, NULL);
        done = 1;
        break;
      }
    }
    if (step % 200 == 0) {
      int stress_ok = 1;
      for (int w = 0; w < 6; w++)
        if (fabs(wall_sigma(d, w) - sigma) > 0.01 * sigma) stress_ok = 0;
      if (stress_ok && is_relaxed(d, 1e-4, 1e-2)) {
        if (by_stress) {
          done = 1;
        } else {
          sigma *= 2.0;
          if (sigma > 1.0e-3 * e_pack) {
            msc_dem_destroy(d);
            free(rad);
            free(grains);
            return msc_error_set(
                err, "/scene/packing/target_porosity",
                "packing: target porosity %.4f not reached: the frictionless packing of %d grains "
                "jams at porosity %.4f in this box (wall stress 1e-3 E)",
                pk->target_porosity, n, porosity);
          }
          for (int w = 0; w < 6; w++) msc_dem_set_wall_servo(d, w, sigma, vcap, NULL);
        }
      }
    }
  }
  long steps_a = step;

  /* phase B: the real stiffness, relaxed (servo kept on the confining stress, walls fixed for a porosity) */
  msc_material *gm = malloc((size_t)n * sizeof *gm);
  msc_material wm[6];
  if (!gm) {
    msc_dem_destroy(d);
    free(rad);
    free(grains);
    return msc_error_set(err, P, "packing: out of memory");
  }
  /* real stiffness, still frictionless: the written packing is then in equilibrium with
   * normal forces alone, so a DEM created from the scene (which has no tangential history) starts at rest */
  msc_material relax = real;
  relax.friction = 0.0;
  relax.rolling_friction = 0.0;
  relax.restitution = 0.1; /* damping does not change a static state: damp hard */
  for (int i = 0; i < n; i++) gm[i] = relax;
  for (int w = 0; w < 6; w++) wm[w] = relax;
  rc = msc_dem__set_materials(d, gm, wm, err);
  free(gm);
  if (rc) {
    msc_dem_destroy(d);
    free(rad);
    free(grains);
    return -1;
  }
  memset(d->v, 0, (size_t)n * 3 * sizeof *d->v);
  memset(d->w, 0, (size_t)n * 3 * sizeof *d->w);
  msc_dem__refresh_forces(d);
  dt = MSC_DEM_SAFETY * msc_dem_critical_step(d);
  if (by_stress)
    for (int w = 0; w < 6; w++) msc_dem_set_wall_servo(d, w, pk->confining_stress, 2.0e-4 * rmin / dt, NULL);
  long k = 1;
  for (;; k++) {
    if (k > 400000L) {
      msc_dem_destroy(d);
      free(rad);
      free(grains);
      return msc_error_set(err, P,
                           "packing: relaxation with the real material did not converge in 400000 steps");
    }
    if (msc_dem_step(d, dt, NULL, NULL, err)) {
      msc_dem_destroy(d);
      free(rad);
      free(grains);
      return -1;
    }
    if (k % 200 == 0) {
      int stress_ok = 1;
      if (by_stress)
        for (int w = 0; w < 6; w++)
          if (fabs(wall_sigma(d, w) - pk->confining_stress) > 0.02 * pk->confining_stress) stress_ok = 0;
      if (stress_ok && is_relaxed(d, 1e-4, 1e-3)) break;
    }
  }
  if (stats) {
    stats->steps_compaction = steps_a;
    stats->steps_relaxation = k;
    stats->e_pack = e_pack;
    stats->dt_compaction = dt_a;
    stats->dt_relaxation = dt;
  }

  /* write back: centre the box in the domain, check it fits */
  double blo[3], bhi[3], shift[3];
  msc_dem_sample_box(d, blo, bhi);
  for (int a = 0; a < 3; a++) {
    shift[a] = centre[a] - 0.5 * (blo[a] + bhi[a]);
    if (bhi[a] - blo[a] > scene->size[a] * (1.0 + 1e-12)) {
      char msg[200];
      snprintf(msg, sizeof msg,
               "packing: the compacted sample is %.4g m along axis %d, the domain only %.4g m",
               bhi[a] - blo[a], a, scene->size[a]);
      msc_dem_destroy(d);
      free(rad);
      free(grains);
      return msc_error_set(err, "/scene/domain/size", "%s: enlarge the domain", msg);
    }
  }
  msc_wall *nw = realloc(scene->walls, (size_t)(scene->n_walls + 6) * sizeof *nw);
  if (!nw) {
    msc_dem_destroy(d);
    free(rad);
    free(grains);
    return msc_error_set(err, P, "packing: out of memory (walls)");
  }
  scene->walls = nw;
  for (int w = 0; w < 6; w++) {
    msc_wall *sw = &scene->walls[scene->n_walls + w];
    memset(sw, 0, sizeof *sw);
    double off = d->walls[w].offset;
    for (int a = 0; a < 3; a++) {
      sw->normal[a] = d->walls[w].normal[a];
      off += sw->normal[a] * shift[a];
    }
    sw->offset = off;
    sw->servo = false;
    sw->servo_stress = NAN;
    sw->material = real;
    sw->contact_angle_deg = NAN;
    pk->container_walls[w] = scene->n_walls + w;
  }
  scene->n_walls += 6;
  pk->generated = true; /* validation then accepts grains + packing (the grains are this output) */
  for (int i = 0; i < n; i++) {
    msc_grain *gr = &grains[i];
    for (int a = 0; a < 3; a++) {
      gr->center[a] = d->x[3 * i + a] + shift[a];
      gr->velocity[a] = 0.0;
      gr->angular_velocity[a] = 0.0;
    }
    gr->radius = d->r[i];
    gr->fixed = false;
    gr->material = real;
    gr->contact_angle_deg = NAN;
  }
  free(scene->grains);
  scene->grains = grains;
  scene->n_grains = n;
  msc_dem_destroy(d);
  free(rad);
  return 0;
}

int msc_packing_generate(msc_scene *scene, msc_error *err) {
  return msc_packing__generate_ex(scene, NULL, err);
}
