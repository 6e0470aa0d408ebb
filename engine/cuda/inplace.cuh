/* In-place (AA-pattern) access to the populations, docs/cuda.md "In-place streaming". One copy of each set;
 * between steps it is in one of two layouts (state.cuh, MSC_CU_LAYOUT_*):
 *   EVEN: f*_a(x), the post-collision population of x, at slot opp(a) of x;
 *   ODD:  f_a(x), the population streamed into x along a, at slot a of x.
 * A step pulls f_a(x) (the CPU's pull_slow: f*_a(x - e_a) over an open link, f*_opp(a)(x) by bounce-back
 * from a solid cell or a wall face, + the moving-wall term):
 *   from EVEN: open link: slot opp(a) of x - e_a; bounced: slot a of x;
 *   from ODD:  slot a of x (the bounce-back was done by the step that wrote it; the moving-wall term, which
 *              uses this step's body velocities as on the CPU, is added here).
 * and stores f*_b(x) where the next step pulls it: in the slot that it read for direction opp(b)
 * (from EVEN: slot b of x + e_b over an open link, else slot opp(b) of x; from ODD: slot opp(b) of x). So
 * each thread writes exactly the slots it read and no other thread touches them: in place without races.
 * Every value moved is a copy, so the arithmetic is the A/B path's, bit for bit. */
#ifndef MSC_CUDA_INPLACE_CUH
#define MSC_CUDA_INPLACE_CUH

#include "cuda/cell.cuh"

/* the cell x - e_a of direction a of set Q: 0 open (*s its index), 1 beyond a wall face, 2 solid (*s) */
template <int Q, int MODE>
MSC_DEV int cu_aa_link(const msc_cu_view &v, uint32_t m, size_t c, int x, int y, int z, int a, size_t *s) {
  if constexpr (MODE == CU_PULL_FAST || MODE == CU_PULL_MASK_IN) {
    const ptrdiff_t off =
        lat_e(Q, a, 0) + lat_e(Q, a, 1) * (ptrdiff_t)v.nx + lat_e(Q, a, 2) * (ptrdiff_t)v.nx * v.ny;
    *s = (size_t)((ptrdiff_t)c - off);
    (void)x, (void)y, (void)z;
    if constexpr (MODE == CU_PULL_MASK_IN) return ((m >> lat_idx27(Q, a)) & 1u) ? 2 : 0;
    (void)m;
    return 0;
  } else {
    const int sx = cu_wrap(v, 0, x - lat_e(Q, a, 0)), sy = cu_wrap(v, 1, y - lat_e(Q, a, 1)),
              sz = cu_wrap(v, 2, z - lat_e(Q, a, 2));
    if (sx < 0 || sy < 0 || sz < 0) return 1;
    *s = (size_t)sx + (size_t)v.nx * ((size_t)sy + (size_t)v.ny * (size_t)sz);
    if constexpr (MODE == CU_PULL_MASK) {
      (void)c;
      return ((m >> lat_idx27(Q, a)) & 1u) ? 2 : 0;
    } else {
      (void)m, (void)c;
      return v.kind && v.kind[*s] == MSC_CELL_SOLID ? 2 : 0;
    }
  }
}

/* index of the slot a step reads for direction a of fluid cell c (and writes for direction opp(a)) */
template <int Q, int MODE, int LAYOUT>
MSC_DEV size_t cu_aa_slot(const msc_cu_view &v, uint32_t m, size_t c, int x, int y, int z, int a) {
  const size_t n = v.n;
  if constexpr (LAYOUT == MSC_CU_LAYOUT_ODD) {
    (void)m, (void)x, (void)y, (void)z;
    return (size_t)a * n + c;
  } else {
    size_t s = 0;
    if (a != 0 && cu_aa_link<Q, MODE>(v, m, c, x, y, z, a, &s) != 0) return (size_t)a * n + c;
    if (a == 0) return c;
    return (size_t)lat_opp(a) * n + s;
  }
}

/* pulls the Q populations arriving at fluid cell c from the in-place buffer f (plain loads: f is written
 * by the same kernel, so neither __ldg nor __restrict__) */
template <int Q, bool HYDRO, int MODE, int LAYOUT>
MSC_DEV void cu_pull_aa(const msc_cu_view &v, const double *f, size_t c, int x, int y, int z, double *out) {
  uint32_t m = 0;
  if constexpr (MODE == CU_PULL_MASK || MODE == CU_PULL_MASK_IN) m = v.mask[c];
#pragma unroll
  for (int a = 0; a < Q; a++) out[a] = f[cu_aa_slot<Q, MODE, LAYOUT>(v, m, c, x, y, z, a)];
  if constexpr (HYDRO && MODE != CU_PULL_FAST) {
    if (v.moving) {
#pragma unroll
      for (int a = 1; a < Q; a++) {
        size_t s = 0;
        if (cu_aa_link<Q, MODE>(v, m, c, x, y, z, a, &s) == 2)
          out[a] += cu_moving_wall_term<Q>(v, s, a, x, y, z);
      }
    }
  }
}

#endif
