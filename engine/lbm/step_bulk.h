/* The bulk fast path of the CPU step (docs/model.md section 12): every cell with no solid among its 26
 * neighbours (kind FLUID, or no solid map) is updated in blocks of consecutive x with SIMD across the block;
 * the generic code of step.c keeps the cells next to solids (moving-wall bounce-back). Every cell goes
 * through the same floating-point operations in the same order as cell_update() of step.c, so the result is
 * bit-identical (tests/unit/lbm_bulk_identity.c). */
#ifndef MSC_LBM_STEP_BULK_H
#define MSC_LBM_STEP_BULK_H

#include <stdbool.h>
#include <stddef.h>

#include "lbm/cpu_state.h"
#include "lbm/kernel_params.h"

/* values of msc_backend.kernel_variant */
enum {
  MSC_LBM_KERNEL_AUTO = 0,    /* bulk path with the widest SIMD the CPU has (default) */
  MSC_LBM_KERNEL_GENERIC = 1, /* every cell through the generic code of step.c (reference, tests) */
  MSC_LBM_KERNEL_SSE2 = 2,    /* bulk path, 2 lanes (any x86-64) */
  MSC_LBM_KERNEL_AVX2 = 3,    /* bulk path, 4 lanes */
  MSC_LBM_KERNEL_AVX512 = 4,  /* bulk path, 8 lanes */
  /* bulk path, 8 lanes, streaming stores whatever the lattice size (tests: AUTO and AVX512 use them only from
   * MSC_LBM_BULK_STREAM_MIN_BYTES) */
  MSC_LBM_KERNEL_AVX512_STREAM = 5
};

/* Streaming (non-temporal) stores pay off only when the populations written in one sweep are beyond the
 * last-level cache: measured on the 2-core AMD EPYC of bench/RESULTS.md (2026-12-12, session 3), D3Q19 +
 * D3Q7 at 128^3 (318 + 117 MB per buffer) +10..25 %, at 64^3 (40 + 15 MB) 0..-20 %. With the AVX-512
 * prefetch of session 7 (2026-12-25, one thread, MLUPS per CPU second, ordinary -> streaming): D3Q19 + D3Q7
 * 64^3 (54.5 MB) +7..10 %, 56^3 (36.5 MB) -3 %, 48^3 (23 MB) -15 %, 32^3 -40 %; D3Q19 alone 64^3 (39.8 MB)
 * 0..+9 %, 56^3 (26.7 MB) -20 %: from 48 MiB on then. Those small-lattice losses were the store fence after
 * every row (msc_lbm_bulk_fence): with one fence per sweep (2026-12-25, session 8, one thread, ordinary ->
 * streaming, best of 2): D3Q19 + D3Q7 24^3 (2.9 MB) 48.9 -> 48.3, 32^3 (6.8 MB) 50.9 -> 50.9, 40^3
 * (13.3 MB) 48.3 -> 55.3, 48^3 (23 MB) 43.0 -> 56.2; D3Q19 alone 32^3 (5.0 MB) 89.4 -> 110.4, 40^3 96.7 ->
 * 126.7, 48^3 94.0 -> 116.6, 56^3 90.9 -> 133.3, 64^3 81.8 -> 132.5: from 4 MiB on (beyond the 1 MiB L2). */
#define MSC_LBM_BULK_STREAM_MIN_BYTES ((size_t)4 << 20)

/* Per-sweep context of the bulk path (built before the parallel loop, read-only inside it). */
typedef struct msc_bulk {
  int variant; /* MSC_LBM_KERNEL_SSE2 .. AVX512 */
  int q, qp;
  bool mrt;
  bool stream; /* streaming stores for the populations written (lattices of MSC_LBM_BULK_STREAM_MIN_BYTES) */
  int nx, ny;
  size_t n;
  const uint8_t *kind;
  const double *phi;
  size_t spx, spy;
  const int *nbr[3];       /* neighbour tables of the backend (periodic wrap, -1 beyond a wall face) */
  int e[27][3], opp[27];   /* hydro velocity set */
  int ep[15][3], oppp[15]; /* phase velocity set */
  ptrdiff_t poff[27];      /* phi stencil offsets in the padded grid */
  msc_kparams k;
  struct {
    double tau, omega, h2r, ir; /* one fluid: the per-cell constants of hydro_moments, same operations */
  } one;
} msc_bulk;

/* Fills bk and returns true when the bulk path takes this step's cells of kind FLUID (all when no solid map),
 * the link-force option (docs/model.md 3.1) included; false: the generic path does every cell (variant
 * GENERIC, a CPU or lattice the bulk path does not cover). */
bool msc_lbm_bulk_prepare(const msc_lbm *b, msc_bulk *bk);
/* Collides every such cell of row (y, z): g (and h) from gs (hs) into gd (hd); with streaming stores
 * (bk->stream) the caller ends its rows with msc_lbm_bulk_fence. */
void msc_lbm_bulk_row(const msc_bulk *bk, int y, int z, const double *gs, double *gd, const double *hs,
                      double *hd);
/* Orders the streaming stores of this thread's rows before what follows (the sweep's closing barrier): once
 * per thread and sweep, after its last row. A fence after every row instead stalled the start of the next
 * one (20 % of the samples at 64^3 in perf, one thread, 2026-12-25). */
void msc_lbm_bulk_fence(const msc_bulk *bk);
/* phi of every such cell of row (y, z): the sum of the h streamed into it, into the padded grid */
void msc_lbm_bulk_phi_row(const msc_bulk *bk, int y, int z, const double *hs, double *phi);
/* the variant msc_lbm_bulk_prepare picks for MSC_LBM_KERNEL_AUTO on this CPU */
int msc_lbm_bulk_best_variant(void);
/* whether this CPU can run a variant */
bool msc_lbm_bulk_supported(int variant);

#endif
