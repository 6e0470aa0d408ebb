/* Solid map, boundary links and wall velocities (docs/model.md section 5). A cell is solid when its centre
 * (i + 1/2) lies inside a sphere (minimum image on periodic axes) or behind a plane (n.x < offset). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lbm/cpu_state.h"
#include "lbm/lattice.h"

static double min_image(const msc_lbm *b, int d, double dx) {
  return msc_lbm_min_image(b, d, dx); /* mpi: the whole lattice's period (cpu_state.h) */
}

void msc_lbm_wall_velocity(const msc_lbm *b, int owner, const double xb[3], double uw[3]) {
  uw[0] = uw[1] = uw[2] = 0.0;
  if (owner < 0) return;
  if (owner < b->n_spheres) {
    const msc_solid_sphere *s = &b->spheres[owner];
    double r[3];
    for (int d = 0; d < 3; d++) r[d] = min_image(b, d, xb[d] - s->center[d]);
    const double *w = s->angular_velocity;
    uw[0] = s->velocity[0] + w[1] * r[2] - w[2] * r[1];
    uw[1] = s->velocity[1] + w[2] * r[0] - w[0] * r[2];
    uw[2] = s->velocity[2] + w[0] * r[1] - w[1] * r[0];
  } else if (owner - b->n_spheres < b->n_planes) {
    const msc_solid_plane *p = &b->planes[owner - b->n_spheres];
    for (int d = 0; d < 3; d++) uw[d] = p->velocity[d];
  }
}

/* the plane behind which cell (x,y,z) lies (first in order), or -1 */
static int32_t plane_owner(const msc_lbm *b, int x, int y, int z) {
  const double xc[3] = {msc_lbm_pos(b, 0, x), msc_lbm_pos(b, 1, y), msc_lbm_pos(b, 2, z)}; /* mpi */
  for (int p = 0; p < b->n_planes; p++) {
    const msc_solid_plane *pl = &b->planes[p];
    const double nx = pl->normal[0] * xc[0] + pl->normal[1] * xc[1] + pl->normal[2] * xc[2];
    if (nx < pl->offset) return b->n_spheres + p;
  }
  return -1;
}

/* mpi (issue 10): the first index of this lattice whose cell is whole-lattice cell k along axis d
 * (cpu_state.h origin, geo_period); the next ones follow every geo_period cells (a window may hold a
 * periodic plane twice). One rank: wrap(k) on periodic axes, k on wall axes. */
static int local_first(const msc_lbm *b, int d, int k) {
  const int p = b->geo_period[d];
  int l = k - b->origin[d];
  if (p > 0) {
    l %= p;
    if (l < 0) l += p;
  }
  return l;
}

/* the local plane that holds the lowest whole-lattice plane (the first of them): 0 unless this lattice is a
 * window across the periodic seam of z (mpi) */
static int seam_plane(const msc_lbm *b) {
  if (b->geo_period[2] <= 0) return 0;
  int best = 0;
  for (int z = 1; z < b->nz; z++)
    if (msc_lbm_pos(b, 2, z) < msc_lbm_pos(b, 2, best)) best = z;
  return best;
}

/* Marks the cells whose centre lies inside sphere s (minimum image), looping over its bounding box only.
 * Called for s = ns-1 down to 0 after the planes, so a cell gets the lowest-index sphere that holds it, and
 * spheres win over planes: the same owner as testing every sphere, then every plane, at every cell. The box
 * is in whole-lattice cells (mpi: a window of it maps them back with local_first). */
static void stamp_sphere(msc_lbm *b, int s) {
  const msc_solid_sphere *sp = &b->spheres[s];
  const int n[3] = {b->nx, b->ny, b->nz};
  int lo[3], hi[3], step[3];
  for (int d = 0; d < 3; d++) {
    lo[d] = (int)floor(sp->center[d] - sp->radius - 0.5);
    hi[d] = (int)ceil(sp->center[d] + sp->radius - 0.5);
    const int p = b->geo_period[d];
    step[d] = p > 0 ? p : n[d];
    if (p == 0) {
      if (lo[d] < b->origin[d]) lo[d] = b->origin[d];
      if (hi[d] > b->origin[d] + n[d] - 1) hi[d] = b->origin[d] + n[d] - 1;
    } else if (hi[d] - lo[d] + 1 > p) {
      lo[d] = 0, hi[d] = p - 1;
    }
  }
  const double r2 = sp->radius * sp->radius;
  for (int k = lo[2]; k <= hi[2]; k++)
    for (int z = local_first(b, 2, k); z < n[2]; z += step[2]) {
      const double dz = min_image(b, 2, msc_lbm_pos(b, 2, z) - sp->center[2]);
      for (int j = lo[1]; j <= hi[1]; j++)
        for (int y = local_first(b, 1, j); y < n[1]; y += step[1]) {
          const double dy = min_image(b, 1, msc_lbm_pos(b, 1, y) - sp->center[1]);
          for (int i = lo[0]; i <= hi[0]; i++)
            for (int x = local_first(b, 0, i); x < n[0]; x += step[0]) {
              const double dx = min_image(b, 0, msc_lbm_pos(b, 0, x) - sp->center[0]);
              /* same sum order as before (x, y, z) so the test is bit-identical */
              double rr = 0;
              rr += dx * dx;
              rr += dy * dy;
              rr += dz * dz;
              if (rr < r2) b->owner[msc_lbm_idx(b, x, y, z)] = s;
            }
        }
    }
}

/* neighbour of (x,y,z) along e, or -1 beyond a wall face */
static long neighbour(const msc_lbm *b, int x, int y, int z, const int e[3]) {
  const int sx = b->nbr[0][3 * x + 1 + e[0]], sy = b->nbr[1][3 * y + 1 + e[1]],
            sz = b->nbr[2][3 * z + 1 + e[2]];
  if (sx < 0 || sy < 0 || sz < 0) return -1;
  return (long)msc_lbm_idx(b, sx, sy, sz);
}

/* phase content of cell c: the post-collision populations h[cur] that the next step streams out, the quantity
 * the pull scheme conserves (bounce-back of h carries no wall correction) */
static double phase_content(const msc_lbm *b, size_t c) {
  double m = 0;
  for (int a = 0; a < b->qp; a++) m += b->h[b->cur][(size_t)a * b->n + c];
  return m;
}

/* adds dm of phase content to fluid cell c, spread over its populations by the lattice weights */
static void add_phase_content(msc_lbm *b, const msc_velset *vp, size_t c, double dm) {
  for (int a = 0; a < vp->q; a++) b->h[b->cur][(size_t)a * b->n + c] += vp->w[a] * dm;
}

/* Newly uncovered cells (moving solids) get phi averaged over the fluid neighbours' phase content,
 * equilibrium h and g at the neighbours' mean p* and the wall velocity (docs/model.md section 5.3). The phase
 * content is taken from those neighbours (each gives 1/cnt of its own, so the sum of phi is unchanged and no
 * population turns negative). */
static void refill(msc_lbm *b, const uint8_t *old_kind, int x, int y, int z, int32_t old_owner) {
  const size_t c = msc_lbm_idx(b, x, y, z), n = b->n;
  double phi_sum = 0, p_sum = 0;
  long donor[18];
  int cnt = 0;
  for (int a = 1; a < 19; a++) {
    const long s = neighbour(b, x, y, z, msc_e19[a]);
    if (s < 0 || old_kind[s] == MSC_CELL_SOLID || b->kind[s] == MSC_CELL_SOLID) continue;
    double pst = 0;
    for (int q = 0; q < b->q; q++) pst += b->g[b->cur][(size_t)q * n + (size_t)s];
    p_sum += pst;
    if (b->two_phase) phi_sum += phase_content(b, (size_t)s);
    donor[cnt++] = s;
  }
  const double phi = cnt ? phi_sum / cnt : 0.0, pst = cnt ? p_sum / cnt : 0.0;
  const double xc[3] = {msc_lbm_pos(b, 0, x), msc_lbm_pos(b, 1, y), msc_lbm_pos(b, 2, z)}; /* mpi */
  double uw[3];
  msc_lbm_wall_velocity(b, old_owner, xc, uw);
  msc_velset v;
  msc_velset_get(b->lat.lattice, &v);
  const double uu = uw[0] * uw[0] + uw[1] * uw[1] + uw[2] * uw[2];
  for (int a = 0; a < v.q; a++) {
    const double eu = v.e[a][0] * uw[0] + v.e[a][1] * uw[1] + v.e[a][2] * uw[2];
    b->g[b->cur][(size_t)a * n + c] = v.w[a] * (pst + 3.0 * eu + 4.5 * eu * eu - 1.5 * uu);
  }
  if (b->two_phase) {
    msc_velset vp;
    msc_velset_get(b->lat.phase_lattice, &vp);
    for (int a = 0; a < vp.q; a++) {
      const double eu = vp.e[a][0] * uw[0] + vp.e[a][1] * uw[1] + vp.e[a][2] * uw[2];
      b->h[b->cur][(size_t)a * n + c] = vp.w[a] * phi * (1.0 + eu / vp.cs2);
    }
    b->phi[msc_lbm_pad(b, x, y, z)] = phi;
    const double keep = cnt ? 1.0 - 1.0 / cnt : 1.0;
    for (int k = 0; k < cnt; k++)
      for (int a = 0; a < vp.q; a++) b->h[b->cur][(size_t)a * n + (size_t)donor[k]] *= keep;
  }
}

/* A newly covered cell hands its phase content to its fluid neighbours, so the sum of phi over the fluid is
 * unchanged when a grain moves (docs/model.md section 5.3): each neighbour takes what it has room for below
 * phi = 1 (shares in proportion to that room). Returns what is left (all of it when no neighbour is fluid);
 * the caller spreads it over the interface. Why not equal shares: a grain moving into the liquid covered
 * cells of phi ~ 1 whose neighbours were full, each took m/cnt ~ 0.2 and phi peaked at 1.14 (over the
 * run's guard 1.1) in a wet assembly (docs/stability.md Owed 16). */
static double book_covered(msc_lbm *b, const msc_velset *vp, int x, int y, int z) {
  const size_t c = msc_lbm_idx(b, x, y, z);
  const double m = phase_content(b, c);
  long to[18];
  double room[18], room_sum = 0;
  int cnt = 0;
  for (int a = 1; a < 19; a++) {
    const long s = neighbour(b, x, y, z, msc_e19[a]);
    if (s < 0 || b->kind[s] == MSC_CELL_SOLID) continue;
    room[cnt] = fmax(0.0, 1.0 - phase_content(b, (size_t)s));
    room_sum += room[cnt];
    to[cnt++] = s;
  }
  if (cnt == 0 || m <= 0.0) {
    /* nothing to fill (or a slightly negative content): equal shares, as the sum must be kept */
    for (int k = 0; k < cnt; k++) add_phase_content(b, vp, (size_t)to[k], m / cnt);
    return cnt ? 0.0 : m;
  }
  const double give = fmin(m, room_sum);
  if (give > 0.0)
    for (int k = 0; k < cnt; k++) add_phase_content(b, vp, (size_t)to[k], give * room[k] / room_sum);
  return m - give;
}

/* Spreads phase content dm_total over the fluid in proportion to phi (1 - phi) (the interface band, so the
 * liquid a grain displaced moves the interfaces, as in docs/model.md section 8), over all fluid cells in
 * equal shares when there is no interface. Split at its sums (over planes, z-major: the order of a loop over
 * the cell index), so that a chain over ranks adds them as one rank does (docs/stability.md item 19). */
void msc_lbm_spread_sums(const msc_lbm *b, int z_lo, int z_hi, double *wsum, double *fluid) {
  double w = *wsum, f = *fluid;
  for (int z = z_lo; z < z_hi; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        if (b->kind[c] == MSC_CELL_SOLID) continue;
        const double p = fmin(fmax(phase_content(b, c), 0.0), 1.0);
        w += p * (1.0 - p);
        f += 1;
      }
  *wsum = w;
  *fluid = f;
}

void msc_lbm_spread_apply(msc_lbm *b, int z_lo, int z_hi, double dm_total, double wsum, double fluid) {
  if (fluid <= 0) return;
  msc_velset vp;
  msc_velset_get(b->lat.phase_lattice, &vp);
  for (int z = z_lo; z < z_hi; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        if (b->kind[c] == MSC_CELL_SOLID) continue;
        const double p = fmin(fmax(phase_content(b, c), 0.0), 1.0);
        const double share = wsum > 1e-12 ? p * (1.0 - p) / wsum : 1.0 / fluid;
        add_phase_content(b, &vp, c, dm_total * share);
      }
}

bool msc_lbm_book_planes(msc_lbm *b, const uint8_t *old_kind, int z_lo, int z_hi, double *stranded) {
  msc_velset vp;
  msc_velset_get(b->lat.phase_lattice, &vp);
  bool booked = false;
  double left = *stranded;
  for (int z = z_lo; z < z_hi; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        if (old_kind[c] != MSC_CELL_SOLID && b->kind[c] == MSC_CELL_SOLID) {
          left += book_covered(b, &vp, x, y, z);
          booked = true;
        }
      }
  *stranded = left;
  return booked;
}

int msc_lbm_build_solids(msc_lbm *b, const msc_solids *solids, msc_error *err) {
  b->booking_pending = false;
  const int ns = solids ? solids->n_spheres : 0, np = solids ? solids->n_planes : 0;
  for (int d = 0; d < 3; d++)
    for (int s = 0; s < 2; s++)
      b->face_cos[d][s] = solids ? cos(solids->face_contact_angle_deg[d][s] * M_PI / 180.0) : 0.0;
  if (!b->plan.solids) {
    if (ns || np)
      return msc_error_set(err, "", "the plan has no solids but %d spheres and %d planes were given", ns, np);
    return b->plan.wetting ? msc_lbm_build_ghosts(b, err) : 0;
  }
  if (ns != b->n_spheres) {
    free(b->spheres);
    b->spheres = ns ? calloc((size_t)ns, sizeof *b->spheres) : NULL;
    if (ns && !b->spheres) return msc_error_set(err, "", "out of memory for %d spheres", ns);
    b->n_spheres = ns;
    free(b->link_start);
    b->link_start = calloc((size_t)ns + 1, sizeof *b->link_start);
    if (!b->link_start) return msc_error_set(err, "", "out of memory for boundary links");
  }
  if (ns) memcpy(b->spheres, solids->spheres, (size_t)ns * sizeof *b->spheres);
  if (np != b->n_planes) {
    free(b->planes);
    b->planes = np ? calloc((size_t)np, sizeof *b->planes) : NULL;
    if (np && !b->planes) return msc_error_set(err, "", "out of memory for %d planes", np);
    b->n_planes = np;
  }
  if (np) memcpy(b->planes, solids->planes, (size_t)np * sizeof *b->planes);

  const size_t n = b->n;
  uint8_t *old_kind = NULL;
  int32_t *old_owner = NULL;
  const bool had_map = b->step > 0 || b->phi_fresh;
  if (had_map) {
    old_kind = malloc(n);
    old_owner = malloc(n * sizeof *old_owner);
    if (!old_kind || !old_owner) {
      free(old_kind);
      free(old_owner);
      return msc_error_set(err, "", "out of memory for the previous solid map");
    }
    memcpy(old_kind, b->kind, n);
    memcpy(old_owner, b->owner, n * sizeof *old_owner);
  }
  const int nx = b->nx, ny = b->ny, nz = b->nz;
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) b->owner[msc_lbm_idx(b, x, y, z)] = plane_owner(b, x, y, z);
  for (int s = ns - 1; s >= 0; s--) stamp_sphere(b, s);
#pragma omp parallel for schedule(static)
  for (size_t c = 0; c < n; c++) b->kind[c] = b->owner[c] >= 0 ? MSC_CELL_SOLID : MSC_CELL_FLUID;
    /* fluid cells with a solid among the 26 neighbours take the boundary-aware path */
#pragma omp parallel for collapse(2) schedule(static)
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        if (b->kind[c] == MSC_CELL_SOLID) continue;
        for (int a = 1; a < 27; a++) {
          const long s = neighbour(b, x, y, z, msc_e27[a]);
          if (s >= 0 && b->owner[s] >= 0) {
            b->kind[c] = MSC_CELL_FLUID_NEAR_SOLID;
            break;
          }
        }
      }
  if (had_map) {
    bool changed = false;
    /* a refill takes phase content from its donors, so the refills' order matters: it is z-major over the
     * whole lattice. A window across the periodic seam (mpi, docs/stability.md item 19) holds the last
     * planes of the whole lattice before its first ones: it starts at its lowest whole-lattice plane and
     * wraps. One lattice (and a window off the seam) starts at 0. */
    const int z_first = seam_plane(b);
    for (int zi = 0; zi < nz; zi++) {
      const int z = (z_first + zi) % nz;
      for (int y = 0; y < ny; y++)
        for (int x = 0; x < nx; x++) {
          const size_t c = msc_lbm_idx(b, x, y, z);
          if (old_kind[c] == MSC_CELL_SOLID && b->kind[c] != MSC_CELL_SOLID) {
            refill(b, old_kind, x, y, z, old_owner[c]);
            changed = true;
          }
        }
    }
    if (b->two_phase && b->booking_old_kind) {
      /* a window of a decomposition: its owner books the covered cells in a chain over the ranks */
      memcpy(b->booking_old_kind, old_kind, n);
      b->booking_pending = true;
    } else if (b->two_phase) {
      double stranded = 0;
      if (msc_lbm_book_planes(b, old_kind, 0, nz, &stranded)) changed = true;
      /* what the neighbours had no room for, or a covered cell with no fluid neighbour (a pore closed in one
       * step): to the interfaces */
      if (stranded != 0.0) {
        double wsum = 0, fluid = 0;
        msc_lbm_spread_sums(b, 0, nz, &wsum, &fluid);
        msc_lbm_spread_apply(b, 0, nz, stranded, wsum, fluid);
      }
    }
    /* phi is gathered again with the new map, so the next collision sees the booked contents */
    if (changed) b->phi_fresh = false;
    free(old_kind);
    free(old_owner);
  }

  /* boundary links into spheres, for the force reduction (forces.c) */
  msc_velset v;
  msc_velset_get(b->lat.lattice, &v);
  size_t count = 0;
  for (int pass = 0; pass < 2; pass++) {
    if (pass == 1) {
      free(b->links);
      b->links = count ? malloc(count * sizeof *b->links) : NULL;
      if (count && !b->links) return msc_error_set(err, "", "out of memory for %zu boundary links", count);
      size_t acc = 0;
      for (int s = 0; s < ns; s++) {
        const size_t k = b->link_start[s + 1];
        b->link_start[s] = acc;
        acc += k;
      }
      b->link_start[ns] = acc;
      for (int s = ns - 1; s >= 0; s--) b->link_start[s + 1] = b->link_start[s]; /* reused as fill cursors */
    } else {
      for (int s = 0; s <= ns; s++) b->link_start[s] = 0;
    }
    for (int z = 0; z < nz; z++)
      for (int y = 0; y < ny; y++)
        for (int x = 0; x < nx; x++) {
          const size_t c = msc_lbm_idx(b, x, y, z);
          if (b->kind[c] != MSC_CELL_FLUID_NEAR_SOLID) continue;
          for (int a = 1; a < v.q; a++) {
            const long s = neighbour(b, x, y, z, v.e[a]);
            if (s < 0 || b->owner[s] < 0 || b->owner[s] >= ns) continue;
            const int o = b->owner[s];
            if (pass == 0) {
              b->link_start[o + 1]++;
              count++;
            } else {
              b->links[b->link_start[o + 1]++] = (msc_link){c, a};
            }
          }
        }
  }
  if (ns == 0) b->link_start[0] = 0;
  return b->plan.wetting ? msc_lbm_build_ghosts(b, err) : 0;
}
