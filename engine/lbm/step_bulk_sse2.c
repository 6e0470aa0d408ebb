/* The bulk kernels of step_bulk_kernel.h, 2 lanes (SSE2, any x86-64); see step_bulk_isa.h */
#include <immintrin.h>
#include <math.h>
#include <stdint.h>

#include "lbm/lattice.h"
#include "lbm/step_bulk_isa.h"

#define BK_SHORT msc_lbm_bulk_run_s1
#define BK_V 2
#define BK_SUFFIX sse2
#define BK_TARGET
#define BK_SQRT(v) ((VD)_mm_sqrt_pd((__m128d)(v)))
#include "lbm/step_bulk_kernel.h"
