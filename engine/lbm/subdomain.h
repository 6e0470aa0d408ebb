/* A CPU backend used as one rank's window of a z-slab decomposition (docs/scale-out.md section 3). The
 * window is an ordinary CPU lattice of planes [0, nz) along z; planes [own_lo, own_hi) are owned, the others
 * are ghost planes that engine/mpi overwrites from the neighbouring ranks before every step. These helpers
 * give engine/mpi what the backend table does not: the raw distribution planes, and sums restricted to the
 * owned planes that continue a running value, so that a chain over the ranks in z order adds exactly as the
 * single-rank loops do (docs/scale-out.md section 5). No MPI here. */
#ifndef MSC_LBM_SUBDOMAIN_H
#define MSC_LBM_SUBDOMAIN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "meniscus/backend.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The current (post-collision) populations: which 0 = g, 1 = h (NULL for one fluid). Population a of
 * cell c is at ptr[a * cells + c]; *q receives the population count, *cells the window's cell count. */
double *msc_lbm_sub_dist(msc_backend *b, int which, int *q, size_t *cells);
/* Cells of one z plane (nx ny). */
size_t msc_lbm_sub_plane(const msc_backend *b);
/* Places this lattice in the whole one for the geometry of solids: local plane 0 is whole-lattice plane
 * origin_z, and z distances wrap with period_z (0: not periodic). Solids are then given in whole-lattice
 * coordinates, and every distance to them is computed from the same numbers as on one rank. */
void msc_lbm_sub_set_window(msc_backend *b, int origin_z, int period_z);
/* Marks phi stale (after the ghost planes of h were overwritten). */
void msc_lbm_sub_touch(msc_backend *b);
/* The padded phi grid ((nx+2)(ny+2) cells a plane, plane z at z + 1; NULL for one fluid), and whether it
 * matches the current h (two fluids only). */
double *msc_lbm_sub_phi(msc_backend *b);
bool msc_lbm_sub_phi_fresh(const msc_backend *b);

/* Sum of phi and count of fluid cells over owned planes [z_lo, z_hi), z-major, continuing *phisum and
 * *cells (as cpu init_fields and change_volume add them). Uses phi as it is (no update). */
void msc_lbm_sub_phi_sum(const msc_backend *b, int z_lo, int z_hi, double *phisum, double *cells);
/* rho_ref from the whole lattice's sums (docs/model.md section 3.1). */
void msc_lbm_sub_set_rho_ref(msc_backend *b, double phisum, double cells);
/* Updates phi (sum of h, wetting ghosts, halo) unless fresh. */
void msc_lbm_sub_phi_update(msc_backend *b);

/* The condensation operator of volume.c split at its sums (docs/model.md section 8): band continues
 * *band = sum 4/W phi (1 - phi) over owned fluid cells; apply shifts the profile by A cells there and
 * continues *added. Both take only the cells of mask (planes [z_lo, z_hi), lbm/volume_mask.h; NULL: all). */
void msc_lbm_sub_band(const msc_backend *b, int z_lo, int z_hi, const uint8_t *mask, double *band);
void msc_lbm_sub_apply_volume(msc_backend *b, int z_lo, int z_hi, const uint8_t *mask, double A,
                              double *added);

/* The booking of newly covered cells chained over the ranks (docs/stability.md item 19). defer_booking
 * gives the window a buffer of one byte a cell (kept by the caller; NULL: book inside set_solids, as one
 * lattice does); set_solids then keeps the solid map before the move there and leaves the booking pending.
 * book books the pending covered cells of planes [z_lo, z_hi) in z-major order, continuing *stranded (the
 * leftover the neighbours had no room for), and returns whether it booked any; book_done ends the pass.
 * The leftover goes to the interfaces: spread_sums continues the whole lattice's sums over planes,
 * spread_apply adds each fluid cell of the planes its share of dm_total. */
void msc_lbm_sub_defer_booking(msc_backend *b, uint8_t *old_kind);
bool msc_lbm_sub_booking_pending(const msc_backend *b);
bool msc_lbm_sub_book(msc_backend *b, int z_lo, int z_hi, double *stranded);
void msc_lbm_sub_book_done(msc_backend *b);
void msc_lbm_sub_spread_sums(const msc_backend *b, int z_lo, int z_hi, double *wsum, double *fluid);
void msc_lbm_sub_spread_apply(msc_backend *b, int z_lo, int z_hi, double dm_total, double wsum, double fluid);

/* The record's cell sums over owned planes, continuing out's accumulators (volume_liquid is the phi sum,
 * volume_fluid the cell count, volume_fluid_region that of out's region, kinetic_energy, max_speed,
 * phi_min/max, finite); phi must be fresh. Start a chain with msc_lbm_sub_reduce_start. */
void msc_lbm_sub_reduce_start(msc_reduction *out);
void msc_lbm_sub_reduce_cells(msc_backend *b, int z_lo, int z_hi, msc_reduction *out);
/* Fluid forces on the spheres from the boundary links of the window (see msc_lbm_sub_keep_links). */
void msc_lbm_sub_forces(msc_backend *b, msc_reduction *out);
/* Keeps only the boundary links of fluid cells in planes [z_lo, z_hi), so that each link of the whole
 * lattice is counted by exactly one rank. Call after every set_solids. */
void msc_lbm_sub_keep_links(msc_backend *b, int z_lo, int z_hi);

/* ---- the step split at its exchanges (docs/scale-out.md section 3) ---- */

/* phi = sum of the streamed h on planes [z_lo, z_hi) (no wetting ghosts, no halo). */
void msc_lbm_sub_gather(msc_backend *b, int z_lo, int z_hi);
/* Wetting ghosts of every solid cell next to fluid, then the padded halo, from phi as it is. */
void msc_lbm_sub_fill_ghosts(msc_backend *b);
/* Declares phi current (the caller gathered and exchanged it), so later backend calls do not gather again. */
void msc_lbm_sub_set_phi_fresh(msc_backend *b);
/* Collision + streaming of planes [z_lo, z_hi) into the other buffer; msc_lbm_sub_flip ends the step. */
void msc_lbm_sub_sweep(msc_backend *b, int z_lo, int z_hi);
void msc_lbm_sub_flip(msc_backend *b);
/* Steps done (the checkpoint's step). */
long msc_lbm_sub_step(const msc_backend *b);
/* Population indices of distribution `which` (0 g, 1 h) whose velocity has z component ez; returns the
 * count (list holds up to 27). */
int msc_lbm_sub_pops_ez(const msc_backend *b, int which, int ez, int *list);
/* How far the wetting ghosts of the planes [z_lo - layers, z_hi + layers) read phi outside the owned planes
 * [z_lo, z_hi): *below, *above receive the planes beyond each end that a ghost's interpolation corner reaches
 * (0: none). */
void msc_lbm_sub_ghost_reach(const msc_backend *b, int z_lo, int z_hi, int layers, int *below, int *above);
/* The owned planes [*f_lo, *f_hi) within [z_lo, z_hi) whose wetting ghosts read only owned phi: after the
 * owned gather their phi is final before any neighbour's phi arrives. */
void msc_lbm_sub_local_planes(const msc_backend *b, int z_lo, int z_hi, int *f_lo, int *f_hi);

#ifdef __cplusplus
}
#endif
#endif
