/* The CPU backend's state (private to engine/lbm). Layout: structure of arrays, cell index
 * c = x + nx (y + ny z); distribution a of cell c at buf[a * n + c]. The phase field phi lives on a grid
 * padded by one cell on every side (halo), so the gradient stencil never branches (docs/model.md section 5).
 */
#ifndef MSC_LBM_CPU_STATE_H
#define MSC_LBM_CPU_STATE_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "meniscus/backend.h"

/* below this many cells a step is a few microseconds: threads would cost more than they give */
#define MSC_LBM_OMP_MIN_CELLS 32768

enum { MSC_CELL_FLUID = 0, MSC_CELL_FLUID_NEAR_SOLID = 1, MSC_CELL_SOLID = 2 };

/* A solid cell next to fluid whose phi is a wetting ghost (docs/model.md section 6). */
typedef struct msc_ghost {
  size_t pad;       /* index in the padded phi grid */
  int n_corners;    /* fluid corners of the interpolation cell */
  size_t corner[8]; /* padded indices */
  double weight[8]; /* trilinear weights renormalised over fluid corners */
  double shift;     /* d_total cos(theta) 4 / W: logit(phi_ghost) = logit(phi_probe) + shift */
} msc_ghost;

/* A boundary link: fluid cell c, direction a pointing into a solid of body `owner`. */
typedef struct msc_link {
  size_t cell;
  int a;
} msc_link;

struct msc_backend {
  msc_lattice_params lat;
  msc_plan plan;
  int nx, ny, nz;
  size_t n;  /* cells */
  int q, qp; /* hydro and phase velocity sets (qp = 0 when single phase) */
  bool two_phase;
  double *g[2], *h[2];
  int cur;         /* g[cur], h[cur]: post-collision populations of the last step */
  double *phi;     /* padded (nx+2)(ny+2)(nz+2); NULL for one fluid */
  size_t spx, spy; /* padded strides: pad(x,y,z) = (x+1) + spx (y+1) + spy (z+1) */
  size_t npad;
  bool phi_fresh; /* phi matches the populations in h[cur] */
  int *nbr[3];    /* per axis, 3 * n_axis entries: neighbour index of i-1, i, i+1 (or -1 beyond a wall) */
  uint8_t *kind;  /* MSC_CELL_*, only when solids are on */
  int32_t *owner; /* solid body per cell (-1 fluid): spheres 0..ns-1, planes ns.., only with solids */
  msc_solid_sphere *spheres;
  int n_spheres;
  msc_solid_plane *planes;
  int n_planes;
  double face_cos[3][2]; /* cos(theta) of the domain faces */
  msc_ghost *ghosts;
  size_t n_ghosts;
  msc_link *links; /* links into spheres, grouped: link_start[s] .. link_start[s+1] */
  size_t *link_start;
  double rho_ref; /* mean density, reference of the body force (docs/model.md section 3) */
  long step;
  /* added (mpi, issue 10; engine/lbm/subdomain.c): where this lattice sits in the whole one, for the
   * geometry of solids only. Cell i of axis d has its centre at wrap(i + origin[d]) + 1/2 of the whole
   * lattice, and distances wrap with period geo_period[d] (0: not periodic). One rank: origin 0 and the
   * lattice's own periods, so the arithmetic is that of a lattice that is not a window. */
  int origin[3];
  int geo_period[3];
  int kernel_variant; /* MSC_LBM_KERNEL_* of step_bulk.h: 0 = bulk fast path (default), 1 = generic only */
  /* added (mpi, docs/stability.md item 19): a window of a decomposition books its newly covered cells in a
   * pass chained over the ranks (subdomain.c), not inside build_solids. When booking_old_kind is set (by
   * msc_lbm_sub_defer_booking; n bytes, not owned), build_solids copies the solid map from before the move
   * there and sets booking_pending instead of booking. NULL: build_solids books the whole lattice. */
  uint8_t *booking_old_kind;
  bool booking_pending;
};

typedef struct msc_backend msc_lbm;

/* kernels (step.c) */
void msc_lbm_phi_update(msc_lbm *b); /* phi = sum of streamed h, then wetting ghosts and halo */
void msc_lbm_step_once(msc_lbm *b);
/* added (mpi, issue 10): the step's two passes over planes [z_lo, z_hi) only; msc_lbm_step_once is
 * phi_update, sweep_planes(0, nz), then flip cur */
void msc_lbm_gather_phi_planes(msc_lbm *b, int z_lo, int z_hi); /* phi = sum of streamed h, no ghosts */
void msc_lbm_sweep_planes(msc_lbm *b, int z_lo, int z_hi);      /* into the other buffer, no flip */
/* pulls the pre-collision populations of a cell with all boundary rules; returns p*, u (with force) */
void msc_lbm_cell_macro(const msc_lbm *b, size_t c, int x, int y, int z, double *pstar, double u[3],
                        double pineq[6]);
void msc_lbm_grad_phi(const msc_lbm *b, int x, int y, int z, double grad[3], double *lap);
/* wetting.c */
void msc_lbm_fill_ghosts(msc_lbm *b);
/* the halo of phi of plane z (0 .. nz - 1: its x and y halo) or the z halo plane z = -1 / nz (wetting.c) */
void msc_lbm_fill_halo_plane(msc_lbm *b, int z);
int msc_lbm_build_ghosts(msc_lbm *b, msc_error *err);
/* boundary.c */
int msc_lbm_build_solids(msc_lbm *b, const msc_solids *solids, msc_error *err);
/* the booking of newly covered cells (old_kind: solid map before the move) split at its whole-lattice order
 * and sums, for a chain over ranks: book_planes books the covered cells of planes [z_lo, z_hi) in z-major
 * order, continuing *stranded (what their fluid neighbours had no room for); returns whether any was
 * booked. spread_sums continues *wsum (sum of p (1 - p)) and *fluid (fluid cells) over the planes;
 * spread_apply adds each fluid cell of the planes its share of dm_total from the whole lattice's sums. */
bool msc_lbm_book_planes(msc_lbm *b, const uint8_t *old_kind, int z_lo, int z_hi, double *stranded);
void msc_lbm_spread_sums(const msc_lbm *b, int z_lo, int z_hi, double *wsum, double *fluid);
void msc_lbm_spread_apply(msc_lbm *b, int z_lo, int z_hi, double dm_total, double wsum, double fluid);
void msc_lbm_wall_velocity(const msc_lbm *b, int owner, const double xb[3], double uw[3]);
/* forces.c */
void msc_lbm_sphere_forces(msc_lbm *b, msc_reduction *out);
/* volume.c */
int msc_lbm_change_volume(msc_lbm *b, double dvolume, double *applied, msc_error *err);

static inline size_t msc_lbm_pad(const msc_lbm *b, int x, int y, int z) {
  return (size_t)(x + 1) + b->spx * (size_t)(y + 1) + b->spy * (size_t)(z + 1);
}
static inline size_t msc_lbm_idx(const msc_lbm *b, int x, int y, int z) {
  return (size_t)x + (size_t)b->nx * ((size_t)y + (size_t)b->ny * (size_t)z);
}
/* added (mpi, issue 10): centre of cell i along axis d in whole-lattice coordinates (see origin) */
static inline double msc_lbm_pos(const msc_lbm *b, int d, int i) {
  int g = i + b->origin[d];
  const int p = b->geo_period[d];
  if (p > 0) {
    g %= p;
    if (g < 0) g += p;
  }
  return (double)g + 0.5;
}
/* added (mpi, issue 10): a distance along axis d, minimum image on periodic axes */
static inline double msc_lbm_min_image(const msc_lbm *b, int d, double dx) {
  const int p = b->geo_period[d];
  if (p > 0) dx -= p * round(dx / p);
  return dx;
}
/* The share of cell (x, y, z) of this lattice inside the reduction's sample region (whole-lattice cells) */
static inline double msc_lbm_region_weight(const msc_lbm *b, const msc_reduction *r, int x, int y, int z) {
  return msc_reduction_region_weight(r, (int)msc_lbm_pos(b, 0, x), (int)msc_lbm_pos(b, 1, y),
                                     (int)msc_lbm_pos(b, 2, z));
}
static inline double msc_lbm_rho(const msc_lbm *b, double phi) {
  return b->lat.rho_gas_lat + phi * (b->lat.rho_liquid_lat - b->lat.rho_gas_lat);
}

#endif
