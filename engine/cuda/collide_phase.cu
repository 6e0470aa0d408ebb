/* The phase field's macroscopic step: phi = sum of the h populations streamed into each fluid cell (the
 * collision of h itself is fused into the sweep, collide_hydro.cu), then the wetting ghosts and the halo.
 * Kept separate from the sweep because the sweep needs phi of all 18 neighbours, i.e. after every cell's
 * h has been streamed: a grid-wide dependency. */
#include "cuda/inplace.cuh"

/* LAYOUT: the populations' layout (state.cuh): the CPU's (A/B) or one of the in-place ones */
template <int QP, bool SOLIDS, int LAYOUT>
__global__ void __launch_bounds__(128) gather_phi_kernel(msc_cu_view v) {
  int x, y, z;
  size_t c = 0;
  const bool in = cu_cell_of_thread(v, &x, &y, &z, &c);
  uint8_t kc = MSC_CELL_FLUID;
  if (SOLIDS && in) kc = v.kind[c];
  const bool fast = !in || (x >= 1 && x <= v.nx - 2 && y >= 1 && y <= v.ny - 2 && z >= 1 && z <= v.nz - 2 &&
                            kc == MSC_CELL_FLUID);
  const bool warp_fast = __all_sync(0xffffffffu, fast);
  if (!in || kc == MSC_CELL_SOLID) return;
  double h[QP];
  if constexpr (LAYOUT == MSC_CU_LAYOUT_CANON) {
    if (warp_fast)
      cu_pull<QP, false, CU_PULL_FAST>(v, v.hs, c, x, y, z, h);
    else
      cu_pull<QP, false, SOLIDS ? CU_PULL_MASK : CU_PULL_WRAP>(v, v.hs, c, x, y, z, h);
  } else {
    if (warp_fast)
      cu_pull_aa<QP, false, CU_PULL_FAST, LAYOUT>(v, v.hs, c, x, y, z, h);
    else
      cu_pull_aa<QP, false, SOLIDS ? CU_PULL_MASK : CU_PULL_WRAP, LAYOUT>(v, v.hs, c, x, y, z, h);
  }
  double s = 0;
#pragma unroll
  for (int a = 0; a < QP; a++) s += h[a];
  v.phi[cu_pad(v, x, y, z)] = s;
}

template <int QP, int LAYOUT> static void gather(const msc_cu *b, const msc_cu_view &v) {
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  if (b->kind)
    gather_phi_kernel<QP, true, LAYOUT><<<grid, bx, 0, b->stream>>>(v);
  else
    gather_phi_kernel<QP, false, LAYOUT><<<grid, bx, 0, b->stream>>>(v);
}

template <int QP> static void gather_layout(const msc_cu *b, const msc_cu_view &v) {
  if (b->layout == MSC_CU_LAYOUT_EVEN)
    gather<QP, MSC_CU_LAYOUT_EVEN>(b, v);
  else if (b->layout == MSC_CU_LAYOUT_ODD)
    gather<QP, MSC_CU_LAYOUT_ODD>(b, v);
  else
    gather<QP, MSC_CU_LAYOUT_CANON>(b, v);
}

int msc_cu_gather_phi(msc_cu *b, msc_error *err) {
  const msc_cu_view v = msc_cu_make_view(b);
  if (b->qp == 7)
    gather_layout<7>(b, v);
  else
    gather_layout<15>(b, v);
  MSC_CU_LAUNCHED("gather_phi");
  return 0;
}

/* as msc_lbm_phi_update: gather when stale, then always ghosts and halo */
int msc_cu_phi_update(msc_cu *b, msc_error *err) {
  if (!b->two_phase) return 0;
  if (!b->phi_fresh && msc_cu_gather_phi(b, err)) return -1;
  if (msc_cu_fill_ghosts(b, err)) return -1;
  b->phi_fresh = true;
  return 0;
}
