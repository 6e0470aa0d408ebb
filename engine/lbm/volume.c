/* Condensation / evaporation operator (docs/model.md section 8): the interface profile shifted by A cells
 * along its normal, phi -> phi k / (1 - phi + phi k), k = exp(4 A / W) (lbm/subdomain.c), on fluid cells;
 * A is first estimated from the linearisation, delta phi = A 4 phi (1 - phi) / W, and refined over passes
 * until the sum is the requested volume; w_a delta phi is added to each h_a so the distributions carry the
 * change. The linearisation itself, applied with a clamp, steepened the profile for shifts of a sizeable
 * fraction of W and thinned films to a step (docs/stability.md item 21). Only cells within 2 W of an
 * interface take part (lbm/volume_mask.h; docs/stability.md item 22). */
#include <math.h>
#include <stdlib.h>

#include "lbm/cpu_state.h"
#include "lbm/lattice.h"
#include "lbm/subdomain.h"
#include "lbm/volume_mask.h"
#include "observe/dilate.h"

int msc_lbm_change_volume(msc_lbm *b, double dvolume, double *applied, msc_error *err) {
  if (!b->two_phase)
    return msc_error_set(err, "", "change_volume needs two fluids (the plan has no phase field)");
  if (!isfinite(dvolume)) return msc_error_set(err, "", "change_volume: volume %g is not finite", dvolume);
  msc_lbm_phi_update(b);
  /* the cells near an interface, from phi before the shift (the same cells for every pass) */
  const size_t n = b->n;
  uint8_t *flags = malloc(n), *tmp = malloc(n), *mask = malloc(n);
  if (!flags || !tmp || !mask) {
    free(flags);
    free(tmp);
    free(mask);
    return msc_error_set(err, "", "change_volume: out of memory for the interface mask (%zu cells)", n);
  }
  const int dims[3] = {b->nx, b->ny, b->nz};
  bool periodic[3];
  for (int d = 0; d < 3; d++) periodic[d] = b->lat.boundary[d] == MSC_BOUNDARY_PERIODIC;
  msc_lbm_interface_flags(b, 0, b->nz, flags);
  msc_dilate_chebyshev(flags, tmp, dims, periodic, msc_volume_mask_radius(b->lat.width_lat), 0, b->nz, mask);
  free(flags);
  free(tmp);
  /* the z-range sums of lbm/subdomain.c over the whole lattice: the same loops, in the same order, that a
   * rank of a decomposed run applies to its slab */
  double done = 0, shift = 0;
  for (int pass = 0; pass < MSC_VOLUME_PASSES; pass++) {
    const double left = dvolume - done;
    if (fabs(left) <= 1e-12 * fmax(fabs(dvolume), 1e-300)) break;
    double band = 0;
    msc_lbm_sub_band(b, 0, b->nz, mask, &band);
    if (band <= 1e-14) break; /* no interface to move */
    const double A = msc_volume_pass_shift(shift, left / band);
    if (A == 0.0) break; /* moved as far as one call may */
    double added = 0;
    msc_lbm_sub_apply_volume(b, 0, b->nz, mask, A, &added);
    shift += A;
    done += added;
  }
  free(mask);
  /* mean density changed: keep the body force reference consistent (docs/model.md section 3.1) */
  double phisum = 0, cells = 0;
  msc_lbm_sub_phi_sum(b, 0, b->nz, &phisum, &cells);
  if (cells > 0) msc_lbm_sub_set_rho_ref(b, phisum, cells);
  b->phi_fresh = false;
  if (applied) *applied = done;
  return 0;
}
