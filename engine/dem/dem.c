/* DEM core: creation from a scene, cell list + Verlet list, contact forces, velocity Verlet, walls and servo,
 * stresses, energies and the state blob. */
#include <limits.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dem/dem_internal.h"

static inline double dot3(const double *a, const double *b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static inline void cross3(const double *a, const double *b, double *c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

static int mat_equal(const msc_material *a, const msc_material *b) {
#define SAME(f) ((a->f == b->f) || (isnan((double)a->f) && isnan((double)b->f)))
  return SAME(young_modulus) && SAME(poisson_ratio) && SAME(friction) && SAME(density) && SAME(restitution) &&
         SAME(rolling_friction) && a->contact_law == b->contact_law && SAME(stiffness_normal);
#undef SAME
}

/* Index of m in the table, appending it when new; -1 on allocation failure. */
static int mat_index(msc_material **tab, int *n, int *cap, const msc_material *m) {
  for (int k = 0; k < *n; k++)
    if (mat_equal(&(*tab)[k], m)) return k;
  if (*n == *cap) {
    int nc = *cap ? 2 * *cap : 4;
    msc_material *t = realloc(*tab, (size_t)nc * sizeof *t);
    if (!t) return -1;
    *tab = t;
    *cap = nc;
  }
  (*tab)[*n] = *m;
  return (*n)++;
}

void msc_dem_destroy(msc_dem *d) {
  if (!d) return;
  free(d->x);
  free(d->v);
  free(d->w);
  free(d->f);
  free(d->t);
  free(d->r);
  free(d->m);
  free(d->inertia);
  free(d->fixed);
  free(d->mat);
  free(d->mats);
  free(d->pp);
  free(d->walls);
  free(d->wc);
  free(d->cell_start);
  free(d->cell_items);
  free(d->cell_of);
  free(d->pairs);
  free(d->pairs_old);
  free(d->pair_start);
  free(d->pair_start_old);
  free(d->pair_count);
  free(d->owner);
  free(d->mine);
  free(d->sync_send);
  free(d->sync_recv);
  free(d->sync_counts);
  free(d->sync_displs);
  free(d->x_prev);
  free(d);
}

static int build_pair_table(msc_dem *d, msc_error *err) {
  free(d->pp);
  d->pp = malloc((size_t)d->n_mat * (size_t)d->n_mat * sizeof *d->pp);
  if (!d->pp) return msc_error_set(err, "", "DEM: out of memory (material pairs)");
  for (int a = 0; a < d->n_mat; a++)
    for (int b = a; b < d->n_mat; b++) {
      if (msc_dem__pair_params(&d->mats[a], &d->mats[b], &d->pp[a * d->n_mat + b], err)) return -1;
      d->pp[b * d->n_mat + a] = d->pp[a * d->n_mat + b];
    }
  return 0;
}

/* ---- cell list and Verlet list ---- */

static void setup_cells(msc_dem *d) {
  double want = 2.0 * d->r_max + d->skin;
  for (;;) {
    long total = 1;
    for (int a = 0; a < 3; a++) {
      int k = (int)floor(d->size[a] / want);
      if (k < 1) k = 1;
      if (k > 1000000) k = 1000000;
      d->nc[a] = k;
      d->cell[a] = d->size[a] / k;
      total *= k;
    }
    if (total <= 8L * d->n + 1000L) {
      d->n_cells = (int)total;
      return;
    }
    want *= 1.5;
  }
}

static inline int cell_coord(const msc_dem *d, int a, double x) {
  int c = (int)floor((x - d->origin[a]) / d->cell[a]);
  if (d->periodic[a]) {
    c %= d->nc[a];
    if (c < 0) c += d->nc[a];
  } else {
    if (c < 0) c = 0;
    if (c >= d->nc[a]) c = d->nc[a] - 1;
  }
  return c;
}

static void bin_grains(msc_dem *d) {
  memset(d->cell_start, 0, (size_t)(d->n_cells + 1) * sizeof *d->cell_start);
  for (int i = 0; i < d->n; i++) {
    int c = (cell_coord(d, 2, d->x[3 * i + 2]) * d->nc[1] + cell_coord(d, 1, d->x[3 * i + 1])) * d->nc[0] +
            cell_coord(d, 0, d->x[3 * i]);
    d->cell_of[i] = c;
    d->cell_start[c + 1]++;
  }
  for (int c = 0; c < d->n_cells; c++) d->cell_start[c + 1] += d->cell_start[c];
  /* counting sort by cell, grains ascending inside a cell; pair_count is scratch here */
  int *fill = d->pair_count; /* max(n, n_cells) + 1 entries */
  memcpy(fill, d->cell_start, (size_t)d->n_cells * sizeof *fill);
  for (int i = 0; i < d->n; i++) d->cell_items[fill[d->cell_of[i]]++] = i;
}

/* The distinct neighbour cells (<= 27) of cell (cx, cy, cz), ascending. */
static int neighbour_cells(const msc_dem *d, int cx, int cy, int cz, int *out) {
  int n = 0;
  for (int dz = -1; dz <= 1; dz++)
    for (int dy = -1; dy <= 1; dy++)
      for (int dx = -1; dx <= 1; dx++) {
        int c[3] = {cx + dx, cy + dy, cz + dz}, ok = 1;
        for (int a = 0; a < 3; a++) {
          if (c[a] < 0 || c[a] >= d->nc[a]) {
            if (!d->periodic[a]) {
              ok = 0;
              break;
            }
            c[a] = (c[a] + d->nc[a]) % d->nc[a];
          }
        }
        if (!ok) continue;
        int id = (c[2] * d->nc[1] + c[1]) * d->nc[0] + c[0], dup = 0;
        for (int k = 0; k < n; k++)
          if (out[k] == id) dup = 1;
        if (!dup) out[n++] = id;
      }
  return n;
}

static inline void min_image(const msc_dem *d, double *dx) {
  for (int a = 0; a < 3; a++)
    if (d->periodic[a]) dx[a] -= d->size[a] * nearbyint(dx[a] / d->size[a]);
}

/* Count (out == NULL) or list the candidates j > i of grain i. */
static int candidates_of(const msc_dem *d, int i, msc_dem_pair *out) {
  int c = d->cell_of[i];
  int cx = c % d->nc[0], cy = (c / d->nc[0]) % d->nc[1], cz = c / (d->nc[0] * d->nc[1]);
  int nb[27];
  int nn = neighbour_cells(d, cx, cy, cz, nb), count = 0;
  for (int k = 0; k < nn; k++)
    for (int p = d->cell_start[nb[k]]; p < d->cell_start[nb[k] + 1]; p++) {
      int j = d->cell_items[p];
      if (j <= i) continue;
      if (d->fixed[i] && d->fixed[j]) continue;
      double dx[3] = {d->x[3 * j] - d->x[3 * i], d->x[3 * j + 1] - d->x[3 * i + 1],
                      d->x[3 * j + 2] - d->x[3 * i + 2]};
      min_image(d, dx);
      double reach = d->r[i] + d->r[j] + d->skin;
      if (dot3(dx, dx) < reach * reach) {
        if (out) {
          memset(&out[count], 0, sizeof out[count]);
          out[count].i = i;
          out[count].j = j;
        }
        count++;
      }
    }
  if (out) { /* ascending j: the order does not depend on the cell layout */
    for (int a = 1; a < count; a++) {
      msc_dem_pair key = out[a];
      int b = a - 1;
      while (b >= 0 && out[b].j > key.j) {
        out[b + 1] = out[b];
        b--;
      }
      out[b + 1] = key;
    }
  }
  return count;
}

static int rebuild_pairs(msc_dem *d, msc_error *err) {
  bin_grains(d);
  int n = d->n;
#pragma omp parallel for schedule(static) if (n > 512)
  for (int i = 0; i < n; i++) d->pair_count[i] = candidates_of(d, i, NULL);
  /* swap old/new */
  msc_dem_pair *tp = d->pairs_old;
  d->pairs_old = d->pairs;
  d->pairs = tp;
  int tc = d->cap_pairs_old;
  d->cap_pairs_old = d->cap_pairs;
  d->cap_pairs = tc;
  int *ts = d->pair_start_old;
  d->pair_start_old = d->pair_start;
  d->pair_start = ts;
  d->pair_start[0] = 0;
  for (int i = 0; i < n; i++) d->pair_start[i + 1] = d->pair_start[i] + d->pair_count[i];
  int total = d->pair_start[n];
  if (total > d->cap_pairs) {
    int cap = total + total / 4 + 16;
    msc_dem_pair *np = realloc(d->pairs, (size_t)cap * sizeof *np);
    if (!np) return msc_error_set(err, "", "DEM: out of memory (%d candidate pairs)", total);
    d->pairs = np;
    d->cap_pairs = cap;
  }
  msc_dem_pair *pairs = d->pairs, *old = d->pairs_old;
  const int *os = d->pair_start_old;
#pragma omp parallel for schedule(static) if (n > 512)
  for (int i = 0; i < n; i++) {
    msc_dem_pair *seg = pairs + d->pair_start[i];
    int cnt = candidates_of(d, i, seg);
    /* carry the history of pairs that were in contact (both lists ascending in j) */
    if (old) {
      int q = os[i], qe = os[i + 1];
      for (int k = 0; k < cnt; k++) {
        while (q < qe && old[q].j < seg[k].j) q++;
        if (q < qe && old[q].j == seg[k].j) seg[k] = old[q];
      }
    }
  }
  d->n_pairs = total;
  d->disp_accum = 0.0;
  d->need_rebuild = 0;
  return 0;
}

/* ---- contact law ---- */

typedef struct contact_out {
  double fn;       /* normal force magnitude, N (repulsive positive) */
  double ft[3];    /* tangential force on the first body, N */
  double mroll[3]; /* rolling torque on the first body, N m */
  double kn;       /* normal tangent stiffness, N/m */
  double cn;       /* normal damping coefficient, N s/m */
  double energy;   /* J */
} contact_out;

/* n: unit normal from the first body to the second; vrel: velocity of the first body's contact point relative
 * to the second's; wrel: omega_1 - omega_2. xi, xr: springs (updated). dt = 0: no increments. */
static void contact_law(const msc_dem_pair_params *p, double delta, const double *n, const double *vrel,
                        const double *wrel, double mstar, double rstar, double dt, double *xi, double *xr,
                        contact_out *o) {
  double vn = dot3(vrel, n);
  double vt[3] = {vrel[0] - vn * n[0], vrel[1] - vn * n[1], vrel[2] - vn * n[2]};
  double fn, kn, kt, energy;
  if (p->law == MSC_CONTACT_LINEAR) {
    kn = p->kn_linear > 0.0 ? p->kn_linear : 2.0 * p->e_star * rstar * sqrt(1.0e-3);
    o->cn = p->gamma_n * sqrt(mstar * kn);
    fn = kn * delta + o->cn * vn;
    kt = p->kt_ratio * kn;
    energy = 0.5 * kn * delta * delta;
  } else {
    double sd = sqrt(delta);
    double kh = 4.0 / 3.0 * p->e_star * sqrt(rstar);
    double kd = kh * sd; /* k(d): F_el = k(d) d */
    o->cn = p->gamma_n * sqrt(mstar * kd);
    fn = kd * delta + o->cn * vn;
    if (fn < 0.0) fn = 0.0;
    kn = 1.5 * kd;
    kt = 8.0 * p->g_star * sqrt(rstar * delta);
    energy = 0.4 * kd * delta * delta;
  }
  o->fn = fn;
  o->kn = kn;
  /* tangential: incremental spring kept in the tangent plane, Coulomb cap */
  double xn = dot3(xi, n), x2 = dot3(xi, xi);
  for (int a = 0; a < 3; a++) xi[a] -= xn * n[a];
  double y2 = dot3(xi, xi);
  if (y2 > 0.0 && x2 > y2) {
    double s = sqrt(x2 / y2);
    for (int a = 0; a < 3; a++) xi[a] *= s;
  }
  for (int a = 0; a < 3; a++) xi[a] += vt[a] * dt;
  double ct = p->gamma_n * sqrt(mstar * kt);
  double cap = p->friction * (fn > 0.0 ? fn : 0.0);
  if (cap <= 0.0) {
    for (int a = 0; a < 3; a++) o->ft[a] = xi[a] = 0.0;
  } else {
    for (int a = 0; a < 3; a++) o->ft[a] = -kt * xi[a] - ct * vt[a];
    double ftm = sqrt(dot3(o->ft, o->ft));
    if (ftm > cap) {
      double s = cap / ftm;
      for (int a = 0; a < 3; a++) {
        o->ft[a] *= s;
        xi[a] = kt > 0.0 ? -o->ft[a] / kt : 0.0;
      }
    }
    energy += 0.5 * kt * dot3(xi, xi);
  }
  /* rolling resistance: elastic-plastic spring on the relative rolling angle */
  o->mroll[0] = o->mroll[1] = o->mroll[2] = 0.0;
  if (p->rolling > 0.0) {
    double wn = dot3(wrel, n);
    double wr[3] = {wrel[0] - wn * n[0], wrel[1] - wn * n[1], wrel[2] - wn * n[2]};
    double rn = dot3(xr, n);
    for (int a = 0; a < 3; a++) xr[a] += wr[a] * dt - rn * n[a];
    double kr = 2.25 * kn * p->rolling * p->rolling * rstar * rstar;
    double mcap = p->rolling * rstar * (fn > 0.0 ? fn : 0.0);
    for (int a = 0; a < 3; a++) o->mroll[a] = -kr * xr[a];
    double mm = sqrt(dot3(o->mroll, o->mroll));
    if (mm > mcap) {
      double s = mm > 0.0 ? mcap / mm : 0.0;
      for (int a = 0; a < 3; a++) {
        o->mroll[a] *= s;
        xr[a] = kr > 0.0 ? -o->mroll[a] / kr : 0.0;
      }
    }
    if (kr > 0.0) energy += 0.5 * kr * dot3(xr, xr);
  } else {
    xr[0] = xr[1] = xr[2] = 0.0;
  }
  o->energy = energy;
}

static void pair_force(msc_dem *d, msc_dem_pair *c, double dt) {
  int i = c->i, j = c->j;
  double dx[3] = {d->x[3 * j] - d->x[3 * i], d->x[3 * j + 1] - d->x[3 * i + 1],
                  d->x[3 * j + 2] - d->x[3 * i + 2]};
  min_image(d, dx);
  double dist = sqrt(dot3(dx, dx));
  double delta = d->r[i] + d->r[j] - dist;
  memcpy(c->branch, dx, sizeof c->branch);
  if (delta <= 0.0 || dist <= 0.0) {
    c->in_contact = 0;
    memset(c->xi, 0, sizeof c->xi);
    memset(c->xr, 0, sizeof c->xr);
    memset(c->f, 0, sizeof c->f);
    memset(c->ti, 0, sizeof c->ti);
    memset(c->tj, 0, sizeof c->tj);
    c->delta = 0.0;
    c->energy = 0.0;
    return;
  }
  double n[3] = {dx[0] / dist, dx[1] / dist, dx[2] / dist};
  double ai = d->r[i] - 0.5 * delta, aj = d->r[j] - 0.5 * delta;
  const double *vi = d->v + 3 * i, *vj = d->v + 3 * j, *wi = d->w + 3 * i, *wj = d->w + 3 * j;
  double wsum[3] = {ai * wi[0] + aj * wj[0], ai * wi[1] + aj * wj[1], ai * wi[2] + aj * wj[2]}, wxn[3];
  cross3(wsum, n, wxn);
  double vrel[3] = {vi[0] - vj[0] + wxn[0], vi[1] - vj[1] + wxn[1], vi[2] - vj[2] + wxn[2]};
  double wrel[3] = {wi[0] - wj[0], wi[1] - wj[1], wi[2] - wj[2]};
  double mi = d->m[i], mj = d->m[j], mstar;
  if (d->fixed[i] && !d->fixed[j])
    mstar = mj;
  else if (d->fixed[j] && !d->fixed[i])
    mstar = mi;
  else
    mstar = mi * mj / (mi + mj);
  double rstar = d->r[i] * d->r[j] / (d->r[i] + d->r[j]);
  contact_out o;
  contact_law(&d->pp[d->mat[i] * d->n_mat + d->mat[j]], delta, n, vrel, wrel, mstar, rstar, dt, c->xi, c->xr,
              &o);
  double tq[3];
  cross3(n, o.ft, tq);
  for (int a = 0; a < 3; a++) {
    c->f[a] = -o.fn * n[a] + o.ft[a];
    c->ti[a] = ai * tq[a] + o.mroll[a];
    c->tj[a] = aj * tq[a] - o.mroll[a];
  }
  c->in_contact = 1;
  c->delta = delta;
  c->energy = o.energy;
}

static void wall_force(msc_dem *d, int i, int wi_, double dt) {
  msc_dem_wall *w = &d->walls[wi_];
  msc_dem_wall_contact *c = &d->wc[(size_t)i * d->n_walls + wi_];
  double s = dot3(w->normal, d->x + 3 * i) - w->offset;
  double delta = d->r[i] - s;
  c->s = s;
  if (!w->active || delta <= 0.0) {
    memset(c, 0, sizeof *c);
    c->s = s;
    return;
  }
  double n[3] = {-w->normal[0], -w->normal[1], -w->normal[2]};
  double ai = d->r[i] - 0.5 * delta;
  const double *vi = d->v + 3 * i, *om = d->w + 3 * i;
  double aw[3] = {ai * om[0], ai * om[1], ai * om[2]}, wxn[3];
  cross3(aw, n, wxn);
  double vrel[3] = {vi[0] - w->velocity[0] + wxn[0], vi[1] - w->velocity[1] + wxn[1],
                    vi[2] - w->velocity[2] + wxn[2]};
  contact_out o;
  contact_law(&d->pp[d->mat[i] * d->n_mat + w->mat], delta, n, vrel, om, d->m[i], d->r[i], dt, c->xi, c->xr,
              &o);
  double tq[3];
  cross3(n, o.ft, tq);
  for (int a = 0; a < 3; a++) {
    c->f[a] = -o.fn * n[a] + o.ft[a];
    c->t[a] = ai * tq[a] + o.mroll[a];
  }
  c->in_contact = 1;
  c->kn = o.kn;
  c->cn = o.cn;
  c->delta = delta;
  c->energy = o.energy;
}

/* The wall totals (force of the grains, summed stiffness and damping, smallest gap), in grain order. */
static void wall_sums(msc_dem *d) {
  const int n = d->n, nw = d->n_walls;
  for (int w = 0; w < nw; w++) {
    msc_dem_wall *wl = &d->walls[w];
    wl->force[0] = wl->force[1] = wl->force[2] = 0.0;
    wl->stiffness = 0.0;
    wl->damping = 0.0;
    wl->gap_min = INFINITY;
    for (int i = 0; i < n; i++) {
      const msc_dem_wall_contact *c = &d->wc[(size_t)i * nw + w];
      if (c->s - d->r[i] < wl->gap_min) wl->gap_min = c->s - d->r[i];
      if (!c->in_contact) continue;
      for (int a = 0; a < 3; a++) wl->force[a] -= c->f[a];
      wl->stiffness += c->kn;
      wl->damping += c->cn;
    }
  }
}

/* Contact forces and torques. sel NULL: every pair and grain, and the wall totals. sel set (grains over
 * ranks): only the pairs with a selected grain and the wall contacts of selected grains; each selected grain
 * gets its contributions in the same order as without sel, so its force is bit-identical; the wall totals
 * wait for the gathered wall contacts (sync_state). */
static void compute_forces_sel(msc_dem *d, double dt, const unsigned char *sel) {
  int n = d->n, np = d->n_pairs, nw = d->n_walls;
  memset(d->f, 0, (size_t)n * 3 * sizeof *d->f);
  memset(d->t, 0, (size_t)n * 3 * sizeof *d->t);
#pragma omp parallel for schedule(static) if (np > 2000)
  for (int k = 0; k < np; k++)
    if (!sel || sel[d->pairs[k].i] || sel[d->pairs[k].j]) pair_force(d, &d->pairs[k], dt);
  for (int k = 0; k < np; k++) { /* serial: the sum order is fixed, results do not depend on threads */
    const msc_dem_pair *c = &d->pairs[k];
    if (sel && !sel[c->i] && !sel[c->j]) continue;
    d->pairs_computed++;
    if (!c->in_contact) continue;
    double *fi = d->f + 3 * c->i, *fj = d->f + 3 * c->j, *ti = d->t + 3 * c->i, *tj = d->t + 3 * c->j;
    for (int a = 0; a < 3; a++) {
      fi[a] += c->f[a];
      fj[a] -= c->f[a];
      ti[a] += c->ti[a];
      tj[a] += c->tj[a];
    }
  }
  if (nw > 0) {
#pragma omp parallel for schedule(static) if (n > 1000)
    for (int i = 0; i < n; i++)
      for (int w = 0; w < nw; w++) {
        if (sel && !sel[i]) continue;
        wall_force(d, i, w, dt);
        const msc_dem_wall_contact *c = &d->wc[(size_t)i * nw + w];
        if (!c->in_contact) continue;
        for (int a = 0; a < 3; a++) {
          d->f[3 * i + a] += c->f[a];
          d->t[3 * i + a] += c->t[a];
        }
      }
    if (!sel) wall_sums(d);
  }
}

static void compute_forces(msc_dem *d, double dt) {
  compute_forces_sel(d, dt, NULL);
}

void msc_dem__refresh_forces(msc_dem *d) {
  compute_forces(d, 0.0);
}

/* ---- creation ---- */

static void add_wall(msc_dem *d, const double *normal, double offset, const double *velocity, int servo,
                     double servo_stress, int mat) {
  msc_dem_wall *w = &d->walls[d->n_walls++];
  memset(w, 0, sizeof *w);
  double nn = sqrt(dot3(normal, normal));
  for (int a = 0; a < 3; a++) {
    w->normal[a] = normal[a] / nn;
    w->velocity[a] = velocity ? velocity[a] : 0.0;
  }
  w->offset = offset / nn;
  w->servo = servo;
  w->servo_stress = servo_stress;
  w->servo_max_speed = 0.0;
  w->mat = mat;
  w->active = 1;
}

int msc_dem__create_ex(const msc_scene *scene, int flags, msc_dem **out, msc_error *err) {
  *out = NULL;
  if (!scene) return msc_error_set(err, "", "DEM: no scene");
  msc_dem *d = calloc(1, sizeof *d);
  if (!d) return msc_error_set(err, "", "DEM: out of memory");
  int n = scene->n_grains;
  d->n = n;
  for (int a = 0; a < 3; a++) {
    d->origin[a] = scene->origin[a];
    d->size[a] = scene->size[a];
    d->periodic[a] = scene->boundary[a] == MSC_BOUNDARY_PERIODIC;
    d->gravity[a] = isfinite(scene->gravity[a]) ? scene->gravity[a] : 0.0;
    if (!(d->size[a] > 0.0)) {
      msc_dem_destroy(d);
      return msc_error_set(err, "/scene/domain/size", "domain size must be > 0 (axis %d: %g m)", a,
                           scene->size[a]);
    }
  }
  size_t n3 = (size_t)(n > 0 ? n : 1) * 3, n1 = (size_t)(n > 0 ? n : 1);
  d->x = calloc(n3, sizeof(double));
  d->v = calloc(n3, sizeof(double));
  d->w = calloc(n3, sizeof(double));
  d->f = calloc(n3, sizeof(double));
  d->t = calloc(n3, sizeof(double));
  d->r = calloc(n1, sizeof(double));
  d->m = calloc(n1, sizeof(double));
  d->inertia = calloc(n1, sizeof(double));
  d->fixed = calloc(n1, 1);
  d->mat = calloc(n1, sizeof(int));
  int n_domain_walls = 0;
  if (!(flags & MSC_DEM_NO_DOMAIN_WALLS))
    for (int a = 0; a < 3; a++)
      if (scene->boundary[a] == MSC_BOUNDARY_WALL) n_domain_walls += 2;
  int nw_total = scene->n_walls + n_domain_walls;
  d->walls = calloc((size_t)(nw_total > 0 ? nw_total : 1), sizeof *d->walls);
  if (!d->x || !d->v || !d->w || !d->f || !d->t || !d->r || !d->m || !d->inertia || !d->fixed || !d->mat ||
      !d->walls) {
    msc_dem_destroy(d);
    return msc_error_set(err, "", "DEM: out of memory (%d grains)", n);
  }
  int cap_mat = 0;
  d->r_min = INFINITY;
  d->r_max = 0.0;
  for (int i = 0; i < n; i++) {
    const msc_grain *g = &scene->grains[i];
    char path[96];
    snprintf(path, sizeof path, "/scene/grains/%d/radius", i);
    if (!(g->radius > 0.0) || !isfinite(g->radius)) {
      msc_dem_destroy(d);
      return msc_error_set(err, path, "grain radius must be > 0 m (got %g)", g->radius);
    }
    int k = mat_index(&d->mats, &d->n_mat, &cap_mat, &g->material);
    if (k < 0) {
      msc_dem_destroy(d);
      return msc_error_set(err, "", "DEM: out of memory (materials)");
    }
    d->mat[i] = k;
    d->r[i] = g->radius;
    d->m[i] = g->material.density * 4.0 / 3.0 * M_PI * g->radius * g->radius * g->radius;
    d->inertia[i] = 0.4 * d->m[i] * g->radius * g->radius;
    d->fixed[i] = g->fixed ? 1 : 0;
    for (int a = 0; a < 3; a++) {
      d->x[3 * i + a] = g->center[a];
      d->v[3 * i + a] = g->fixed ? 0.0 : g->velocity[a];
      d->w[3 * i + a] = g->fixed ? 0.0 : g->angular_velocity[a];
      if (d->periodic[a]) {
        double u = fmod(d->x[3 * i + a] - d->origin[a], d->size[a]);
        if (u < 0.0) u += d->size[a];
        d->x[3 * i + a] = d->origin[a] + u;
      }
    }
    if (g->radius < d->r_min) d->r_min = g->radius;
    if (g->radius > d->r_max) d->r_max = g->radius;
  }
  if (n == 0) d->r_min = d->r_max = 0.0;
  for (int k = 0; k < scene->n_walls; k++) {
    const msc_wall *w = &scene->walls[k];
    double nn = sqrt(dot3(w->normal, w->normal));
    if (!(nn > 0.0)) {
      char path[64];
      snprintf(path, sizeof path, "/scene/walls/%d/normal", k);
      msc_dem_destroy(d);
      return msc_error_set(err, path, "wall normal must be non-zero");
    }
    int mi = mat_index(&d->mats, &d->n_mat, &cap_mat, &w->material);
    if (mi < 0) {
      msc_dem_destroy(d);
      return msc_error_set(err, "", "DEM: out of memory (materials)");
    }
    add_wall(d, w->normal, w->offset, w->velocity, w->servo ? 1 : 0, w->servo ? w->servo_stress : NAN, mi);
  }
  d->n_scene_walls = scene->n_walls;
  if (n_domain_walls) {
    int mi = mat_index(&d->mats, &d->n_mat, &cap_mat, &scene->default_material);
    if (mi < 0) {
      msc_dem_destroy(d);
      return msc_error_set(err, "", "DEM: out of memory (materials)");
    }
    for (int a = 0; a < 3; a++) {
      if (scene->boundary[a] != MSC_BOUNDARY_WALL) continue;
      double nlo[3] = {0, 0, 0}, nhi[3] = {0, 0, 0};
      nlo[a] = 1.0;
      nhi[a] = -1.0;
      add_wall(d, nlo, d->origin[a], NULL, 0, NAN, mi);
      add_wall(d, nhi, -(d->origin[a] + d->size[a]), NULL, 0, NAN, mi);
    }
  }
  if (d->n_mat == 0) { /* no grains, no walls: keep one material so tables are never empty */
    if (mat_index(&d->mats, &d->n_mat, &cap_mat, &scene->default_material) < 0) {
      msc_dem_destroy(d);
      return msc_error_set(err, "", "DEM: out of memory (materials)");
    }
  }
  if (build_pair_table(d, err)) {
    /* name the offending grain or wall */
    char msg[sizeof err->message];
    snprintf(msg, sizeof msg, "%s", err ? err->message : "");
    msc_dem_destroy(d);
    return msc_error_set(err, "/scene/materials", "DEM material: %s", msg);
  }
  d->skin = n > 0 ? 0.1 * d->r_min : 0.0;
  for (int a = 0; a < 3; a++) {
    if (d->periodic[a] && n > 0 && d->size[a] < 2.0 * (2.0 * d->r_max + d->skin)) {
      msc_dem_destroy(d);
      return msc_error_set(err, "/scene/domain/size",
                           "periodic axis %d is %g m long: DEM needs at least 2 (2 R_max + skin) = %g m", a,
                           d->size[a], 2.0 * (2.0 * d->r_max + d->skin));
    }
  }
  d->wc = calloc((size_t)(n > 0 ? n : 1) * (size_t)(d->n_walls > 0 ? d->n_walls : 1), sizeof *d->wc);
  setup_cells(d);
  int ns = (n > d->n_cells ? n : d->n_cells) + 1;
  d->cell_start = calloc((size_t)d->n_cells + 1, sizeof(int));
  d->cell_items = calloc(n1, sizeof(int));
  d->cell_of = calloc(n1, sizeof(int));
  d->pair_count = calloc((size_t)ns, sizeof(int));
  d->pair_start = calloc(n1 + 1, sizeof(int));
  d->pair_start_old = calloc(n1 + 1, sizeof(int));
  if (!d->wc || !d->cell_start || !d->cell_items || !d->cell_of || !d->pair_count || !d->pair_start ||
      !d->pair_start_old) {
    msc_dem_destroy(d);
    return msc_error_set(err, "", "DEM: out of memory (neighbour lists)");
  }
  if (rebuild_pairs(d, err)) {
    msc_dem_destroy(d);
    return -1;
  }
  compute_forces(d, 0.0);
  *out = d;
  return 0;
}

int msc_dem_create(const msc_scene *scene, msc_dem **out, msc_error *err) {
  return msc_dem__create_ex(scene, 0, out, err);
}

int msc_dem__set_materials(msc_dem *d, const msc_material *grain_mats, const msc_material *wall_mats,
                           msc_error *err) {
  msc_material *tab = NULL;
  int nm = 0, cap = 0;
  int *gm = malloc((size_t)(d->n > 0 ? d->n : 1) * sizeof *gm);
  if (!gm) return msc_error_set(err, "", "DEM: out of memory");
  for (int i = 0; i < d->n; i++) {
    const msc_material *m = grain_mats ? &grain_mats[i] : &d->mats[d->mat[i]];
    gm[i] = mat_index(&tab, &nm, &cap, m);
    if (gm[i] < 0) {
      free(gm);
      free(tab);
      return msc_error_set(err, "", "DEM: out of memory");
    }
  }
  int *wm = malloc((size_t)(d->n_walls > 0 ? d->n_walls : 1) * sizeof *wm);
  if (!wm) {
    free(gm);
    free(tab);
    return msc_error_set(err, "", "DEM: out of memory");
  }
  for (int w = 0; w < d->n_walls; w++) {
    const msc_material *m = wall_mats ? &wall_mats[w] : &d->mats[d->walls[w].mat];
    wm[w] = mat_index(&tab, &nm, &cap, m);
    if (wm[w] < 0) {
      free(gm);
      free(wm);
      free(tab);
      return msc_error_set(err, "", "DEM: out of memory");
    }
  }
  for (int i = 0; i < d->n; i++) {
    d->mat[i] = gm[i];
    d->m[i] = tab[gm[i]].density * 4.0 / 3.0 * M_PI * d->r[i] * d->r[i] * d->r[i];
    d->inertia[i] = 0.4 * d->m[i] * d->r[i] * d->r[i];
  }
  for (int w = 0; w < d->n_walls; w++) d->walls[w].mat = wm[w];
  free(gm);
  free(wm);
  free(d->mats);
  d->mats = tab;
  d->n_mat = nm;
  return build_pair_table(d, err);
}

/* ---- time step ---- */

static double critical_step_info(const msc_dem *d, int *law_out, int *grain_out) {
  double best = INFINITY;
  int best_law = MSC_CONTACT_HERTZ_MINDLIN, best_mat = -1;
  for (int a = 0; a < d->n_mat; a++) {
    double rmin = INFINITY;
    for (int i = 0; i < d->n; i++)
      if (d->mat[i] == a && !d->fixed[i] && d->r[i] < rmin) rmin = d->r[i];
    if (!isfinite(rmin)) continue;
    const msc_material *ma = &d->mats[a];
    double m_a = ma->density * 4.0 / 3.0 * M_PI * rmin * rmin * rmin;
    double g_a = ma->young_modulus / (2.0 * (1.0 + ma->poisson_ratio));
    double t_rayleigh = M_PI * rmin * sqrt(ma->density / g_a) / (0.1631 * ma->poisson_ratio + 0.8766);
    double estar_self = d->pp[a * d->n_mat + a].e_star;
    /* partners: every material in use (grains and active walls) */
    for (int b = 0; b < d->n_mat; b++) {
      int used = 0, wall = 0;
      double rminb = INFINITY;
      for (int i = 0; i < d->n; i++)
        if (d->mat[i] == b) {
          used = 1;
          if (d->r[i] < rminb) rminb = d->r[i];
        }
      for (int w = 0; w < d->n_walls; w++)
        if (d->walls[w].active && d->walls[w].mat == b) used = wall = 1;
      if (!used) continue;
      const msc_dem_pair_params *p = &d->pp[a * d->n_mat + b];
      double dt;
      if (p->law == MSC_CONTACT_LINEAR) {
        for (int side = 0; side < 2; side++) {
          double mstar, rstar;
          if (side == 0) {
            if (!isfinite(rminb)) continue;
            double m_b = d->mats[b].density * 4.0 / 3.0 * M_PI * rminb * rminb * rminb;
            mstar = m_a * m_b / (m_a + m_b);
            rstar = rmin * rminb / (rmin + rminb);
          } else {
            if (!wall) continue;
            mstar = m_a;
            rstar = rmin;
          }
          double kn = p->kn_linear > 0.0 ? p->kn_linear : 2.0 * p->e_star * rstar * sqrt(1.0e-3);
          dt = sqrt(mstar / kn);
          if (dt < best) {
            best = dt;
            best_law = MSC_CONTACT_LINEAR;
            best_mat = a;
          }
        }
      } else {
        dt = t_rayleigh * sqrt(fmin(1.0, estar_self / p->e_star));
        if (dt < best) {
          best = dt;
          best_law = MSC_CONTACT_HERTZ_MINDLIN;
          best_mat = a;
        }
      }
    }
  }
  if (law_out) *law_out = best_law;
  if (grain_out) { /* the smallest free grain of the limiting material */
    *grain_out = -1;
    for (int i = 0; i < d->n; i++)
      if (d->mat[i] == best_mat && !d->fixed[i] && (*grain_out < 0 || d->r[i] < d->r[*grain_out]))
        *grain_out = i;
  }
  return best;
}

double msc_dem_critical_step(const msc_dem *d) {
  return critical_step_info(d, NULL, NULL);
}

int msc_dem_plan_substeps(const msc_dem *d, double dt_outer_si, int max_substeps, int *substeps,
                          msc_error *err) {
  if (!(dt_outer_si > 0.0) || !isfinite(dt_outer_si))
    return msc_error_set(err, "", "DEM: outer step must be > 0 s (got %g)", dt_outer_si);
  int law = 0, grain = -1;
  double tc = critical_step_info(d, &law, &grain);
  if (!isfinite(tc)) {
    *substeps = 1;
    return 0;
  }
  double ratio = dt_outer_si / tc;
  double need = ceil(dt_outer_si / (MSC_DEM_SAFETY * tc) * (1.0 - 1e-12));
  if (need < 1.0) need = 1.0;
  if (need > (double)max_substeps) {
    char path[64] = "/numerics";
    if (grain >= 0) snprintf(path, sizeof path, "/scene/grains/%d/material", grain);
    return msc_error_set(
        err, path,
        "DEM step too large: critical step %.4g s (%s, grain %d, radius %.4g m, E %.4g Pa), "
        "outer step %.4g s, ratio outer/critical %.4g; with safety factor %.2g it needs %.0f DEM "
        "sub-steps per outer step, limit %d (reduce the outer step below %.4g s)",
        tc, law == MSC_CONTACT_LINEAR ? "linear sqrt(m* / k_n)" : "Hertz Rayleigh time", grain,
        grain >= 0 ? d->r[grain] : NAN, grain >= 0 ? d->mats[d->mat[grain]].young_modulus : NAN, dt_outer_si,
        ratio, MSC_DEM_SAFETY, need, max_substeps, max_substeps * MSC_DEM_SAFETY * tc);
  }
  *substeps = (int)need;
  return 0;
}

/* ---- walls ---- */

static int axis_of(const double *n) {
  for (int a = 0; a < 3; a++)
    if (fabs(fabs(n[a]) - 1.0) < 1e-9) return a;
  return -1;
}

double msc_dem_sample_box(const msc_dem *d, double lo[3], double hi[3]) {
  double v = 1.0;
  for (int a = 0; a < 3; a++) {
    double l = -INFINITY, h = INFINITY;
    for (int w = 0; w < d->n_walls; w++) {
      const msc_dem_wall *wl = &d->walls[w];
      if (!wl->active || axis_of(wl->normal) != a) continue;
      if (wl->normal[a] > 0.0)
        l = fmax(l, wl->offset);
      else
        h = fmin(h, -wl->offset);
    }
    if (!isfinite(l) || !isfinite(h)) {
      l = d->origin[a];
      h = d->origin[a] + d->size[a];
    }
    lo[a] = l;
    hi[a] = h;
    v *= h - l;
  }
  return v;
}

static double wall_area(const msc_dem *d, int w, const double lo[3], const double hi[3]) {
  int a = axis_of(d->walls[w].normal);
  if (a < 0) a = 0;
  double area = 1.0;
  for (int b = 0; b < 3; b++)
    if (b != a) area *= hi[b] - lo[b];
  return area;
}

static void servo_update(msc_dem *d, double dt) {
  double lo[3], hi[3];
  int any = 0;
  for (int w = 0; w < d->n_walls; w++) any |= d->walls[w].servo && d->walls[w].active;
  if (!any || !(dt > 0.0)) return;
  msc_dem_sample_box(d, lo, hi);
  for (int w = 0; w < d->n_walls; w++) {
    msc_dem_wall *wl = &d->walls[w];
    if (!wl->servo || !wl->active) continue;
    double area = wall_area(d, w, lo, hi);
    double sigma = -dot3(wl->force, wl->normal) / area; /* grains push along -n: compression positive */
    double err = wl->servo_stress - sigma;
    double vmax = wl->servo_max_speed > 0.0 ? wl->servo_max_speed : 1e-3 * d->r_min / dt;
    /* with contacts: close alpha of the error with the contacts' stiffness; without: move just into touch
     * with the nearest grain (gap + 1e-4 r_min), so a wall that lost its contacts does not slam back in */
    double vn;
    if (wl->stiffness > 0.0)
      vn = (wl->servo_alpha > 0.0 ? wl->servo_alpha : MSC_DEM_SERVO_ALPHA) * err * area /
           (wl->stiffness * dt + wl->damping);
    else if (err > 0.0)
      vn = isfinite(wl->gap_min) ? (fmax(wl->gap_min, 0.0) + 1e-4 * d->r_min) / dt : vmax;
    else
      vn = -vmax;
    if (vn > vmax) vn = vmax;
    if (vn < -vmax) vn = -vmax;
    for (int a = 0; a < 3; a++) wl->velocity[a] = vn * wl->normal[a];
  }
}

double msc_dem_wall_normal_stress(const msc_dem *d, int wall) {
  if (wall < 0 || wall >= d->n_walls) return NAN;
  double lo[3], hi[3];
  msc_dem_sample_box(d, lo, hi);
  return -dot3(d->walls[wall].force, d->walls[wall].normal) / wall_area(d, wall, lo, hi);
}

int msc_dem_set_wall_velocity(msc_dem *d, int wall, const double velocity_si[3], msc_error *err) {
  if (wall < 0 || wall >= d->n_walls)
    return msc_error_set(err, "", "DEM: no wall %d (%d walls)", wall, d->n_walls);
  for (int a = 0; a < 3; a++) d->walls[wall].velocity[a] = velocity_si[a];
  d->walls[wall].servo = 0;
  return 0;
}

int msc_dem_set_wall_servo(msc_dem *d, int wall, double target_stress_pa, double max_speed_si,
                           msc_error *err) {
  if (wall < 0 || wall >= d->n_walls)
    return msc_error_set(err, "", "DEM: no wall %d (%d walls)", wall, d->n_walls);
  if (!isfinite(target_stress_pa)) return msc_error_set(err, "", "DEM: servo stress must be finite");
  d->walls[wall].servo = 1;
  d->walls[wall].servo_stress = target_stress_pa;
  d->walls[wall].servo_max_speed = isfinite(max_speed_si) ? max_speed_si : 0.0;
  return 0;
}

int msc_dem_remove_walls(msc_dem *d, const int *idx, int n, msc_error *err) {
  for (int k = 0; k < n; k++)
    if (idx[k] < 0 || idx[k] >= d->n_walls)
      return msc_error_set(err, "", "DEM: cannot remove wall %d (%d walls)", idx[k], d->n_walls);
  for (int k = 0; k < n; k++) {
    msc_dem_wall *w = &d->walls[idx[k]];
    w->active = 0;
    w->servo = 0;
    memset(w->velocity, 0, sizeof w->velocity);
    for (int i = 0; i < d->n; i++) memset(&d->wc[(size_t)i * d->n_walls + idx[k]], 0, sizeof *d->wc);
  }
  compute_forces(d, 0.0);
  return 0;
}

int msc_dem_wall_velocity(const msc_dem *d, int wall, double velocity_si[3]) {
  if (wall < 0 || wall >= d->n_walls) return -1;
  for (int a = 0; a < 3; a++) velocity_si[a] = d->walls[wall].velocity[a];
  return 0;
}

int msc_dem_wall_state(const msc_dem *d, int wall, double normal[3], double *offset, double force_on_wall[3],
                       int *active) {
  if (wall < 0 || wall >= d->n_walls) return -1;
  const msc_dem_wall *w = &d->walls[wall];
  for (int a = 0; a < 3; a++) {
    if (normal) normal[a] = w->normal[a];
    if (force_on_wall) force_on_wall[a] = w->force[a];
  }
  if (offset) *offset = w->offset;
  if (active) *active = w->active;
  return 0;
}

/* ---- grains over ranks (msc_dem_set_ranks) ---- */

static void update_owners(msc_dem *d) {
  for (int i = 0; i < d->n; i++) {
    d->owner[i] = d->ranks.owner(d->ranks.user, d->x + 3 * i);
    d->mine[i] = d->owner[i] == d->ranks.rank;
  }
}

static int grow(double **buf, size_t *cap, size_t bytes, msc_error *err) {
  if (bytes <= *cap) return 0;
  size_t c = bytes + bytes / 4 + 64;
  double *p = realloc(*buf, c);
  if (!p) return msc_error_set(err, "", "DEM: out of memory (%zu bytes to gather the grains)", bytes);
  *buf = p;
  *cap = c;
  return 0;
}

/* Bytes rank r's part holds: grain_bytes per grain it owns, plus (pairs true) its grains' pair segments. */
static size_t part_bytes(const msc_dem *d, int r, size_t grain_bytes, bool pairs) {
  size_t b = 0;
  for (int i = 0; i < d->n; i++)
    if (d->owner[i] == r) {
      b += grain_bytes;
      if (pairs) b += (size_t)(d->pair_start[i + 1] - d->pair_start[i]) * sizeof(msc_dem_pair);
    }
  return b;
}

/* Gathers every rank's part (sync_send, n bytes) into sync_recv; the layout of each part is known to all. */
static int gather_parts(msc_dem *d, size_t grain_bytes, bool pairs, size_t n, msc_error *err) {
  size_t total = 0;
  for (int r = 0; r < d->ranks.size; r++) {
    const size_t b = part_bytes(d, r, grain_bytes, pairs);
    if (b > (size_t)INT_MAX || total > (size_t)INT_MAX - b)
      return msc_error_set(err, "", "DEM: %zu bytes of grain state exceed one gather", total + b);
    d->sync_counts[r] = (int)b;
    d->sync_displs[r] = (int)total;
    total += b;
  }
  if (grow(&d->sync_recv, &d->cap_recv, total, err)) return -1;
  d->bytes_gather += (long long)n * (d->ranks.size - 1);
  return d->ranks.allgatherv(d->ranks.user, d->sync_send, (int)n, d->sync_recv, d->sync_counts,
                             d->sync_displs, err);
}

/* After the drift: the owners' positions and half-step velocities (x, v, w) of their grains. */
static int sync_motion(msc_dem *d, msc_error *err) {
  const size_t gb = 9 * sizeof(double);
  if (grow(&d->sync_send, &d->cap_send, part_bytes(d, d->ranks.rank, gb, false), err)) return -1;
  unsigned char *p = (unsigned char *)d->sync_send;
  for (int i = 0; i < d->n; i++)
    if (d->mine[i]) {
      memcpy(p, d->x + 3 * i, 3 * sizeof(double));
      memcpy(p + 24, d->v + 3 * i, 3 * sizeof(double));
      memcpy(p + 48, d->w + 3 * i, 3 * sizeof(double));
      p += gb;
    }
  if (gather_parts(d, gb, false, (size_t)(p - (unsigned char *)d->sync_send), err)) return -1;
  for (int r = 0; r < d->ranks.size; r++) {
    if (r == d->ranks.rank) continue;
    const unsigned char *q = (const unsigned char *)d->sync_recv + d->sync_displs[r];
    for (int i = 0; i < d->n; i++)
      if (d->owner[i] == r) {
        memcpy(d->x + 3 * i, q, 3 * sizeof(double));
        memcpy(d->v + 3 * i, q + 24, 3 * sizeof(double));
        memcpy(d->w + 3 * i, q + 48, 3 * sizeof(double));
        q += gb;
      }
  }
  return 0;
}

/* After the second kick: velocities, forces, torques and wall contacts of the owners' grains, and the pairs
 * whose first grain they own (every pair has one such owner, who evaluated it). */
static int sync_state(msc_dem *d, msc_error *err) {
  const size_t nw = (size_t)d->n_walls, wcb = nw * sizeof(msc_dem_wall_contact);
  const size_t gb = 12 * sizeof(double) + wcb;
  if (grow(&d->sync_send, &d->cap_send, part_bytes(d, d->ranks.rank, gb, true), err)) return -1;
  unsigned char *p = (unsigned char *)d->sync_send;
  for (int i = 0; i < d->n; i++)
    if (d->mine[i]) {
      memcpy(p, d->v + 3 * i, 3 * sizeof(double));
      memcpy(p + 24, d->w + 3 * i, 3 * sizeof(double));
      memcpy(p + 48, d->f + 3 * i, 3 * sizeof(double));
      memcpy(p + 72, d->t + 3 * i, 3 * sizeof(double));
      if (wcb) memcpy(p + 96, d->wc + (size_t)i * nw, wcb);
      p += gb;
    }
  for (int i = 0; i < d->n; i++)
    if (d->mine[i]) {
      const size_t b = (size_t)(d->pair_start[i + 1] - d->pair_start[i]) * sizeof(msc_dem_pair);
      if (b) memcpy(p, d->pairs + d->pair_start[i], b);
      p += b;
    }
  if (gather_parts(d, gb, true, (size_t)(p - (unsigned char *)d->sync_send), err)) return -1;
  for (int r = 0; r < d->ranks.size; r++) {
    if (r == d->ranks.rank) continue;
    const unsigned char *q = (const unsigned char *)d->sync_recv + d->sync_displs[r];
    for (int i = 0; i < d->n; i++)
      if (d->owner[i] == r) {
        memcpy(d->v + 3 * i, q, 3 * sizeof(double));
        memcpy(d->w + 3 * i, q + 24, 3 * sizeof(double));
        memcpy(d->f + 3 * i, q + 48, 3 * sizeof(double));
        memcpy(d->t + 3 * i, q + 72, 3 * sizeof(double));
        if (wcb) memcpy(d->wc + (size_t)i * nw, q + 96, wcb);
        q += gb;
      }
    for (int i = 0; i < d->n; i++)
      if (d->owner[i] == r) {
        const size_t b = (size_t)(d->pair_start[i + 1] - d->pair_start[i]) * sizeof(msc_dem_pair);
        if (b) memcpy(d->pairs + d->pair_start[i], q, b);
        q += b;
      }
  }
  return 0;
}

/* ---- ghost copies within an advance (the optional callbacks of msc_dem_ranks) ---- */

static double ghost_reach(const msc_dem *d) {
  return MSC_DEM_GHOST_REACH_RADII * d->r_max + d->skin;
}

/* One record of a ghost message: the grain's index, then x, v, w. */
enum { GHOST_RECORD = 8 + 9 * sizeof(double) };

/* After the drift of a sub-step that does not rebuild: each owned free grain's x, v, w to every peer whose
 * subdomain the ghost reach meets before or after the drift. A peer's copy it is not sent lies beyond the
 * reach (it was last sent when it was, or when it had just left: before the drift is where the last step
 * left it), so no owned grain of the peer's can touch it (an owned grain stays within r_max of its
 * subdomain: checked in dem_step). */
static int ghost_motion(msc_dem *d, msc_error *err) {
  int peers[64];
  const double reach = ghost_reach(d);
  /* every rank a grain within r_max of its owner's subdomain can reach */
  const int np = d->ranks.peers(d->ranks.user, reach + d->r_max, peers, 64);
  if (np < 0 || np > 64) return msc_error_set(err, "", "DEM: %d ghost peers (at most 64)", np);
  if (np == 0) return 0;
  size_t n_own = 0;
  for (int i = 0; i < d->n; i++) n_own += d->mine[i] && !d->fixed[i];
  const size_t cap = n_own * GHOST_RECORD;
  if (cap * (size_t)np > (size_t)INT_MAX) return msc_error_set(err, "", "DEM: ghost messages too large");
  if (grow(&d->sync_send, &d->cap_send, cap * (size_t)np + 1, err)) return -1;
  const void *send[64];
  int n_send[64];
  void *recv[64];
  int n_recv[64];
  for (int k = 0; k < np; k++) {
    unsigned char *p = (unsigned char *)d->sync_send + cap * (size_t)k, *p0 = p;
    for (int i = 0; i < d->n; i++) {
      if (!d->mine[i] || d->fixed[i]) continue;
      if (!d->ranks.reaches(d->ranks.user, d->x + 3 * i, reach, peers[k]) &&
          !d->ranks.reaches(d->ranks.user, d->x_prev + 3 * i, reach, peers[k]))
        continue;
      const int32_t id = i, pad = 0;
      memcpy(p, &id, 4);
      memcpy(p + 4, &pad, 4);
      memcpy(p + 8, d->x + 3 * i, 3 * sizeof(double));
      memcpy(p + 32, d->v + 3 * i, 3 * sizeof(double));
      memcpy(p + 56, d->w + 3 * i, 3 * sizeof(double));
      p += GHOST_RECORD;
    }
    send[k] = p0;
    n_send[k] = (int)(p - p0);
    d->bytes_ghost += n_send[k];
    recv[k] = NULL;
  }
  if (d->ranks.exchange(d->ranks.user, np, peers, send, n_send, recv, n_recv, err)) {
    for (int k = 0; k < np; k++) free(recv[k]);
    return -1;
  }
  int rc = 0;
  for (int k = 0; k < np; k++) {
    const unsigned char *q = recv[k];
    for (int b = 0; rc == 0 && b + (int)GHOST_RECORD <= n_recv[k]; b += GHOST_RECORD) {
      int32_t id;
      memcpy(&id, q + b, 4);
      if (id < 0 || id >= d->n || d->mine[id]) {
        rc = msc_error_set(err, "", "DEM: rank %d sent a ghost of grain %d, which it does not own", peers[k],
                           (int)id);
        break;
      }
      memcpy(d->x + 3 * id, q + b + 8, 3 * sizeof(double));
      memcpy(d->v + 3 * id, q + b + 32, 3 * sizeof(double));
      memcpy(d->w + 3 * id, q + b + 56, 3 * sizeof(double));
    }
    free(recv[k]);
  }
  return rc;
}

/* The wall totals of a sub-step with ghosts: the owners' wall contacts that touch (grain, wall, contact) go
 * to every rank (few: only grains at a wall), which put them in place of their copies' and add them in grain
 * order as one rank does; the smallest gap is the largest of minus the owners' (exact). */
enum { WALL_RECORD = 8 + sizeof(msc_dem_wall_contact) };
static int ghost_walls(msc_dem *d, msc_error *err) {
  const int nw = d->n_walls, P = d->ranks.size;
  if (nw == 0) return 0;
  int count = 0;
  for (int i = 0; i < d->n; i++)
    for (int w = 0; w < nw && d->mine[i]; w++) count += d->wc[(size_t)i * nw + w].in_contact != 0;
  /* the counts first (4 bytes from each rank), then the contacts */
  int *cnt = malloc((size_t)P * 3 * sizeof(int));
  if (!cnt) return msc_error_set(err, "", "DEM: out of memory (wall contacts)");
  int *four = cnt + P, *at = cnt + 2 * P;
  for (int r = 0; r < P; r++) {
    four[r] = 4;
    at[r] = 4 * r;
  }
  d->bytes_gather += 4LL * (P - 1);
  if (d->ranks.allgatherv(d->ranks.user, &count, 4, cnt, four, at, err)) {
    free(cnt);
    return -1;
  }
  size_t total = 0;
  for (int r = 0; r < P; r++) {
    at[r] = (int)(total * WALL_RECORD);
    four[r] = cnt[r] * (int)WALL_RECORD;
    total += (size_t)cnt[r];
  }
  if (total * WALL_RECORD > (size_t)INT_MAX ||
      grow(&d->sync_send, &d->cap_send, (size_t)count * WALL_RECORD + 1, err) ||
      grow(&d->sync_recv, &d->cap_recv, total * WALL_RECORD + 1, err)) {
    free(cnt);
    return total * WALL_RECORD > (size_t)INT_MAX ? msc_error_set(err, "", "DEM: too many wall contacts") : -1;
  }
  unsigned char *p = (unsigned char *)d->sync_send;
  for (int i = 0; i < d->n; i++)
    for (int w = 0; w < nw && d->mine[i]; w++) {
      const msc_dem_wall_contact *c = &d->wc[(size_t)i * nw + w];
      if (!c->in_contact) continue;
      const int32_t id[2] = {i, w};
      memcpy(p, id, 8);
      memcpy(p + 8, c, sizeof *c);
      p += WALL_RECORD;
    }
  d->bytes_gather += (long long)count * WALL_RECORD * (P - 1);
  int rc =
      d->ranks.allgatherv(d->ranks.user, d->sync_send, count * (int)WALL_RECORD, d->sync_recv, four, at, err);
  free(cnt);
  if (rc) return -1;
  /* the copies' contacts: none but those the owners sent */
  for (int i = 0; i < d->n; i++)
    if (!d->mine[i]) memset(d->wc + (size_t)i * nw, 0, (size_t)nw * sizeof *d->wc);
  const unsigned char *q = (const unsigned char *)d->sync_recv;
  for (size_t k = 0; k < total; k++, q += WALL_RECORD) {
    int32_t id[2];
    memcpy(id, q, 8);
    if (id[0] < 0 || id[0] >= d->n || id[1] < 0 || id[1] >= nw)
      return msc_error_set(err, "", "DEM: a wall contact of grain %d, wall %d received", (int)id[0],
                           (int)id[1]);
    if (!d->mine[id[0]]) memcpy(d->wc + (size_t)id[0] * nw + id[1], q + 8, sizeof(msc_dem_wall_contact));
  }
  double *gap = malloc((size_t)nw * sizeof *gap);
  if (!gap) return msc_error_set(err, "", "DEM: out of memory (wall gaps)");
  for (int w = 0; w < nw; w++) {
    double g = INFINITY;
    for (int i = 0; i < d->n; i++)
      if (d->mine[i] && d->wc[(size_t)i * nw + w].s - d->r[i] < g) g = d->wc[(size_t)i * nw + w].s - d->r[i];
    gap[w] = -g;
  }
  rc = d->ranks.allreduce_max(d->ranks.user, gap, nw, err);
  if (rc == 0) {
    wall_sums(d);
    for (int w = 0; w < nw; w++) d->walls[w].gap_min = -gap[w];
  }
  free(gap);
  return rc;
}

int msc_dem_set_ranks(msc_dem *d, const msc_dem_ranks *ranks, msc_error *err) {
  if (!ranks || ranks->size < 1 || ranks->rank < 0 || ranks->rank >= ranks->size || !ranks->owner ||
      !ranks->allgatherv)
    return msc_error_set(err, "", "DEM: incomplete description of the ranks");
  const int given = !!ranks->reaches + !!ranks->peers + !!ranks->exchange + !!ranks->allreduce_max;
  if (given != 0 && given != 4)
    return msc_error_set(err, "", "DEM: ghost copies need all of reaches, peers, exchange and allreduce_max");
  d->ghosts = given == 4 && ranks->size > 1;
  if (d->ghosts) {
    /* more peers than a ghost message is planned for (a reach across many slabs): gathers on every rank
     * (collective: before anything that can fail on one rank alone) */
    int peers[64];
    double too_many = ranks->peers(ranks->user, ghost_reach(d) + d->r_max, peers, 64) < 0 ? 1.0 : 0.0;
    if (ranks->allreduce_max(ranks->user, &too_many, 1, err)) return -1;
    d->ghosts = too_many == 0.0;
  }
  const size_t n1 = (size_t)(d->n > 0 ? d->n : 1), p = (size_t)ranks->size;
  free(d->owner);
  free(d->mine);
  free(d->sync_counts);
  free(d->sync_displs);
  d->owner = malloc(n1 * sizeof *d->owner);
  d->mine = malloc(n1);
  d->sync_counts = malloc(p * sizeof(int));
  d->sync_displs = malloc(p * sizeof(int));
  if (!d->owner || !d->mine || !d->sync_counts || !d->sync_displs)
    return msc_error_set(err, "", "DEM: out of memory (grain owners)");
  d->ranks = *ranks;
  d->has_ranks = 1;
  free(d->x_prev);
  d->x_prev = NULL;
  if (d->ghosts && !(d->x_prev = malloc(n1 * 3 * sizeof(double)))) {
    d->ghosts = 0;
    return msc_error_set(err, "", "DEM: out of memory (ghost positions)");
  }
  update_owners(d);
  return 0;
}

void msc_dem_message_bytes(const msc_dem *d, long long *gather_bytes, long long *neighbour_bytes,
                           long *ghost_steps) {
  if (gather_bytes) *gather_bytes = d->bytes_gather;
  if (neighbour_bytes) *neighbour_bytes = d->bytes_ghost;
  if (ghost_steps) *ghost_steps = d->ghost_steps;
}

const int *msc_dem_owners(const msc_dem *d) {
  return d->has_ranks ? d->owner : NULL;
}
long msc_dem_integrated(const msc_dem *d) {
  return d->integrated;
}
long msc_dem_pairs_computed(const msc_dem *d) {
  return d->pairs_computed;
}

/* ---- integration ---- */

static void kick(msc_dem *d, double half_dt, const double *fext, const double *text,
                 const unsigned char *sel) {
  int n = d->n;
  double ld = d->local_damping;
#pragma omp parallel for schedule(static) if (n > 2000)
  for (int i = 0; i < n; i++) {
    if (d->fixed[i] || (sel && !sel[i])) continue;
    for (int a = 0; a < 3; a++) {
      double F = d->f[3 * i + a] + d->m[i] * d->gravity[a] + (fext ? fext[3 * i + a] : 0.0);
      double T = d->t[3 * i + a] + (text ? text[3 * i + a] : 0.0);
      if (ld > 0.0) {
        double v = d->v[3 * i + a], w = d->w[3 * i + a];
        F -= ld * fabs(F) * (v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0));
        T -= ld * fabs(T) * (w > 0.0 ? 1.0 : (w < 0.0 ? -1.0 : 0.0));
      }
      d->v[3 * i + a] += half_dt * F / d->m[i];
      d->w[3 * i + a] += half_dt * T / d->inertia[i];
    }
  }
}

/* One step; migrate: take the owners again after it (the owners must stay those the external forces were
 * handed to for all sub-steps of an advance). */
static int dem_step(msc_dem *d, double dt_si, const double *external_force, const double *external_torque,
                    bool migrate, msc_error *err) {
  if (!(dt_si > 0.0) || !isfinite(dt_si))
    return msc_error_set(err, "", "DEM: step must be > 0 s (got %g)", dt_si);
  int n = d->n;
  const unsigned char *sel = d->has_ranks ? d->mine : NULL;
  /* a sub-step before the last of an advance may send ghosts only (the last gathers the whole state, which
   * the protocol, the records and the checkpoints read on every rank) */
  const bool ghost = sel && d->ghosts && !migrate;
  kick(d, 0.5 * dt_si, external_force, external_torque, sel);
  if (ghost) memcpy(d->x_prev, d->x, (size_t)n * 3 * sizeof(double));
  for (int i = 0; i < n; i++) {
    if (d->fixed[i] || (sel && !sel[i])) continue;
    d->integrated++;
    for (int a = 0; a < 3; a++) {
      double x = d->x[3 * i + a] + dt_si * d->v[3 * i + a];
      if (d->periodic[a]) {
        if (x < d->origin[a])
          x += d->size[a];
        else if (x >= d->origin[a] + d->size[a])
          x -= d->size[a];
      }
      d->x[3 * i + a] = x;
    }
  }
  /* the other owners' grains, moved; then every rank tests the same largest speed for the rebuild */
  if (sel && !ghost && sync_motion(d, err)) return -1;
  double vmax2 = 0.0;
  for (int i = 0; i < n; i++) {
    if (d->fixed[i] || (ghost && !sel[i])) continue;
    double v2 = dot3(d->v + 3 * i, d->v + 3 * i);
    if (v2 > vmax2) vmax2 = v2;
  }
  if (ghost) {
    /* the largest speed over the owners (a maximum: exact); and whether an owned grain left the r_max the
     * ghost reach allows it beyond its subdomain, then this sub-step gathers */
    double agree[2] = {vmax2, 0.0};
    for (int i = 0; i < n && agree[1] == 0.0; i++)
      if (sel[i] && !d->fixed[i] && !d->ranks.reaches(d->ranks.user, d->x + 3 * i, d->r_max, d->ranks.rank))
        agree[1] = 1.0;
    if (d->ranks.allreduce_max(d->ranks.user, agree, 2, err)) return -1;
    vmax2 = agree[0];
    const bool rebuild = 2.0 * (d->disp_accum + sqrt(vmax2) * dt_si) > d->skin || d->need_rebuild;
    /* a rebuild reads every grain: the Verlet list stays the same on every rank */
    const bool gathered = rebuild || agree[1] != 0.0;
    if (gathered ? sync_motion(d, err) : ghost_motion(d, err)) return -1;
    if (!gathered) d->ghost_steps++;
  }
  for (int w = 0; w < d->n_walls; w++)
    if (d->walls[w].active) d->walls[w].offset += dt_si * dot3(d->walls[w].velocity, d->walls[w].normal);
  d->disp_accum += sqrt(vmax2) * dt_si;
  if (2.0 * d->disp_accum > d->skin || d->need_rebuild) {
    if (rebuild_pairs(d, err)) return -1;
  }
  compute_forces_sel(d, dt_si, sel);
  kick(d, 0.5 * dt_si, external_force, external_torque, sel);
  if (sel && !ghost) {
    if (sync_state(d, err)) return -1;
    wall_sums(d);
  } else if (ghost && ghost_walls(d, err)) {
    return -1;
  }
  d->time += dt_si;
  d->steps++;
  d->dt_last = dt_si;
  servo_update(d, dt_si);
  if (sel && migrate) update_owners(d); /* a grain whose centre moved to another rank's cells is its now */
  return 0;
}

int msc_dem_step(msc_dem *d, double dt_si, const double *external_force, const double *external_torque,
                 msc_error *err) {
  return dem_step(d, dt_si, external_force, external_torque, true, err);
}

int msc_dem_advance(msc_dem *d, double dt_outer_si, int substeps, const double *external_force,
                    const double *external_torque, msc_error *err) {
  if (substeps < 1) return msc_error_set(err, "", "DEM: substeps must be >= 1 (got %d)", substeps);
  double h = dt_outer_si / substeps;
  for (int k = 0; k < substeps; k++)
    if (dem_step(d, h, external_force, external_torque, k == substeps - 1, err)) return -1;
  return 0;
}

/* ---- accessors and observables ---- */

int msc_dem_n_grains(const msc_dem *d) {
  return d->n;
}
int msc_dem_n_walls(const msc_dem *d) {
  return d->n_walls;
}
const double *msc_dem_positions(const msc_dem *d) {
  return d->x;
}
const double *msc_dem_velocities(const msc_dem *d) {
  return d->v;
}
const double *msc_dem_angular_velocities(const msc_dem *d) {
  return d->w;
}
const double *msc_dem_forces(const msc_dem *d) {
  return d->f;
}
const double *msc_dem_torques(const msc_dem *d) {
  return d->t;
}
const double *msc_dem_radii(const msc_dem *d) {
  return d->r;
}
double msc_dem_time(const msc_dem *d) {
  return d->time;
}
long msc_dem_steps(const msc_dem *d) {
  return d->steps;
}

double msc_dem_kinetic_energy(const msc_dem *d) {
  double e = 0.0;
  for (int i = 0; i < d->n; i++)
    e += 0.5 * d->m[i] * dot3(d->v + 3 * i, d->v + 3 * i) +
         0.5 * d->inertia[i] * dot3(d->w + 3 * i, d->w + 3 * i);
  return e;
}

double msc_dem_elastic_energy(const msc_dem *d) {
  double e = 0.0;
  for (int k = 0; k < d->n_pairs; k++)
    if (d->pairs[k].in_contact) e += d->pairs[k].energy;
  for (size_t k = 0; k < (size_t)d->n * (size_t)d->n_walls; k++)
    if (d->wc[k].in_contact) e += d->wc[k].energy;
  return e;
}

int msc_dem_n_contacts(const msc_dem *d) {
  int c = 0;
  for (int k = 0; k < d->n_pairs; k++) c += d->pairs[k].in_contact;
  for (size_t k = 0; k < (size_t)d->n * (size_t)d->n_walls; k++) c += d->wc[k].in_contact;
  return c;
}

double msc_dem_max_overlap(const msc_dem *d) {
  double m = 0.0;
  for (int k = 0; k < d->n_pairs; k++)
    if (d->pairs[k].in_contact && d->pairs[k].delta > m) m = d->pairs[k].delta;
  for (size_t k = 0; k < (size_t)d->n * (size_t)d->n_walls; k++)
    if (d->wc[k].in_contact && d->wc[k].delta > m) m = d->wc[k].delta;
  return m;
}

void msc_dem_stress(const msc_dem *d, double total[9], double contact[9]) {
  double lo[3], hi[3], c[3];
  double vol = msc_dem_sample_box(d, lo, hi);
  for (int a = 0; a < 3; a++) c[a] = 0.5 * (lo[a] + hi[a]);
  double st[9] = {0}, sc[9] = {0};
  for (int k = 0; k < d->n_pairs; k++) {
    const msc_dem_pair *p = &d->pairs[k];
    if (!p->in_contact) continue;
    /* f_AB (force on B = j from A = i) = -p->f; branch x_j - x_i */
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) sc[3 * a + b] += -p->f[a] * p->branch[b];
  }
  for (int i = 0; i < d->n; i++)
    for (int w = 0; w < d->n_walls; w++) {
      const msc_dem_wall_contact *wc = &d->wc[(size_t)i * d->n_walls + w];
      if (!wc->in_contact) continue;
      const double *nw = d->walls[w].normal;
      double xc[3];
      for (int a = 0; a < 3; a++) xc[a] = d->x[3 * i + a] - wc->s * nw[a] - c[a];
      for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
          sc[3 * a + b] += wc->s * wc->f[a] * nw[b];
          st[3 * a + b] -= wc->f[a] * xc[b];
        }
    }
  for (int k = 0; k < 9; k++) {
    if (total) total[k] = st[k] / vol;
    if (contact) contact[k] = sc[k] / vol;
  }
}

/* ---- state blob ---- */

#define MSC_DEM_MAGIC 0x314d454443534dULL /* "MSCDEM1" */

typedef struct blob_w {
  unsigned char *p;
  size_t n, cap;
  int fail;
} blob_w;

static void put(blob_w *b, const void *src, size_t n) {
  if (b->fail || n == 0) return; /* n == 0: src may be NULL (no walls, no contacts) */
  if (b->n + n > b->cap) {
    size_t cap = b->cap ? b->cap : 4096;
    while (cap < b->n + n) cap *= 2;
    unsigned char *q = realloc(b->p, cap);
    if (!q) {
      b->fail = 1;
      return;
    }
    b->p = q;
    b->cap = cap;
  }
  memcpy(b->p + b->n, src, n);
  b->n += n;
}

int msc_dem_save_state(const msc_dem *d, void **blob, size_t *size, msc_error *err) {
  blob_w b = {0};
  uint64_t magic = MSC_DEM_MAGIC;
  int32_t hdr[3] = {d->n, d->n_walls, d->n_pairs};
  put(&b, &magic, sizeof magic);
  put(&b, hdr, sizeof hdr);
  put(&b, &d->time, sizeof d->time);
  put(&b, &d->steps, sizeof d->steps);
  put(&b, &d->dt_last, sizeof d->dt_last);
  put(&b, &d->disp_accum, sizeof d->disp_accum);
  put(&b, &d->need_rebuild, sizeof d->need_rebuild);
  size_t n3 = (size_t)d->n * 3 * sizeof(double);
  put(&b, d->x, n3);
  put(&b, d->v, n3);
  put(&b, d->w, n3);
  put(&b, d->f, n3);
  put(&b, d->t, n3);
  put(&b, d->walls, (size_t)d->n_walls * sizeof *d->walls);
  put(&b, d->wc, (size_t)d->n * (size_t)d->n_walls * sizeof *d->wc);
  put(&b, d->pair_start, (size_t)(d->n + 1) * sizeof(int));
  put(&b, d->pairs, (size_t)d->n_pairs * sizeof *d->pairs);
  if (b.fail) {
    free(b.p);
    return msc_error_set(err, "", "DEM: out of memory (state blob)");
  }
  *blob = b.p;
  *size = b.n;
  return 0;
}

typedef struct blob_r {
  const unsigned char *p;
  size_t n, at;
  int fail;
} blob_r;

static void get(blob_r *b, void *dst, size_t n) {
  if (n == 0) return; /* dst may be NULL for an empty array */
  if (b->fail || b->at + n > b->n) {
    b->fail = 1;
    return;
  }
  memcpy(dst, b->p + b->at, n);
  b->at += n;
}

int msc_dem_load_state(msc_dem *d, const void *blob, size_t size, msc_error *err) {
  blob_r b = {blob, size, 0, 0};
  uint64_t magic = 0;
  int32_t hdr[3] = {0, 0, 0};
  get(&b, &magic, sizeof magic);
  get(&b, hdr, sizeof hdr);
  if (b.fail || magic != MSC_DEM_MAGIC) return msc_error_set(err, "", "DEM state: not a DEM state blob");
  if (hdr[0] != d->n || hdr[1] != d->n_walls)
    return msc_error_set(err, "", "DEM state: made for %d grains and %d walls, this DEM has %d and %d",
                         hdr[0], hdr[1], d->n, d->n_walls);
  if (hdr[2] < 0) return msc_error_set(err, "", "DEM state: corrupt pair count %d", hdr[2]);
  if (hdr[2] > d->cap_pairs) {
    msc_dem_pair *np = realloc(d->pairs, (size_t)hdr[2] * sizeof *np);
    if (!np) return msc_error_set(err, "", "DEM state: out of memory");
    d->pairs = np;
    d->cap_pairs = hdr[2];
  }
  get(&b, &d->time, sizeof d->time);
  get(&b, &d->steps, sizeof d->steps);
  get(&b, &d->dt_last, sizeof d->dt_last);
  get(&b, &d->disp_accum, sizeof d->disp_accum);
  get(&b, &d->need_rebuild, sizeof d->need_rebuild);
  size_t n3 = (size_t)d->n * 3 * sizeof(double);
  get(&b, d->x, n3);
  get(&b, d->v, n3);
  get(&b, d->w, n3);
  get(&b, d->f, n3);
  get(&b, d->t, n3);
  get(&b, d->walls, (size_t)d->n_walls * sizeof *d->walls);
  get(&b, d->wc, (size_t)d->n * (size_t)d->n_walls * sizeof *d->wc);
  get(&b, d->pair_start, (size_t)(d->n + 1) * sizeof(int));
  get(&b, d->pairs, (size_t)hdr[2] * sizeof *d->pairs);
  if (b.fail || b.at != b.n)
    return msc_error_set(err, "", "DEM state: truncated or oversized blob (%zu bytes)", size);
  d->n_pairs = hdr[2];
  bin_grains(d); /* the cell list is derived from positions */
  if (d->has_ranks) update_owners(d);
  return 0;
}
