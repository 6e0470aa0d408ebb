/* Wetting by the geometric contact-angle condition through ghost phi (docs/model.md section 6).
 * Along the wall normal n_w (out of the solid) a tanh profile satisfies n_w.grad(phi) = -cos(theta) 4/W
 * phi (1 - phi) exactly when logit(phi) falls linearly at the rate cos(theta) 4/W; so a solid cell at x_s
 * takes phi_s = logistic(logit(phi_f) + d cos(theta) 4/W), where phi_f is phi interpolated (fluid cells only)
 * at the probe x_s + d n_w in the fluid. */
#include <math.h>
#include <stdlib.h>

#include "lbm/cpu_state.h"
#include "lbm/lattice.h"

/* distance of the probe beyond the surface, cells; measured in docs/model.md section 6.2 */
#ifndef MSC_WETTING_PROBE_BEYOND
#define MSC_WETTING_PROBE_BEYOND 0.0
#endif

static double logit_clamped(double p) {
  p = fmin(fmax(p, 1e-6), 1.0 - 1e-6);
  return log(p / (1.0 - p));
}

static double logistic(double s) {
  return 1.0 / (1.0 + exp(-s));
}

static int wrap_axis(const msc_lbm *b, int d, int i) {
  const int nd = d == 0 ? b->nx : d == 1 ? b->ny : b->nz;
  if (i >= 0 && i < nd) return i;
  if (b->lat.boundary[d] != MSC_BOUNDARY_PERIODIC) return -1;
  i %= nd;
  return i < 0 ? i + nd : i;
}

static bool is_fluid(const msc_lbm *b, int x, int y, int z) {
  return !b->kind || b->kind[msc_lbm_idx(b, x, y, z)] != MSC_CELL_SOLID;
}

/* wall normal (out of the solid), distance from the cell centre to the surface and cos(theta) */
static void solid_geometry(const msc_lbm *b, int owner, const double xc[3], double nw[3], double *depth,
                           double *cos_theta) {
  if (owner < b->n_spheres) {
    const msc_solid_sphere *s = &b->spheres[owner];
    double r[3], rn = 0;
    for (int d = 0; d < 3; d++) {
      r[d] = msc_lbm_min_image(b, d, xc[d] - s->center[d]); /* mpi: the whole lattice's period */
      rn += r[d] * r[d];
    }
    rn = sqrt(rn);
    if (rn < 1e-9) {
      nw[0] = 0, nw[1] = 0, nw[2] = 1;
    } else {
      for (int d = 0; d < 3; d++) nw[d] = r[d] / rn;
    }
    *depth = s->radius - rn;
    *cos_theta = cos(s->contact_angle_deg * M_PI / 180.0);
  } else {
    const msc_solid_plane *p = &b->planes[owner - b->n_spheres];
    for (int d = 0; d < 3; d++) nw[d] = p->normal[d];
    *depth = p->offset - (nw[0] * xc[0] + nw[1] * xc[1] + nw[2] * xc[2]);
    *cos_theta = cos(p->contact_angle_deg * M_PI / 180.0);
  }
}

int msc_lbm_build_ghosts(msc_lbm *b, msc_error *err) {
  free(b->ghosts);
  b->ghosts = NULL;
  b->n_ghosts = 0;
  if (!b->kind) return 0;
  const int nx = b->nx, ny = b->ny, nz = b->nz;
  size_t cap = 0;
  for (int pass = 0; pass < 2; pass++) {
    if (pass == 1) {
      if (!cap) return 0;
      b->ghosts = calloc(cap, sizeof *b->ghosts);
      if (!b->ghosts) return msc_error_set(err, "", "out of memory for %zu wetting ghosts", cap);
    }
    size_t k = 0;
    for (int z = 0; z < nz; z++)
      for (int y = 0; y < ny; y++)
        for (int x = 0; x < nx; x++) {
          const size_t c = msc_lbm_idx(b, x, y, z);
          if (b->kind[c] != MSC_CELL_SOLID) continue;
          bool next_to_fluid = false;
          for (int a = 1; a < 27 && !next_to_fluid; a++) {
            const int sx = wrap_axis(b, 0, x + msc_e27[a][0]), sy = wrap_axis(b, 1, y + msc_e27[a][1]),
                      sz = wrap_axis(b, 2, z + msc_e27[a][2]);
            if (sx >= 0 && sy >= 0 && sz >= 0 && is_fluid(b, sx, sy, sz)) next_to_fluid = true;
          }
          if (!next_to_fluid) continue;
          if (pass == 0) {
            cap++;
            continue;
          }
          msc_ghost *gh = &b->ghosts[k++];
          /* mpi: whole-lattice coordinates; corner indices go back to this lattice relative to (x, y, z) */
          const double xc[3] = {msc_lbm_pos(b, 0, x), msc_lbm_pos(b, 1, y), msc_lbm_pos(b, 2, z)};
          const int rel[3] = {x - (int)floor(xc[0]), y - (int)floor(xc[1]), z - (int)floor(xc[2])};
          double nw[3], depth, cth;
          solid_geometry(b, b->owner[c], xc, nw, &depth, &cth);
          double dist = fmax(depth, 0.0) + MSC_WETTING_PROBE_BEYOND;
          const double xp[3] = {xc[0] + dist * nw[0], xc[1] + dist * nw[1], xc[2] + dist * nw[2]};
          int i0[3];
          double f[3];
          for (int d = 0; d < 3; d++) {
            const double xi = xp[d] - 0.5;
            i0[d] = (int)floor(xi);
            f[d] = xi - i0[d];
          }
          double wsum = 0, corner_dist[8];
          bool fallback = false;
          gh->n_corners = 0;
          for (int m = 0; m < 8; m++) {
            const int o[3] = {m & 1, (m >> 1) & 1, (m >> 2) & 1};
            const int cx = wrap_axis(b, 0, i0[0] + o[0] + rel[0]),
                      cy = wrap_axis(b, 1, i0[1] + o[1] + rel[1]),
                      cz = wrap_axis(b, 2, i0[2] + o[2] + rel[2]);
            if (cx < 0 || cy < 0 || cz < 0 || !is_fluid(b, cx, cy, cz)) continue;
            const double w = (o[0] ? f[0] : 1 - f[0]) * (o[1] ? f[1] : 1 - f[1]) * (o[2] ? f[2] : 1 - f[2]);
            if (w <= 1e-12) continue;
            gh->corner[gh->n_corners] = msc_lbm_pad(b, cx, cy, cz);
            gh->weight[gh->n_corners] = w;
            corner_dist[gh->n_corners] = (i0[0] + o[0] + 0.5 - xc[0]) * nw[0] +
                                         (i0[1] + o[1] + 0.5 - xc[1]) * nw[1] +
                                         (i0[2] + o[2] + 0.5 - xc[2]) * nw[2];
            gh->n_corners++;
            wsum += w;
          }
          if (gh->n_corners == 0) {
            /* no fluid corner around the probe: take the fluid neighbour best aligned with the normal */
            double best = -2;
            for (int a = 1; a < 27; a++) {
              const int sx = wrap_axis(b, 0, x + msc_e27[a][0]), sy = wrap_axis(b, 1, y + msc_e27[a][1]),
                        sz = wrap_axis(b, 2, z + msc_e27[a][2]);
              if (sx < 0 || sy < 0 || sz < 0 || !is_fluid(b, sx, sy, sz)) continue;
              const double en = msc_e27[a][0] * nw[0] + msc_e27[a][1] * nw[1] + msc_e27[a][2] * nw[2];
              if (en > best) {
                best = en;
                gh->corner[0] = msc_lbm_pad(b, sx, sy, sz);
              }
            }
            gh->n_corners = 1;
            gh->weight[0] = 1.0;
            fallback = true;
            wsum = 1.0;
            dist = fmax(best, 0.0);
          }
          for (int m = 0; m < gh->n_corners; m++) gh->weight[m] /= wsum;
          gh->pad = msc_lbm_pad(b, x, y, z);
          /* the renormalised weights move the effective probe away from x_p: use the weighted normal distance
           * of the fluid corners actually sampled, d = sum w_k n_w.(x_k - x_s) (docs/model.md section 6) */
          if (!fallback) {
            dist = 0;
            for (int m = 0; m < gh->n_corners; m++) dist += gh->weight[m] * corner_dist[m];
          }
          gh->shift = dist * cth * 4.0 / b->lat.width_lat;
        }
    b->n_ghosts = k;
  }
  return 0;
}

/* Halo of the padded phi grid, axis by axis (x, then y over the padded x range, then z over padded x and y),
 * so edges and corners follow: periodic axes copy, wall axes take the wetting ghost of the face, whose probe
 * is the first cell centre (d = 1). Plane z of 0 .. nz - 1: its x and y halo (reads that plane only);
 * z = -1 or nz: the z halo plane (reads planes 0 and nz - 1 with their x and y halo). The x and y halo of a
 * plane read nothing outside it, so the planes may be done in any order (the fused step of step.c). */
void msc_lbm_fill_halo_plane(msc_lbm *b, int z) {
  double *phi = b->phi;
  const int n[3] = {b->nx, b->ny, b->nz};
  const double fw = 4.0 / b->lat.width_lat;
  const bool zplane = z < 0 || z >= n[2];
  for (int d = zplane ? 2 : 0; d < (zplane ? 3 : 2); d++) {
    const int d1 = (d + 1) % 3, d2 = (d + 2) % 3;
    /* ranges of the other axes: padded for axes already done (index < d); z is the plane's own for d < 2 */
    int lo[3], hi[3];
    for (int a = 0; a < 3; a++) {
      lo[a] = a < d ? -1 : 0;
      hi[a] = a < d ? n[a] : n[a] - 1;
    }
    if (!zplane) lo[2] = hi[2] = z;
    const bool periodic = b->lat.boundary[d] == MSC_BOUNDARY_PERIODIC;
    const double sh_lo = b->face_cos[d][0] * fw, sh_hi = b->face_cos[d][1] * fw;
    const bool do_lo = !zplane || z < 0, do_hi = !zplane || z >= n[2]; /* z halo: one side per call */
    for (int j2 = lo[d2]; j2 <= hi[d2]; j2++)
      for (int j1 = lo[d1]; j1 <= hi[d1]; j1++) {
        int p[3];
        p[d1] = j1;
        p[d2] = j2;
        p[d] = -1;
        const size_t g_lo = msc_lbm_pad(b, p[0], p[1], p[2]);
        p[d] = n[d];
        const size_t g_hi = msc_lbm_pad(b, p[0], p[1], p[2]);
        p[d] = 0;
        const size_t first = msc_lbm_pad(b, p[0], p[1], p[2]);
        p[d] = n[d] - 1;
        const size_t last = msc_lbm_pad(b, p[0], p[1], p[2]);
        if (periodic) {
          if (do_lo) phi[g_lo] = phi[last];
          if (do_hi) phi[g_hi] = phi[first];
        } else {
          if (do_lo) phi[g_lo] = logistic(logit_clamped(phi[first]) + sh_lo);
          if (do_hi) phi[g_hi] = logistic(logit_clamped(phi[last]) + sh_hi);
        }
      }
  }
}

void msc_lbm_fill_ghosts(msc_lbm *b) {
  double *phi = b->phi;
  const msc_ghost *gh = b->ghosts;
  const long ng = (long)b->n_ghosts;
#pragma omp parallel for schedule(static) if (ng >= 4096)
  for (long i = 0; i < ng; i++) {
    double pf = 0;
    for (int m = 0; m < gh[i].n_corners; m++) pf += gh[i].weight[m] * phi[gh[i].corner[m]];
    phi[gh[i].pad] = logistic(logit_clamped(pf) + gh[i].shift);
  }
  for (int z = 0; z < b->nz; z++) msc_lbm_fill_halo_plane(b, z);
  msc_lbm_fill_halo_plane(b, -1);
  msc_lbm_fill_halo_plane(b, b->nz);
}
