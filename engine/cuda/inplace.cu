/* In-place streaming (AA pattern, docs/cuda.md "In-place streaming"): one copy of g and of h. The fused
 * sweep of collide_hydro.cu with the pulls and stores of inplace.cuh, and the two in-place layout changes
 * that let every other operation see the CPU's layout:
 *   EVEN <-> CANON: per cell, swap slots a and opp(a) (f*_a(x) moves between slot opp(a) and slot a);
 *   ODD  <-> EVEN: per open link {x, x + e_a} (a odd: one owner per link), swap slot opp(a) of x with slot a
 *                  of x + e_a (ODD holds there f*_opp(a)(x + e_a) and f*_a(x), EVEN the reverse); a bounced
 *                  link's slot holds f*_a(x) at slot opp(a) of x in both layouts.
 * Both are involutions and pure copies. The link swap uses the solid map of the step that wrote ODD, so
 * set_solids changes the map only after msc_cu_canonical (backend_cuda.cu). */
#include "cuda/inplace.cuh"

template <int Q, int QP, bool LINK, int MODE, int LAYOUT>
MSC_DEV void cell_update_aa(const msc_cu_view &v, size_t c, int x, int y, int z) {
  double g[Q], grad[3] = {0, 0, 0}, lap = 0, phi = 0;
  const size_t pc = QP != 0 ? cu_pad(v, x, y, z) : 0;
  if constexpr (QP != 0) {
    phi = __ldg(&v.phi[pc]); /* phi is not written by the sweep */
    cu_grad_lap<Q>(v, pc, grad, &lap);
  }
  uint32_t m = 0;
  if constexpr (MODE == CU_PULL_MASK || MODE == CU_PULL_MASK_IN) m = v.mask[c];
  double *gf = v.gd;
  cu_pull_aa<Q, true, MODE, LAYOUT>(v, gf, c, x, y, z, g);
  cu_cell_state s;
  cu_forces_moments<Q, (QP != 0), LINK, MODE>(v, g, pc, c, x, y, z, phi, grad, lap, &s);
  /* every stored value depends on all loaded g (through p*, u), so no store can overtake a load */
  cu_hydro_collide<Q>(v.mrt, g, s, [&](int a, double val) {
    gf[cu_aa_slot<Q, MODE, LAYOUT>(v, m, c, x, y, z, lat_opp(a))] = val;
  });
  if constexpr (QP != 0) {
    double h[QP];
    double *hf = v.hd;
    cu_pull_aa<QP, false, MODE, LAYOUT>(v, hf, c, x, y, z, h);
    /* h[opp(a)] is loaded above before slot(opp(a)) is stored: hf is not __restrict__, so the compiler keeps
     * every load before every store that may alias it */
    cu_phase_collide<QP>(v.k, h, phi, grad, s.u, [&](int a, double val) {
      hf[cu_aa_slot<QP, MODE, LAYOUT>(v, m, c, x, y, z, lat_opp(a))] = val;
    });
  }
}

/* the warp-uniform choice of path of sweep_kernel (collide_hydro.cu) */
template <int Q, int QP, bool SOLIDS, bool LINK, int LAYOUT>
__global__ void __launch_bounds__(128) sweep_aa_kernel(msc_cu_view v) {
  int x, y, z;
  size_t c = 0;
  const bool in = cu_cell_of_thread(v, &x, &y, &z, &c);
  uint8_t kc = MSC_CELL_FLUID;
  if (SOLIDS && in) kc = v.kind[c];
  const bool interior =
      !in || (x >= 1 && x <= v.nx - 2 && y >= 1 && y <= v.ny - 2 && z >= 1 && z <= v.nz - 2);
  const bool warp_fast = __all_sync(0xffffffffu, interior && kc == MSC_CELL_FLUID);
  /* a warp next to a grain but away from the faces reads the link mask without wrapping indices */
  const bool warp_interior = SOLIDS && __all_sync(0xffffffffu, interior);
  if (!in || kc == MSC_CELL_SOLID) return;
  if (warp_fast)
    cell_update_aa<Q, QP, LINK, CU_PULL_FAST, LAYOUT>(v, c, x, y, z);
  else if (SOLIDS && warp_interior && v.mask_interior)
    cell_update_aa<Q, QP, LINK, CU_PULL_MASK_IN, LAYOUT>(v, c, x, y, z);
  else
    cell_update_aa<Q, QP, LINK, SOLIDS ? CU_PULL_MASK : CU_PULL_WRAP, LAYOUT>(v, c, x, y, z);
}

template <int Q, int QP, int LAYOUT> static void launch_layout(const msc_cu *b, const msc_cu_view &v) {
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  const bool link = QP != 0 && v.k.link_force;
  if (b->kind) {
    if (link)
      sweep_aa_kernel<Q, QP, true, QP != 0, LAYOUT><<<grid, bx, 0, b->stream>>>(v);
    else
      sweep_aa_kernel<Q, QP, true, false, LAYOUT><<<grid, bx, 0, b->stream>>>(v);
  } else {
    if (link)
      sweep_aa_kernel<Q, QP, false, QP != 0, LAYOUT><<<grid, bx, 0, b->stream>>>(v);
    else
      sweep_aa_kernel<Q, QP, false, false, LAYOUT><<<grid, bx, 0, b->stream>>>(v);
  }
}

template <int Q, int QP> static void launch(const msc_cu *b, const msc_cu_view &v) {
  if (b->layout == MSC_CU_LAYOUT_EVEN)
    launch_layout<Q, QP, MSC_CU_LAYOUT_EVEN>(b, v);
  else
    launch_layout<Q, QP, MSC_CU_LAYOUT_ODD>(b, v);
}

int msc_cu_sweep_inplace(msc_cu *b, msc_error *err) {
  if (b->layout != MSC_CU_LAYOUT_EVEN && b->layout != MSC_CU_LAYOUT_ODD)
    return msc_error_set(err, "", "cuda in-place sweep: populations are not in an AA layout (%d)", b->layout);
  msc_cu_view v = msc_cu_make_view(b);
  v.gd = b->g[0];
  v.hd = b->two_phase ? b->h[0] : NULL;
  const int qp = b->two_phase ? b->qp : 0;
  if (b->q == 19 && qp == 0)
    launch<19, 0>(b, v);
  else if (b->q == 19 && qp == 7)
    launch<19, 7>(b, v);
  else if (b->q == 19 && qp == 15)
    launch<19, 15>(b, v);
  else if (b->q == 27 && qp == 0)
    launch<27, 0>(b, v);
  else if (b->q == 27 && qp == 7)
    launch<27, 7>(b, v);
  else if (b->q == 27 && qp == 15)
    launch<27, 15>(b, v);
  else
    return msc_error_set(err, "", "cuda sweep: no kernel for D3Q%d with a D3Q%d phase field", b->q, qp);
  MSC_CU_LAUNCHED("sweep (in place)");
  b->layout = b->layout == MSC_CU_LAYOUT_EVEN ? MSC_CU_LAYOUT_ODD : MSC_CU_LAYOUT_EVEN;
  return 0;
}

/* EVEN <-> CANON: slots a and opp(a) of every cell (solid cells too: their slots are never read) */
template <int Q> __global__ void local_swap_kernel(msc_cu_view v, double *f) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  const size_t n = v.n;
#pragma unroll
  for (int a = 1; a < Q; a += 2) {
    const double t = f[(size_t)a * n + c];
    f[(size_t)a * n + c] = f[(size_t)(a + 1) * n + c];
    f[(size_t)(a + 1) * n + c] = t;
  }
}

/* ODD <-> EVEN: the link {x, x + e_a}, a odd (x + e_a = x - e_opp(a)), is owned by x; its two slots are
 * touched by no other thread */
template <int Q, int MODE> __global__ void link_swap_kernel(msc_cu_view v, double *f) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  if (v.kind && v.kind[c] == MSC_CELL_SOLID) return;
  const size_t n = v.n;
  uint32_t m = 0;
  if constexpr (MODE == CU_PULL_MASK) m = v.mask[c];
#pragma unroll
  for (int a = 1; a < Q; a += 2) {
    size_t s = 0;
    if (cu_aa_link<Q, MODE>(v, m, c, x, y, z, lat_opp(a), &s) != 0) continue;
    const size_t i = (size_t)lat_opp(a) * n + c, j = (size_t)a * n + s;
    const double t = f[i];
    f[i] = f[j];
    f[j] = t;
  }
}

template <int Q> static void local_swap(const msc_cu *b, const msc_cu_view &v, double *f) {
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  local_swap_kernel<Q><<<grid, bx, 0, b->stream>>>(v, f);
}

template <int Q> static void link_swap(const msc_cu *b, const msc_cu_view &v, double *f) {
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  if (v.mask)
    link_swap_kernel<Q, CU_PULL_MASK><<<grid, bx, 0, b->stream>>>(v, f);
  else
    link_swap_kernel<Q, CU_PULL_WRAP><<<grid, bx, 0, b->stream>>>(v, f);
}

/* both sets, one layout change: link (ODD <-> EVEN) or local (EVEN <-> CANON) */
static int swap_sets(const msc_cu *b, bool link, msc_error *err) {
  const msc_cu_view v = msc_cu_make_view(b);
  if (b->q == 19)
    link ? link_swap<19>(b, v, b->g[0]) : local_swap<19>(b, v, b->g[0]);
  else
    link ? link_swap<27>(b, v, b->g[0]) : local_swap<27>(b, v, b->g[0]);
  MSC_CU_LAUNCHED("layout swap g");
  if (b->two_phase) {
    if (b->qp == 7)
      link ? link_swap<7>(b, v, b->h[0]) : local_swap<7>(b, v, b->h[0]);
    else
      link ? link_swap<15>(b, v, b->h[0]) : local_swap<15>(b, v, b->h[0]);
    MSC_CU_LAUNCHED("layout swap h");
  }
  return 0;
}

int msc_cu_canonical(msc_cu *b, msc_error *err) {
  if (!b->inplace || b->layout == MSC_CU_LAYOUT_CANON) return 0;
  if (b->layout == MSC_CU_LAYOUT_ODD) {
    if (swap_sets(b, true, err)) return -1;
    b->layout = MSC_CU_LAYOUT_EVEN;
  }
  if (swap_sets(b, false, err)) return -1;
  b->layout = MSC_CU_LAYOUT_CANON;
  return 0;
}

int msc_cu_enter_inplace(msc_cu *b, msc_error *err) {
  if (!b->inplace || b->layout != MSC_CU_LAYOUT_CANON) return 0;
  if (swap_sets(b, false, err)) return -1;
  b->layout = MSC_CU_LAYOUT_EVEN;
  return 0;
}
