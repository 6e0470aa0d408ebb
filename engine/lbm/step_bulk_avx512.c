/* The bulk kernels of step_bulk_kernel.h, 8 lanes (AVX-512F, chosen at run time; streaming stores for large
 * lattices, step_bulk.h); see step_bulk_isa.h */
#include <immintrin.h>
#include <math.h>
#include <stdint.h>

#include "lbm/lattice.h"
#include "lbm/step_bulk_isa.h"

#define BK_SHORT msc_lbm_bulk_run_s1
#define BK_V 8
#define BK_SQRT(v) ((VD)_mm512_sqrt_pd((__m512d)(v)))
#define BK_STREAM(p, v) _mm512_stream_pd((p), (__m512d)(v))
/* prefetch of the 26 pulled g and h rows 4 cache lines ahead: measured on the 2-core AMD EPYC of
 * bench/RESULTS.md (2026-12-25, one thread, two-phase, best of 3, two runs each) +7..11 % at 64^3 and
 * +4..14 % at 128^3 per CPU second; 1 line ahead: no gain; 2, 3 and 8 lines: within 5 % of 4; also
 * prefetching the phi stencil rows or the phi gather's h rows: no further gain; prefetching the rows written:
 * -10 %. AVX2 (compute-bound at 4 lanes, half this rate): no change, so it is left out there. */
#define BK_PREFETCH 32
#define BK_SUFFIX avx512
#define BK_TARGET __attribute__((target("avx512f")))
#include "lbm/step_bulk_kernel.h"
