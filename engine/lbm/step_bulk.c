/* The bulk fast path of the CPU step (step_bulk.h, docs/model.md section 12): the kernels of
 * step_bulk_kernel.h instantiated for 1 lane (here), 2 (SSE2), 4 (AVX2) and 8 (AVX-512F) lanes (one file
 * each, step_bulk_isa.h), chosen at run time from what the CPU has. The instruction sets change only how many
 * cells one instruction updates, never the arithmetic (no FMA), so every variant gives the same bits. */
#include <immintrin.h>
#include <math.h>
#include <stdint.h>

#include "lbm/lattice.h"
#include "lbm/step_bulk_isa.h"

/* 1 lane: runs shorter than a block (msc_lbm_bulk_run_s1, shared by every instance) */
#define BK_V 1
#define BK_SUFFIX s1
#define BK_TARGET
#define BK_SQRT(v) ((VD){sqrt((v)[0])})
#include "lbm/step_bulk_kernel.h"

bool msc_lbm_bulk_supported(int variant) {
  __builtin_cpu_init();
  switch (variant) {
  case MSC_LBM_KERNEL_SSE2:
    return true;
  case MSC_LBM_KERNEL_AVX2:
    return __builtin_cpu_supports("avx2");
  case MSC_LBM_KERNEL_AVX512:
  case MSC_LBM_KERNEL_AVX512_STREAM:
    return __builtin_cpu_supports("avx512f");
  default:
    return false;
  }
}

int msc_lbm_bulk_best_variant(void) {
  if (msc_lbm_bulk_supported(MSC_LBM_KERNEL_AVX512)) return MSC_LBM_KERNEL_AVX512;
  if (msc_lbm_bulk_supported(MSC_LBM_KERNEL_AVX2)) return MSC_LBM_KERNEL_AVX2;
  return MSC_LBM_KERNEL_SSE2;
}

bool msc_lbm_bulk_prepare(const msc_lbm *b, msc_bulk *bk) {
  int v = b->kernel_variant;
  if (v == MSC_LBM_KERNEL_GENERIC) return false;
  if (v == MSC_LBM_KERNEL_AUTO) v = msc_lbm_bulk_best_variant();
  if (!msc_lbm_bulk_supported(v)) return false;
  const bool force_stream = v == MSC_LBM_KERNEL_AVX512_STREAM;
  if (force_stream) v = MSC_LBM_KERNEL_AVX512;
  msc_kparams_make(b, &bk->k);
  bk->variant = v;
  /* the lane of a row-end block that bk_ends replaces is first loaded from the neighbouring row: inside the
   * array because direction 0 is the rest and the last direction of each set has e_x != -1 */
  if (msc_e19[18][0] == -1 || msc_e27[26][0] == -1 || msc_e7[6][0] == -1 || msc_e15[14][0] == -1)
    return false;
  bk->q = b->q;
  bk->qp = b->two_phase ? b->qp : 0;
  if ((bk->q != 19 && bk->q != 27) || (bk->qp != 0 && bk->qp != 7 && bk->qp != 15)) return false;
  bk->mrt = b->lat.collision == MSC_COLLISION_MRT;
  bk->stream =
      force_stream || (size_t)(bk->q + bk->qp) * b->n * sizeof(double) >= MSC_LBM_BULK_STREAM_MIN_BYTES;
  {
    const double cs2 = 1.0 / 3.0; /* hydro_moments of step.c, single phase: rho = rho_g, nu = nu_l */
    bk->one.tau = bk->k.nu_l / cs2 + 0.5;
    bk->one.omega = 1.0 / bk->one.tau;
    bk->one.h2r = 0.5 / bk->k.rho_g;
    bk->one.ir = 1.0 / bk->k.rho_g;
  }
  bk->nx = b->nx;
  bk->ny = b->ny;
  bk->n = b->n;
  bk->kind = b->kind;
  bk->phi = b->phi;
  bk->spx = b->spx;
  bk->spy = b->spy;
  for (int d = 0; d < 3; d++) bk->nbr[d] = b->nbr[d];
  for (int a = 0; a < bk->q; a++) {
    for (int d = 0; d < 3; d++) bk->e[a][d] = bk->q == 27 ? msc_e27[a][d] : msc_e19[a][d];
    bk->opp[a] = bk->q == 27 ? msc_opp27[a] : msc_opp19[a];
    bk->poff[a] = bk->e[a][0] + bk->e[a][1] * (ptrdiff_t)b->spx + bk->e[a][2] * (ptrdiff_t)b->spy;
  }
  for (int a = 0; a < bk->qp; a++) {
    for (int d = 0; d < 3; d++) bk->ep[a][d] = bk->qp == 15 ? msc_e15[a][d] : msc_e7[a][d];
    bk->oppp[a] = bk->qp == 15 ? msc_opp15[a] : msc_opp7[a];
  }
  return true;
}

static void bulk_row(const msc_bulk *bk, int y, int z, const double *gs, double *gd, const double *hs,
                     double *hd, double *phi) {
  switch (bk->variant) {
  case MSC_LBM_KERNEL_AVX512:
    msc_lbm_bulk_row_avx512(bk, y, z, gs, gd, hs, hd, phi);
    break;
  case MSC_LBM_KERNEL_AVX2:
    msc_lbm_bulk_row_avx2(bk, y, z, gs, gd, hs, hd, phi);
    break;
  default:
    msc_lbm_bulk_row_sse2(bk, y, z, gs, gd, hs, hd, phi);
    break;
  }
}

void msc_lbm_bulk_row(const msc_bulk *bk, int y, int z, const double *gs, double *gd, const double *hs,
                      double *hd) {
  bulk_row(bk, y, z, gs, gd, hs, hd, NULL);
}

void msc_lbm_bulk_phi_row(const msc_bulk *bk, int y, int z, const double *hs, double *phi) {
  bulk_row(bk, y, z, NULL, NULL, hs, NULL, phi);
}

void msc_lbm_bulk_fence(const msc_bulk *bk) {
  if (bk->stream) _mm_sfence();
}
