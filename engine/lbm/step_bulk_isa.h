/* Internal to the bulk fast path (step_bulk.h): what its translation units share. step_bulk.c holds the
 * dispatch and the 1-lane instance of step_bulk_kernel.h (runs shorter than a block); step_bulk_sse2.c,
 * step_bulk_avx2.c and step_bulk_avx512.c hold one instance each, so that the four compile in parallel (the
 * single file took ~144 s, the longest compile of the build). */
#ifndef MSC_LBM_STEP_BULK_ISA_H
#define MSC_LBM_STEP_BULK_ISA_H

#include <stdbool.h>
#include <stddef.h>

#include "lbm/step_bulk.h"

/* sources of the populations that cross the x boundary into the row ends (wrap or bounce-back) */
typedef struct bk_ends {
  const double *g0[27], *h0[15]; /* into x = 0, directions with e_x = +1 (NULL for the others) */
  const double *g1[27], *h1[15]; /* into x = nx - 1, directions with e_x = -1 */
  unsigned lwall;                /* bit a: the link x -> x + e_a crosses a y or z wall face (whole row) */
  bool xwall0, xwall1;           /* the links with e_x = -1 from x = 0 / e_x = +1 from x = nx - 1 do */
} bk_ends;

/* the 1-lane run (step_bulk.c): runs shorter than a block, for every instance */
void msc_lbm_bulk_run_s1(const msc_bulk *bk, const double *const *gp, const double *const *hp,
                         const bk_ends *ends, bool at0, bool at1, size_t x, size_t c, size_t pc, int len,
                         double *gd, double *hd, double *phi);
/* one row, per instruction set (gs == NULL: gather phi into phi instead of colliding) */
void msc_lbm_bulk_row_sse2(const msc_bulk *bk, int y, int z, const double *gs, double *gd, const double *hs,
                           double *hd, double *phi);
void msc_lbm_bulk_row_avx2(const msc_bulk *bk, int y, int z, const double *gs, double *gd, const double *hs,
                           double *hd, double *phi);
void msc_lbm_bulk_row_avx512(const msc_bulk *bk, int y, int z, const double *gs, double *gd, const double *hs,
                             double *hd, double *phi);

#endif
