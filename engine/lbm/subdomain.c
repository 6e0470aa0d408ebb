/* Helpers for a CPU backend that is one rank's window of a z-slab decomposition (subdomain.h). The loops
 * repeat those of backend_cpu.c (cpu_reduce, cpu_init_fields) and volume.c over a range of planes, in the
 * same z-major order, so that a chain over the ranks gives the single-rank sums bit for bit. */
#include "lbm/subdomain.h"

#include <math.h>

#include "lbm/cpu_state.h"
#include "lbm/lattice.h"

double *msc_lbm_sub_dist(msc_backend *b, int which, int *q, size_t *cells) {
  *cells = b->n;
  if (which == 0) {
    *q = b->q;
    return b->g[b->cur];
  }
  *q = b->two_phase ? b->qp : 0;
  return b->two_phase ? b->h[b->cur] : NULL;
}

size_t msc_lbm_sub_plane(const msc_backend *b) {
  return (size_t)b->nx * (size_t)b->ny;
}

void msc_lbm_sub_set_window(msc_backend *b, int origin_z, int period_z) {
  b->origin[2] = origin_z;
  b->geo_period[2] = period_z;
}

void msc_lbm_sub_touch(msc_backend *b) {
  b->phi_fresh = false;
}

double *msc_lbm_sub_phi(msc_backend *b) {
  return b->phi;
}

bool msc_lbm_sub_phi_fresh(const msc_backend *b) {
  return b->two_phase && b->phi_fresh;
}

static bool solid_at(const msc_lbm *b, size_t c) {
  return b->kind && b->kind[c] == MSC_CELL_SOLID;
}

void msc_lbm_sub_phi_sum(const msc_backend *b, int z_lo, int z_hi, double *phisum, double *cells) {
  double s = *phisum, n = *cells;
  for (int z = z_lo; z < z_hi; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++) {
        if (solid_at(b, msc_lbm_idx(b, x, y, z))) continue;
        if (b->two_phase) s += b->phi[msc_lbm_pad(b, x, y, z)];
        n += 1;
      }
  *phisum = s;
  *cells = n;
}

void msc_lbm_sub_set_rho_ref(msc_backend *b, double phisum, double cells) {
  if (!b->two_phase)
    b->rho_ref = b->lat.rho_liquid_lat;
  else
    b->rho_ref = cells > 0 ? msc_lbm_rho(b, phisum / cells) : b->lat.rho_liquid_lat;
}

void msc_lbm_sub_phi_update(msc_backend *b) {
  msc_lbm_phi_update(b);
}

void msc_lbm_sub_band(const msc_backend *b, int z_lo, int z_hi, const uint8_t *mask, double *band) {
  const double fw = 4.0 / b->lat.width_lat;
  double s = *band;
  size_t o = 0;
  for (int z = z_lo; z < z_hi; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++, o++) {
        if (solid_at(b, msc_lbm_idx(b, x, y, z)) || (mask && !mask[o])) continue;
        const double p = fmin(fmax(b->phi[msc_lbm_pad(b, x, y, z)], 0.0), 1.0);
        s += fw * p * (1 - p);
      }
  *band = s;
}

void msc_lbm_sub_apply_volume(msc_backend *b, int z_lo, int z_hi, const uint8_t *mask, double A,
                              double *added) {
  msc_velset vp;
  msc_velset_get(b->lat.phase_lattice, &vp);
  const double fw = 4.0 / b->lat.width_lat;
  /* the equilibrium profile shifted by A cells (docs/model.md section 8); |4A/W| <= 50 keeps k finite */
  const double k = exp(fmin(fmax(A * fw, -50.0), 50.0));
  const size_t n = b->n;
  double s = *added;
  size_t o = 0;
  for (int z = z_lo; z < z_hi; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++, o++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        if (solid_at(b, c) || (mask && !mask[o])) continue;
        double *ph = &b->phi[msc_lbm_pad(b, x, y, z)];
        const double p = fmin(fmax(*ph, 0.0), 1.0);
        const double target = p * k / (1.0 - p + p * k);
        const double d = target - *ph;
        if (d == 0.0) continue;
        for (int a = 0; a < vp.q; a++) b->h[b->cur][(size_t)a * n + c] += vp.w[a] * d;
        *ph = target;
        s += d;
      }
  *added = s;
}

void msc_lbm_sub_defer_booking(msc_backend *b, uint8_t *old_kind) {
  b->booking_old_kind = old_kind;
}

bool msc_lbm_sub_booking_pending(const msc_backend *b) {
  return b->booking_pending;
}

bool msc_lbm_sub_book(msc_backend *b, int z_lo, int z_hi, double *stranded) {
  if (!b->booking_pending || !b->booking_old_kind) return false;
  const bool booked = msc_lbm_book_planes(b, b->booking_old_kind, z_lo, z_hi, stranded);
  if (booked) b->phi_fresh = false;
  return booked;
}

void msc_lbm_sub_book_done(msc_backend *b) {
  b->booking_pending = false;
}

void msc_lbm_sub_spread_sums(const msc_backend *b, int z_lo, int z_hi, double *wsum, double *fluid) {
  msc_lbm_spread_sums(b, z_lo, z_hi, wsum, fluid);
}

void msc_lbm_sub_spread_apply(msc_backend *b, int z_lo, int z_hi, double dm_total, double wsum,
                              double fluid) {
  msc_lbm_spread_apply(b, z_lo, z_hi, dm_total, wsum, fluid);
  b->phi_fresh = false;
}

void msc_lbm_sub_reduce_start(msc_reduction *out) {
  out->volume_liquid = 0;
  out->volume_fluid = 0;
  out->volume_fluid_region = 0; /* the region (region_lo, region_hi) is the caller's, kept */
  out->max_speed = 0;
  out->kinetic_energy = 0;
  out->kinetic_energy_liquid = 0;
  out->phi_min = INFINITY;
  out->phi_max = -INFINITY;
  out->finite = true;
}

void msc_lbm_sub_reduce_cells(msc_backend *b, int z_lo, int z_hi, msc_reduction *out) {
  double vol = out->volume_liquid, cells = out->volume_fluid, cells_region = out->volume_fluid_region,
         vmax = out->max_speed, ke = out->kinetic_energy, kel = out->kinetic_energy_liquid,
         pmin = out->phi_min, pmax = out->phi_max;
  bool finite = out->finite;
  for (int z = z_lo; z < z_hi; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        if (solid_at(b, c)) continue;
        double pstar, u[3];
        msc_lbm_cell_macro(b, c, x, y, z, &pstar, u, NULL);
        const double ph = b->two_phase ? b->phi[msc_lbm_pad(b, x, y, z)] : 1.0;
        const double u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        if (!isfinite(ph) || !isfinite(u2) || !isfinite(pstar)) finite = false;
        const double rho = b->two_phase ? msc_lbm_rho(b, ph) : b->lat.rho_liquid_lat;
        vol += ph;
        cells += 1;
        cells_region += msc_lbm_region_weight(b, out, x, y, z);
        ke += 0.5 * rho * u2;
        kel += 0.5 * rho * u2 * fmin(fmax(ph, 0.0), 1.0);
        vmax = fmax(vmax, sqrt(u2));
        pmin = fmin(pmin, ph);
        pmax = fmax(pmax, ph);
      }
  out->volume_liquid = vol;
  out->volume_fluid = cells;
  out->volume_fluid_region = cells_region;
  out->max_speed = vmax;
  out->kinetic_energy = ke;
  out->kinetic_energy_liquid = kel;
  out->phi_min = pmin;
  out->phi_max = pmax;
  out->finite = finite;
}

void msc_lbm_sub_forces(msc_backend *b, msc_reduction *out) {
  msc_lbm_sphere_forces(b, out);
}

void msc_lbm_sub_keep_links(msc_backend *b, int z_lo, int z_hi) {
  if (!b->links || !b->link_start) return;
  const size_t lo = (size_t)z_lo * msc_lbm_sub_plane(b), hi = (size_t)z_hi * msc_lbm_sub_plane(b);
  size_t w = 0;
  for (int s = 0; s < b->n_spheres; s++) {
    const size_t start = b->link_start[s], end = b->link_start[s + 1];
    b->link_start[s] = w;
    for (size_t k = start; k < end; k++)
      if (b->links[k].cell >= lo && b->links[k].cell < hi) b->links[w++] = b->links[k];
  }
  b->link_start[b->n_spheres] = w;
}

/* ---- the step split at its exchanges ---- */

void msc_lbm_sub_gather(msc_backend *b, int z_lo, int z_hi) {
  msc_lbm_gather_phi_planes(b, z_lo, z_hi);
}

void msc_lbm_sub_fill_ghosts(msc_backend *b) {
  if (b->two_phase) msc_lbm_fill_ghosts(b);
}

void msc_lbm_sub_set_phi_fresh(msc_backend *b) {
  if (b->two_phase) b->phi_fresh = true;
}

void msc_lbm_sub_sweep(msc_backend *b, int z_lo, int z_hi) {
  if (z_hi > z_lo) msc_lbm_sweep_planes(b, z_lo, z_hi);
}

void msc_lbm_sub_flip(msc_backend *b) { /* as the end of msc_lbm_step_once */
  b->cur = 1 - b->cur;
  b->phi_fresh = false;
  b->step++;
}

long msc_lbm_sub_step(const msc_backend *b) {
  return b->step;
}

int msc_lbm_sub_pops_ez(const msc_backend *b, int which, int ez, int *list) {
  if (which == 1 && !b->two_phase) return 0;
  msc_velset v;
  msc_velset_get(which == 0 ? b->lat.lattice : b->lat.phase_lattice, &v);
  int n = 0;
  for (int a = 0; a < v.q; a++)
    if (v.e[a][2] == ez) list[n++] = a;
  return n;
}

/* plane of a padded phi index (plane z is stored at z + 1) */
static int pad_plane(const msc_lbm *b, size_t pad) {
  return (int)(pad / b->spy) - 1;
}

void msc_lbm_sub_ghost_reach(const msc_backend *b, int z_lo, int z_hi, int layers, int *below, int *above) {
  int lo = 0, hi = 0;
  for (size_t i = 0; b->two_phase && i < b->n_ghosts; i++) {
    const msc_ghost *gh = &b->ghosts[i];
    const int zg = pad_plane(b, gh->pad);
    if (zg < z_lo - layers || zg >= z_hi + layers) continue;
    for (int m = 0; m < gh->n_corners; m++) {
      const int zc = pad_plane(b, gh->corner[m]);
      if (zc < z_lo && z_lo - zc > lo) lo = z_lo - zc;
      if (zc >= z_hi && zc - z_hi + 1 > hi) hi = zc - z_hi + 1;
    }
  }
  *below = lo;
  *above = hi;
}

void msc_lbm_sub_local_planes(const msc_backend *b, int z_lo, int z_hi, int *f_lo, int *f_hi) {
  int lo = z_lo, hi = z_hi;
  for (size_t i = 0; b->two_phase && i < b->n_ghosts; i++) {
    const msc_ghost *gh = &b->ghosts[i];
    const int zg = pad_plane(b, gh->pad);
    if (zg < z_lo || zg >= z_hi) continue;
    for (int m = 0; m < gh->n_corners; m++) {
      const int zc = pad_plane(b, gh->corner[m]);
      if (zc < z_lo && zg + 1 > lo) lo = zg + 1;
      if (zc >= z_hi && zg < hi) hi = zg;
    }
  }
  *f_lo = lo;
  *f_hi = hi > lo ? hi : lo;
}
