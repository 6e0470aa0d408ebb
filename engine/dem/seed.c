/* Liquid bridges seeded at contacts and near contacts (docs/dem.md, "Seeding"). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dem/dem_internal.h"

static int cmp_bridge(const void *a, const void *b) {
  const msc_bridge *x = a, *y = b;
  if (x->grains[0] != y->grains[0]) return x->grains[0] < y->grains[0] ? -1 : 1;
  if (x->grains[1] != y->grains[1]) return x->grains[1] < y->grains[1] ? -1 : 1;
  return 0;
}

int msc_dem_seed_at_contacts(const msc_scene *scene, msc_bridge **bridges, int *n_bridges, msc_error *err) {
  const msc_seed_at_contacts *sc = &scene->seed_at_contacts;
  const char *P = "/scene/water/seed_at_contacts";
  *bridges = NULL;
  *n_bridges = 0;
  if (!sc->enabled) return 0;
  if (!(sc->cutoff >= 0.0) || !isfinite(sc->cutoff))
    return msc_error_set(err, "/scene/water/seed_at_contacts/cutoff", "cutoff must be >= 0 m (got %g)",
                         sc->cutoff);
  int by_volume = isfinite(sc->volume_each), by_sat = isfinite(sc->target_saturation);
  if (!by_volume && !by_sat)
    return msc_error_set(err, P, "seed_at_contacts needs volume_each or target_saturation");
  if (by_volume && !(sc->volume_each > 0.0))
    return msc_error_set(err, "/scene/water/seed_at_contacts/volume_each",
                         "volume_each must be > 0 m^3 (got %g)", sc->volume_each);
  if (by_sat && !(sc->target_saturation > 0.0 && sc->target_saturation <= 1.0))
    return msc_error_set(err, "/scene/water/seed_at_contacts/target_saturation",
                         "target_saturation must be in (0, 1] (got %g)", sc->target_saturation);
  int n = scene->n_grains;
  if (n < 2) return 0;
  double rmax = 0.0, vgrains = 0.0;
  for (int i = 0; i < n; i++) {
    rmax = fmax(rmax, scene->grains[i].radius);
    double r = scene->grains[i].radius;
    vgrains += 4.0 / 3.0 * M_PI * r * r * r;
  }
  int periodic[3], nc[3];
  double cellw[3], L[3], O[3];
  double want = 2.0 * rmax + sc->cutoff;
  long ncell = 1;
  for (int a = 0; a < 3; a++) {
    periodic[a] = scene->boundary[a] == MSC_BOUNDARY_PERIODIC;
    L[a] = scene->size[a];
    O[a] = scene->origin[a];
    nc[a] = (int)floor(L[a] / want);
    if (nc[a] < 1) nc[a] = 1;
    if (nc[a] > 1024) nc[a] = 1024;
    cellw[a] = L[a] / nc[a];
    ncell *= nc[a];
  }
  int *head = malloc((size_t)ncell * sizeof *head), *next = malloc((size_t)n * sizeof *next);
  double *x = malloc((size_t)n * 3 * sizeof *x);
  int cap = 4 * n + 16, count = 0;
  msc_bridge *out = malloc((size_t)cap * sizeof *out);
  if (!head || !next || !x || !out) {
    free(head);
    free(next);
    free(x);
    free(out);
    return msc_error_set(err, P, "seeding: out of memory (%d grains)", n);
  }
  for (long c = 0; c < ncell; c++) head[c] = -1;
  for (int i = 0; i < n; i++) {
    int c[3];
    for (int a = 0; a < 3; a++) {
      double u = scene->grains[i].center[a];
      if (periodic[a]) {
        u = fmod(u - O[a], L[a]);
        if (u < 0.0) u += L[a];
        u += O[a];
      }
      x[3 * i + a] = u;
      c[a] = (int)floor((u - O[a]) / cellw[a]);
      if (c[a] < 0) c[a] = 0;
      if (c[a] >= nc[a]) c[a] = nc[a] - 1;
    }
    int id = (c[2] * nc[1] + c[1]) * nc[0] + c[0];
    next[i] = head[id];
    head[id] = i;
  }
  for (int i = 0; i < n; i++) {
    int c[3];
    for (int a = 0; a < 3; a++) {
      c[a] = (int)floor((x[3 * i + a] - O[a]) / cellw[a]);
      if (c[a] < 0) c[a] = 0;
      if (c[a] >= nc[a]) c[a] = nc[a] - 1;
    }
    int seen[27], ns = 0;
    for (int dz = -1; dz <= 1; dz++)
      for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
          int q[3] = {c[0] + dx, c[1] + dy, c[2] + dz}, ok = 1;
          for (int a = 0; a < 3; a++)
            if (q[a] < 0 || q[a] >= nc[a]) {
              if (!periodic[a]) ok = 0;
              q[a] = (q[a] + nc[a]) % nc[a];
            }
          if (!ok) continue;
          int id = (q[2] * nc[1] + q[1]) * nc[0] + q[0], dup = 0;
          for (int k = 0; k < ns; k++) dup |= seen[k] == id;
          if (dup) continue;
          seen[ns++] = id;
          for (int j = head[id]; j >= 0; j = next[j]) {
            if (j <= i) continue;
            double dd[3], r2 = 0.0;
            for (int a = 0; a < 3; a++) {
              dd[a] = x[3 * j + a] - x[3 * i + a];
              if (periodic[a]) dd[a] -= L[a] * nearbyint(dd[a] / L[a]);
              r2 += dd[a] * dd[a];
            }
            double gap = sqrt(r2) - scene->grains[i].radius - scene->grains[j].radius;
            if (gap >= sc->cutoff) continue;
            if (count == cap) {
              cap *= 2;
              msc_bridge *nb = realloc(out, (size_t)cap * sizeof *nb);
              if (!nb) {
                free(head);
                free(next);
                free(x);
                free(out);
                return msc_error_set(err, P, "seeding: out of memory (%d bridges)", count);
              }
              out = nb;
            }
            out[count].grains[0] = i;
            out[count].grains[1] = j;
            out[count].volume = 0.0;
            count++;
          }
        }
  }
  free(head);
  free(next);
  free(x);
  qsort(out, (size_t)count, sizeof *out, cmp_bridge);
  if (by_sat) {
    /* S_r is over the sample region's pores (docs/observables.md): the packing's box, not the domain's */
    double vvoid = msc_scene_sample_pore_volume(scene), lo[3], hi[3];
    if (!(vvoid > 0.0)) {
      msc_region_rule rule;
      const bool known = msc_scene_saturation_box(scene, &rule, lo, hi);
      free(out);
      return msc_error_set(err, "/scene/water/seed_at_contacts/target_saturation",
                           known ? "seeding: no void volume in the saturation region (%s, %g m^3 of pores; "
                                   "grains %g m^3 in all)"
                                 : "seeding: the saturation region (%s) is not known yet (%g m^3; grains "
                                   "%g m^3)",
                           msc_region_rule_name(rule), vvoid, vgrains);
    }
    double wsum = 0.0;
    for (int k = 0; k < count; k++) {
      double ri = scene->grains[out[k].grains[0]].radius, rj = scene->grains[out[k].grains[1]].radius;
      double rh = 2.0 * ri * rj / (ri + rj);
      out[k].volume = rh * rh * rh;
      wsum += out[k].volume;
    }
    double total = sc->target_saturation * vvoid;
    for (int k = 0; k < count; k++) out[k].volume *= total / wsum;
  } else {
    for (int k = 0; k < count; k++) out[k].volume = sc->volume_each;
  }
  if (count == 0) {
    free(out);
    out = NULL;
  }
  *bridges = out;
  *n_bridges = count;
  return 0;
}
