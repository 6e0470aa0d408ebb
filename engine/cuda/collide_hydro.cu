/* The fused pull-stream + collision sweep (docs/model.md sections 2-5), one thread per cell: pull g, moments
 * and forces from phi's gradient, regularised (or BGK) collision of g, then the Allen-Cahn collision of h
 * with the same velocity, both written to the other A/B buffer (the A/B path; the default in-place path is
 * inplace.cu). Variants by template: hydro set Q, phase set QP (0 = one fluid: no phi, no h, no gradients),
 * SOLIDS (false: no solid map is read at all), LINK (the density-weighting link force option; false compiles
 * it out). */
#include "cuda/cell.cuh"

template <int Q, int QP, bool LINK, int MODE>
MSC_DEV void cell_update(const msc_cu_view &v, size_t c, int x, int y, int z) {
  double g[Q], grad[3] = {0, 0, 0}, lap = 0, phi = 0;
  const size_t n = v.n;
  const size_t pc = QP != 0 ? cu_pad(v, x, y, z) : 0;
  if constexpr (QP != 0) {
    phi = __ldg(&v.phi[pc]);
    cu_grad_lap<Q>(v, pc, grad, &lap);
  }
  cu_pull<Q, true, MODE>(v, v.gs, c, x, y, z, g);
  cu_cell_state s;
  cu_forces_moments<Q, (QP != 0), LINK, MODE>(v, g, pc, c, x, y, z, phi, grad, lap, &s);
  double *__restrict__ gd = v.gd;
  cu_hydro_collide<Q>(v.mrt, g, s, [&](int a, double val) { gd[(size_t)a * n + c] = val; });
  if constexpr (QP != 0) {
    double h[QP];
    cu_pull<QP, false, MODE>(v, v.hs, c, x, y, z, h);
    double *__restrict__ hd = v.hd;
    cu_phase_collide<QP>(v.k, h, phi, grad, s.u, [&](int a, double val) { hd[(size_t)a * n + c] = val; });
  }
}

/* One thread per cell. A warp whose cells are all interior fluid cells away from solids takes the plain
 * offsets; any other warp takes the boundary-aware pull for all its lanes (correct for every cell), so a
 * warp never runs both paths one after the other. */
template <int Q, int QP, bool SOLIDS, bool LINK>
__global__ void __launch_bounds__(128) sweep_kernel(msc_cu_view v) {
  int x, y, z;
  size_t c = 0;
  const bool in = cu_cell_of_thread(v, &x, &y, &z, &c);
  uint8_t kc = MSC_CELL_FLUID;
  if (SOLIDS && in) kc = v.kind[c];
  const bool fast = !in || (x >= 1 && x <= v.nx - 2 && y >= 1 && y <= v.ny - 2 && z >= 1 && z <= v.nz - 2 &&
                            kc == MSC_CELL_FLUID);
  const bool warp_fast = __all_sync(0xffffffffu, fast);
  if (!in || kc == MSC_CELL_SOLID) return;
  if (warp_fast)
    cell_update<Q, QP, LINK, CU_PULL_FAST>(v, c, x, y, z);
  else
    cell_update<Q, QP, LINK, SOLIDS ? CU_PULL_MASK : CU_PULL_WRAP>(v, c, x, y, z);
}

template <int Q, int QP> static void launch(const msc_cu *b, const msc_cu_view &v, bool solids) {
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  const bool link = QP != 0 && v.k.link_force;
  if (solids) {
    if (link)
      sweep_kernel<Q, QP, true, QP != 0><<<grid, bx, 0, b->stream>>>(v);
    else
      sweep_kernel<Q, QP, true, false><<<grid, bx, 0, b->stream>>>(v);
  } else {
    if (link)
      sweep_kernel<Q, QP, false, QP != 0><<<grid, bx, 0, b->stream>>>(v);
    else
      sweep_kernel<Q, QP, false, false><<<grid, bx, 0, b->stream>>>(v);
  }
}

int msc_cu_sweep(msc_cu *b, msc_error *err) {
  if (b->inplace) return msc_cu_sweep_inplace(b, err); /* one copy of each set: inplace.cu */
  msc_cu_view v = msc_cu_make_view(b);
  v.gd = b->g[1 - b->cur];
  v.hd = b->two_phase ? b->h[1 - b->cur] : NULL;
  const bool solids = b->kind != NULL;
  const int qp = b->two_phase ? b->qp : 0;
  if (b->q == 19 && qp == 0)
    launch<19, 0>(b, v, solids);
  else if (b->q == 19 && qp == 7)
    launch<19, 7>(b, v, solids);
  else if (b->q == 19 && qp == 15)
    launch<19, 15>(b, v, solids);
  else if (b->q == 27 && qp == 0)
    launch<27, 0>(b, v, solids);
  else if (b->q == 27 && qp == 7)
    launch<27, 7>(b, v, solids);
  else if (b->q == 27 && qp == 15)
    launch<27, 15>(b, v, solids);
  else
    return msc_error_set(err, "", "cuda sweep: no kernel for D3Q%d with a D3Q%d phase field", b->q, qp);
  MSC_CU_LAUNCHED("sweep");
  b->cur = 1 - b->cur;
  return 0;
}
