/* The bulk kernels of step_bulk_kernel.h, 4 lanes (AVX2, chosen at run time); see step_bulk_isa.h */
#include <immintrin.h>
#include <math.h>
#include <stdint.h>

#include "lbm/lattice.h"
#include "lbm/step_bulk_isa.h"

#define BK_SHORT msc_lbm_bulk_run_s1
#define BK_V 4
#define BK_SUFFIX avx2
#define BK_TARGET __attribute__((target("avx2")))
#define BK_SQRT(v) ((VD)_mm256_sqrt_pd((__m256d)(v)))
#include "lbm/step_bulk_kernel.h"
