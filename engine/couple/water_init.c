/* Initial phase field from the scene's water (see water_init.h). A bridge starts as the liquid within r_b of
 * the segment between the two centres, outside the solids: a collar around the neck whose volume is set
 * exactly by r_b, which the phase field relaxes to the meniscus in a few thousand steps. */
#include "couple/water_init.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct wi_geom {
  int n[3];
  bool periodic[3];
  double width; /* W, cells */
  /* solids in lattice units */
  int n_grains;
  double (*center)[3];
  double *radius;
  double origin[3], dx;
} wi_geom;

static double wi_phi_of_distance(double d, double w) {
  return 0.5 * (1.0 - tanh(2.0 * d / w));
}

static size_t wi_index(const wi_geom *g, int x, int y, int z) {
  return ((size_t)z * g->n[1] + y) * g->n[0] + x;
}

/* Minimum-image difference b - a along axis a_ (cells). */
static double wi_delta(const wi_geom *g, int axis, double a, double b) {
  double d = b - a;
  if (g->periodic[axis]) {
    double L = g->n[axis];
    d -= L * floor(d / L + 0.5);
  }
  return d;
}

bool msc_wall_in_lattice(const msc_scene *scene, int w) {
  if (!scene->packing.enabled || !scene->packing.generated) return true;
  for (int k = 0; k < 6; k++)
    if (scene->packing.container_walls[k] == w) return false;
  return true;
}

static uint8_t *wi_solid_map(const wi_geom *g, const msc_scene *scene, msc_error *err) {
  size_t n = (size_t)g->n[0] * g->n[1] * g->n[2];
  uint8_t *solid = calloc(n, 1);
  if (!solid) {
    msc_error_set(err, "", "out of memory for the initial-water solid map (%zu cells)", n);
    return NULL;
  }
  for (int k = 0; k < g->n_grains; k++) {
    const double *c = g->center[k];
    double r = g->radius[k];
    int lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
      lo[a] = (int)floor(c[a] - r - 0.5);
      hi[a] = (int)ceil(c[a] + r - 0.5);
      if (!g->periodic[a]) {
        if (lo[a] < 0) lo[a] = 0;
        if (hi[a] > g->n[a] - 1) hi[a] = g->n[a] - 1;
      } else if (hi[a] - lo[a] >= g->n[a]) {
        lo[a] = 0;
        hi[a] = g->n[a] - 1;
      }
    }
    for (int z = lo[2]; z <= hi[2]; z++)
      for (int y = lo[1]; y <= hi[1]; y++)
        for (int x = lo[0]; x <= hi[0]; x++) {
          double dx = wi_delta(g, 0, c[0], x + 0.5), dy = wi_delta(g, 1, c[1], y + 0.5),
                 dz = wi_delta(g, 2, c[2], z + 0.5);
          if (dx * dx + dy * dy + dz * dz >= r * r) continue;
          int xi = ((x % g->n[0]) + g->n[0]) % g->n[0], yi = ((y % g->n[1]) + g->n[1]) % g->n[1],
              zi = ((z % g->n[2]) + g->n[2]) % g->n[2];
          solid[wi_index(g, xi, yi, zi)] = 1;
        }
  }
  if (scene->n_walls > 0) {
    for (int z = 0; z < g->n[2]; z++)
      for (int y = 0; y < g->n[1]; y++)
        for (int x = 0; x < g->n[0]; x++) {
          double p[3] = {g->origin[0] + (x + 0.5) * g->dx, g->origin[1] + (y + 0.5) * g->dx,
                         g->origin[2] + (z + 0.5) * g->dx};
          for (int w = 0; w < scene->n_walls; w++) {
            const msc_wall *wl = &scene->walls[w];
            double s = wl->normal[0] * p[0] + wl->normal[1] * p[1] + wl->normal[2] * p[2] - wl->offset;
            if (s < 0.0 && msc_wall_in_lattice(scene, w)) {
              solid[wi_index(g, x, y, z)] = 1;
              break;
            }
          }
        }
  }
  return solid;
}

/* Distance from point p to the segment a-b (all in the minimum-image frame of a). */
static double wi_segment_distance(const double p[3], const double a[3], const double ab[3], double ab2) {
  double ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double t = ab2 > 0.0 ? (ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / ab2 : 0.0;
  if (t < 0.0) t = 0.0;
  if (t > 1.0) t = 1.0;
  double d[3] = {ap[0] - t * ab[0], ap[1] - t * ab[1], ap[2] - t * ab[2]};
  return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

typedef struct wi_box {
  int lo[3], hi[3];
} wi_box;

/* Cells whose centres may lie within reach of the shape (clipped on wall axes, whole axis when the box
 * exceeds a periodic length). */
static wi_box wi_bounds(const wi_geom *g, const double lo_pt[3], const double hi_pt[3], double reach) {
  wi_box b;
  for (int a = 0; a < 3; a++) {
    b.lo[a] = (int)floor(lo_pt[a] - reach - 0.5);
    b.hi[a] = (int)ceil(hi_pt[a] + reach - 0.5);
    if (!g->periodic[a]) {
      if (b.lo[a] < 0) b.lo[a] = 0;
      if (b.hi[a] > g->n[a] - 1) b.hi[a] = g->n[a] - 1;
    } else if (b.hi[a] - b.lo[a] >= g->n[a]) {
      b.lo[a] = 0;
      b.hi[a] = g->n[a] - 1;
    }
  }
  return b;
}

typedef enum { WI_SEGMENT, WI_SPHERE } wi_kind;

typedef struct wi_shape {
  wi_kind kind;
  double a[3], ab[3], ab2; /* segment from a to a + ab (sphere: centre a) */
  double radius;
} wi_shape;

/* Liquid (cells) that the shape of the given radius adds to phi; with write, stores max(phi, shape). */
static double wi_apply(const wi_geom *g, const uint8_t *solid, double *phi, const wi_shape *s, double radius,
                       bool write) {
  double lo_pt[3], hi_pt[3];
  for (int a = 0; a < 3; a++) {
    double e = s->kind == WI_SEGMENT ? s->a[a] + s->ab[a] : s->a[a];
    lo_pt[a] = fmin(s->a[a], e);
    hi_pt[a] = fmax(s->a[a], e);
  }
  double reach = radius + 3.0 * g->width;
  wi_box b = wi_bounds(g, lo_pt, hi_pt, reach);
  double added = 0.0;
  for (int z = b.lo[2]; z <= b.hi[2]; z++)
    for (int y = b.lo[1]; y <= b.hi[1]; y++)
      for (int x = b.lo[0]; x <= b.hi[0]; x++) {
        int xi = ((x % g->n[0]) + g->n[0]) % g->n[0], yi = ((y % g->n[1]) + g->n[1]) % g->n[1],
            zi = ((z % g->n[2]) + g->n[2]) % g->n[2];
        size_t i = wi_index(g, xi, yi, zi);
        if (solid[i]) continue;
        /* the point as the minimum image seen from the middle of the shape: seen from one end of a bridge
         * (the centre of grain a), the cells beyond the other end that lie more than half a periodic length
         * from a took the distance to a's image, a jump in phi next to grain b that blew up at step 1-2
         * (docs/stability.md, Owed 2: a doublet bridge of V/R^3 = 1.5 in a 32-cell-long box) */
        double m[3], p[3];
        for (int k = 0; k < 3; k++) {
          m[k] = s->kind == WI_SEGMENT ? s->a[k] + 0.5 * s->ab[k] : s->a[k];
          p[k] = m[k] + wi_delta(g, k, m[k], (k == 0 ? x : k == 1 ? y : z) + 0.5);
        }
        double d;
        if (s->kind == WI_SEGMENT) {
          d = wi_segment_distance(p, s->a, s->ab, s->ab2) - radius;
        } else {
          double q[3] = {p[0] - s->a[0], p[1] - s->a[1], p[2] - s->a[2]};
          d = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]) - radius;
        }
        if (d > 3.0 * g->width) continue;
        double v = wi_phi_of_distance(d, g->width);
        if (v > phi[i]) {
          added += v - phi[i];
          if (write) phi[i] = v;
        }
      }
  return added;
}

int msc_water_init_phi(const msc_scene *scene, const msc_lattice_params *lat, double *phi, msc_error *err) {
  if (!scene || !lat || !phi) return msc_error_set(err, "", "msc_water_init_phi: NULL argument");
  wi_geom g;
  memset(&g, 0, sizeof g);
  for (int a = 0; a < 3; a++) {
    g.n[a] = lat->n[a];
    g.periodic[a] = lat->boundary[a] == MSC_BOUNDARY_PERIODIC;
    g.origin[a] = lat->origin[a];
  }
  g.dx = lat->dx_si;
  g.width = lat->width_lat > 0.0 ? lat->width_lat : 4.0;
  if (!(g.dx > 0.0) || g.n[0] < 1 || g.n[1] < 1 || g.n[2] < 1)
    return msc_error_set(err, "/numerics", "msc_water_init_phi: bad lattice (%d x %d x %d cells, dx %g m)",
                         g.n[0], g.n[1], g.n[2], g.dx);
  const size_t n = (size_t)g.n[0] * g.n[1] * g.n[2];
  g.n_grains = scene->n_grains;
  if (g.n_grains > 0) {
    g.center = malloc((size_t)g.n_grains * sizeof *g.center);
    g.radius = malloc((size_t)g.n_grains * sizeof *g.radius);
    if (!g.center || !g.radius) {
      free(g.center);
      free(g.radius);
      return msc_error_set(err, "", "out of memory for %d grains", g.n_grains);
    }
    for (int k = 0; k < g.n_grains; k++) {
      for (int a = 0; a < 3; a++) g.center[k][a] = (scene->grains[k].center[a] - g.origin[a]) / g.dx;
      g.radius[k] = scene->grains[k].radius / g.dx;
    }
  }
  int rc = 0;
  uint8_t *solid = wi_solid_map(&g, scene, err);
  if (!solid) {
    rc = -1;
    goto done;
  }
  for (size_t i = 0; i < n; i++) phi[i] = (scene->saturated && !solid[i]) ? 1.0 : 0.0;
  if (scene->saturated) goto done;

  const double cell_volume = g.dx * g.dx * g.dx;
  for (int bi = 0; bi < scene->n_bridges; bi++) {
    const msc_bridge *br = &scene->bridges[bi];
    char path[64];
    snprintf(path, sizeof path, "/scene/water/bridges/%d", bi);
    int ga = br->grains[0], gb = br->grains[1];
    if (ga < 0 || gb < 0 || ga >= g.n_grains || gb >= g.n_grains || ga == gb) {
      rc = msc_error_set(err, path, "bridge grains [%d, %d] must be two distinct grains of %d", ga, gb,
                         g.n_grains);
      goto done;
    }
    double target = br->volume / cell_volume;
    if (!(target > 0.0)) {
      rc = msc_error_set(err, path, "bridge volume %g m^3 must be > 0", br->volume);
      goto done;
    }
    wi_shape s;
    s.kind = WI_SEGMENT;
    for (int a = 0; a < 3; a++) {
      s.a[a] = g.center[ga][a];
      s.ab[a] = wi_delta(&g, a, g.center[ga][a], g.center[gb][a]);
    }
    s.ab2 = s.ab[0] * s.ab[0] + s.ab[1] * s.ab[1] + s.ab[2] * s.ab[2];
    double lo = 0.0, hi = fmax(g.radius[ga], g.radius[gb]);
    double max_len = fmax(g.n[0], fmax(g.n[1], g.n[2]));
    while (wi_apply(&g, solid, phi, &s, hi, false) < target) {
      hi *= 1.5;
      if (hi > max_len) {
        rc = msc_error_set(err, path,
                           "bridge volume %g m^3 does not fit in the pore space around grains %d and %d",
                           br->volume, ga, gb);
        goto done;
      }
    }
    for (int it = 0; it < 60 && hi - lo > 1e-9; it++) {
      double mid = 0.5 * (lo + hi);
      if (wi_apply(&g, solid, phi, &s, mid, false) < target)
        lo = mid;
      else
        hi = mid;
    }
    /* the added volume is continuous in r_b (smooth profile), so the bracket end is within 1e-9 cells of the
     * target radius */
    wi_apply(&g, solid, phi, &s, 0.5 * (lo + hi), true);
  }
  for (int di = 0; di < scene->n_droplets; di++) {
    const msc_droplet *dr = &scene->droplets[di];
    if (!(dr->radius > 0.0)) {
      char path[64];
      snprintf(path, sizeof path, "/scene/water/droplets/%d/radius", di);
      rc = msc_error_set(err, path, "droplet radius %g m must be > 0", dr->radius);
      goto done;
    }
    wi_shape s;
    memset(&s, 0, sizeof s);
    s.kind = WI_SPHERE;
    for (int a = 0; a < 3; a++) s.a[a] = (dr->center[a] - g.origin[a]) / g.dx;
    wi_apply(&g, solid, phi, &s, dr->radius / g.dx, true);
  }
done:
  free(solid);
  free(g.center);
  free(g.radius);
  return rc;
}

double msc_water_volume_si(const msc_scene *scene, const msc_lattice_params *lat, const double *phi) {
  wi_geom g;
  memset(&g, 0, sizeof g);
  for (int a = 0; a < 3; a++) {
    g.n[a] = lat->n[a];
    g.periodic[a] = lat->boundary[a] == MSC_BOUNDARY_PERIODIC;
    g.origin[a] = lat->origin[a];
  }
  g.dx = lat->dx_si;
  g.n_grains = scene->n_grains;
  if (g.n_grains > 0) {
    g.center = malloc((size_t)g.n_grains * sizeof *g.center);
    g.radius = malloc((size_t)g.n_grains * sizeof *g.radius);
    if (!g.center || !g.radius) {
      free(g.center);
      free(g.radius);
      return NAN;
    }
    for (int k = 0; k < g.n_grains; k++) {
      for (int a = 0; a < 3; a++) g.center[k][a] = (scene->grains[k].center[a] - g.origin[a]) / g.dx;
      g.radius[k] = scene->grains[k].radius / g.dx;
    }
  }
  uint8_t *solid = wi_solid_map(&g, scene, NULL);
  double v = NAN;
  if (solid) {
    size_t n = (size_t)g.n[0] * g.n[1] * g.n[2];
    v = 0.0;
    for (size_t i = 0; i < n; i++)
      if (!solid[i]) v += phi[i];
    v *= g.dx * g.dx * g.dx;
  }
  free(solid);
  free(g.center);
  free(g.radius);
  return v;
}
