/* Solid map, boundary links and refill of uncovered cells on the device (docs/model.md section 5; the CPU's
 * engine/lbm/boundary.c). A cell is solid when its centre lies inside a sphere (minimum image on periodic
 * axes; the lowest-numbered sphere owns it, as in the CPU's first-match loop: an atomicMin over sphere
 * indices) or behind a plane. Spheres stamp only their bounding boxes, so thousands of grains cost a few
 * passes over their own cells, not one pass over the lattice per grain. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cub/device/device_select.cuh>

#include "cuda/forces.cuh"
#include "cuda/reduce.cuh"

#define MSC_NO_OWNER 0x7f7f7f7f /* what cudaMemset(0x7f) writes: above any sphere index */

/* the box of cells a sphere can own or link to, per axis: [lo, hi] before wrapping; whole axis when the box
 * would wrap onto itself */
MSC_DEV void sphere_box(const msc_cu_view &v, const msc_solid_sphere &s, int d, int *lo, int *hi,
                        bool *wrap) {
  const int nd = d == 0 ? v.nx : d == 1 ? v.ny : v.nz;
  *lo = (int)floor(s.center[d] - s.radius - 0.5) - 1;
  *hi = (int)ceil(s.center[d] + s.radius - 0.5) + 1;
  *wrap = v.periodic[d] != 0;
  if (*hi - *lo + 1 >= nd) {
    *lo = 0;
    *hi = nd - 1;
    *wrap = false;
  } else if (!*wrap) {
    if (*lo < 0) *lo = 0;
    if (*hi > nd - 1) *hi = nd - 1;
  }
}

MSC_DEV int box_coord(const msc_cu_view &v, int d, int i, bool wrap) {
  const int nd = d == 0 ? v.nx : d == 1 ? v.ny : v.nz;
  if (!wrap) return i;
  i %= nd;
  return i < 0 ? i + nd : i;
}

__global__ void stamp_spheres_kernel(msc_cu_view v, int32_t *owner) {
  const int s = blockIdx.x;
  const msc_solid_sphere sp = v.spheres[s];
  int lo[3], hi[3];
  bool wr[3];
  for (int d = 0; d < 3; d++) sphere_box(v, sp, d, &lo[d], &hi[d], &wr[d]);
  const long lx = hi[0] - lo[0] + 1, ly = hi[1] - lo[1] + 1, lz = hi[2] - lo[2] + 1;
  if (lx <= 0 || ly <= 0 || lz <= 0) return;
  for (long i = threadIdx.x; i < lx * ly * lz; i += blockDim.x) {
    const int x = box_coord(v, 0, lo[0] + (int)(i % lx), wr[0]);
    const int y = box_coord(v, 1, lo[1] + (int)((i / lx) % ly), wr[1]);
    const int z = box_coord(v, 2, lo[2] + (int)(i / (lx * ly)), wr[2]);
    const double xc[3] = {x + 0.5, y + 0.5, z + 0.5};
    double r2 = 0;
    for (int d = 0; d < 3; d++) {
      const double dd = cu_min_image(v, d, xc[d] - sp.center[d]);
      r2 += dd * dd;
    }
    if (r2 < sp.radius * sp.radius)
      atomicMin(&owner[(size_t)x + (size_t)v.nx * ((size_t)y + (size_t)v.ny * (size_t)z)], s);
  }
}

__global__ void finish_owner_kernel(msc_cu_view v, int32_t *owner, uint8_t *kind) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  int32_t o = owner[c];
  if (o == MSC_NO_OWNER) {
    o = -1;
    const double xc[3] = {x + 0.5, y + 0.5, z + 0.5};
    for (int p = 0; p < v.np; p++) {
      const msc_solid_plane *pl = &v.planes[p];
      const double nx = pl->normal[0] * xc[0] + pl->normal[1] * xc[1] + pl->normal[2] * xc[2];
      if (nx < pl->offset) {
        o = v.ns + p;
        break;
      }
    }
    owner[c] = o;
  }
  kind[c] = o >= 0 ? MSC_CELL_SOLID : MSC_CELL_FLUID;
}

/* neighbour of (x,y,z) along e, or -1 beyond a wall face */
MSC_DEV void cu_cell_xyz_of(const msc_cu_view &v, size_t c, int *x, int *y, int *z) {
  *x = (int)(c % (size_t)v.nx);
  *y = (int)((c / (size_t)v.nx) % (size_t)v.ny);
  *z = (int)(c / ((size_t)v.nx * (size_t)v.ny));
}

MSC_DEV long nbr_cell(const msc_cu_view &v, int x, int y, int z, int ex, int ey, int ez) {
  const int sx = cu_wrap(v, 0, x + ex), sy = cu_wrap(v, 1, y + ey), sz = cu_wrap(v, 2, z + ez);
  if (sx < 0 || sy < 0 || sz < 0) return -1;
  return (long)sx + (long)v.nx * ((long)sy + (long)v.ny * (long)sz);
}

/* Per fluid cell: the link mask (bit i set when the cell x - e_i, i a D3Q27 direction, is solid or beyond a
 * wall face; cu_pull) and the near-solid flag (a solid among the 26 neighbours: the boundary-aware path). */
__global__ void mask_kernel(msc_cu_view v, uint8_t *kind, uint32_t *mask) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  if (kind[c] == MSC_CELL_SOLID) {
    mask[c] = 0;
    return;
  }
  uint32_t m = 0;
  bool near = false;
  for (int a = 1; a < 27; a++) {
    const long s = nbr_cell(v, x, y, z, -lat_e(27, a, 0), -lat_e(27, a, 1), -lat_e(27, a, 2));
    if (s < 0) {
      m |= 1u << a;
    } else if (v.owner[s] >= 0) {
      m |= 1u << a;
      near = true;
    }
  }
  mask[c] = m;
  if (near) kind[c] = MSC_CELL_FLUID_NEAR_SOLID;
}

int msc_cu_build_mask(msc_cu *b, msc_error *err) {
  if (!b->mask) return 0;
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  mask_kernel<<<grid, bx, 0, b->stream>>>(msc_cu_make_view(b), b->kind, b->mask);
  MSC_CU_LAUNCHED("mask");
  return 0;
}

/* Newly uncovered cells get equilibrium g at the neighbours' mean p* and the wall velocity (the CPU's
 * refill, engine/lbm/boundary.c). The donors are fluid in the old and the new map, so no refilled cell reads
 * another and the g part is independent per cell. The phase part (book_phase_kernel) is not. */
template <int Q>
__global__ void refill_kernel(msc_cu_view v, const uint8_t *old_kind, const int32_t *old_owner, double *g) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  if (old_kind[c] != MSC_CELL_SOLID || v.kind[c] == MSC_CELL_SOLID) return;
  const size_t n = v.n;
  double p_sum = 0;
  int cnt = 0;
  for (int a = 1; a < 19; a++) {
    const long s = nbr_cell(v, x, y, z, lat_e(19, a, 0), lat_e(19, a, 1), lat_e(19, a, 2));
    if (s < 0 || old_kind[s] == MSC_CELL_SOLID || v.kind[s] == MSC_CELL_SOLID) continue;
    double pst = 0;
#pragma unroll
    for (int q = 0; q < Q; q++) pst += g[(size_t)q * n + (size_t)s];
    p_sum += pst;
    cnt++;
  }
  const double pst = cnt ? p_sum / cnt : 0.0;
  const double xc[3] = {x + 0.5, y + 0.5, z + 0.5};
  double uw[3];
  cu_wall_velocity(v, old_owner[c], xc, uw);
  const double uu = uw[0] * uw[0] + uw[1] * uw[1] + uw[2] * uw[2];
#pragma unroll
  for (int a = 0; a < Q; a++) {
    const double eu = lat_e(Q, a, 0) * uw[0] + lat_e(Q, a, 1) * uw[1] + lat_e(Q, a, 2) * uw[2];
    g[(size_t)a * n + c] = lat_w(Q, a) * (pst + 3.0 * eu + 4.5 * eu * eu - 1.5 * uu);
  }
}

/* phase content of cell c: the sum of its post-collision h (the CPU's phase_content) */
template <int QP> MSC_DEV double phase_content(const double *h, size_t n, size_t c) {
  double m = 0;
  for (int a = 0; a < QP; a++) m += h[(size_t)a * n + c];
  return m;
}

/* The phase content of a moving solid's changed cells, booked so that the sum of phi is unchanged
 * (docs/model.md section 5.3; the CPU's refill and book_covered): an uncovered cell takes the mean content
 * of its donors, each donor keeping 1 - 1/cnt of its own; then a covered cell hands its content to its fluid
 * neighbours, each up to phi = 1 (the rest to the interface band, spread_phase_kernel). Donors are scaled by
 * one refill and read by the next, and a cell can receive from several covered cells, so the result depends
 * on the order: one thread walks the changed cells in the CPU's order (x fastest, refills first, then covered
 * cells). The changed cells are a thin shell around the moving grains, listed in raster order by an
 * order-preserving compaction. */
template <int QP>
__global__ void book_phase_kernel(msc_cu_view v, const uint8_t *old_kind, const int32_t *old_owner,
                                  const int32_t *list, const int *count, double *h, double *stranded_out) {
  if (blockIdx.x != 0 || threadIdx.x != 0) return;
  const size_t n = v.n;
  const int m = *count;
  for (int i = 0; i < m; i++) {
    const size_t c = (size_t)list[i];
    if (old_kind[c] != MSC_CELL_SOLID || v.kind[c] == MSC_CELL_SOLID) continue;
    int x, y, z;
    cu_cell_xyz_of(v, c, &x, &y, &z);
    double phi_sum = 0;
    long donor[18];
    int cnt = 0;
    for (int a = 1; a < 19; a++) {
      const long s = nbr_cell(v, x, y, z, lat_e(19, a, 0), lat_e(19, a, 1), lat_e(19, a, 2));
      if (s < 0 || old_kind[s] == MSC_CELL_SOLID || v.kind[s] == MSC_CELL_SOLID) continue;
      phi_sum += phase_content<QP>(h, n, (size_t)s);
      donor[cnt++] = s;
    }
    const double phi = cnt ? phi_sum / cnt : 0.0;
    const double xc[3] = {x + 0.5, y + 0.5, z + 0.5};
    double uw[3];
    cu_wall_velocity(v, old_owner[c], xc, uw);
    for (int a = 0; a < QP; a++) {
      const double eu = lat_e(QP, a, 0) * uw[0] + lat_e(QP, a, 1) * uw[1] + lat_e(QP, a, 2) * uw[2];
      h[(size_t)a * n + c] = lat_w(QP, a) * phi * (1.0 + eu / lat_cs2(QP));
    }
    v.phi[cu_pad(v, x, y, z)] = phi;
    const double keep = cnt ? 1.0 - 1.0 / cnt : 1.0;
    for (int k = 0; k < cnt; k++)
      for (int a = 0; a < QP; a++) h[(size_t)a * n + (size_t)donor[k]] *= keep;
  }
  double stranded = 0;
  for (int i = 0; i < m; i++) {
    const size_t c = (size_t)list[i];
    if (old_kind[c] == MSC_CELL_SOLID || v.kind[c] != MSC_CELL_SOLID) continue;
    int x, y, z;
    cu_cell_xyz_of(v, c, &x, &y, &z);
    const double mc = phase_content<QP>(h, n, c);
    long to[18];
    double room[18], room_sum = 0;
    int cnt = 0;
    for (int a = 1; a < 19; a++) {
      const long s = nbr_cell(v, x, y, z, lat_e(19, a, 0), lat_e(19, a, 1), lat_e(19, a, 2));
      if (s < 0 || v.kind[s] == MSC_CELL_SOLID) continue;
      room[cnt] = fmax(0.0, 1.0 - phase_content<QP>(h, n, (size_t)s));
      room_sum += room[cnt];
      to[cnt++] = s;
    }
    if (cnt == 0) {
      stranded += mc;
      continue;
    }
    /* each neighbour takes what it has room for below phi = 1, the rest goes to the interface band (the
     * CPU's book_covered) */
    if (mc <= 0.0) {
      for (int k = 0; k < cnt; k++)
        for (int a = 0; a < QP; a++) h[(size_t)a * n + (size_t)to[k]] += lat_w(QP, a) * (mc / cnt);
      continue;
    }
    const double give = fmin(mc, room_sum);
    if (give > 0.0)
      for (int k = 0; k < cnt; k++) {
        const double dm = give * room[k] / room_sum;
        for (int a = 0; a < QP; a++) h[(size_t)a * n + (size_t)to[k]] += lat_w(QP, a) * dm;
      }
    stranded += mc - give;
  }
  *stranded_out = stranded;
}

/* sum over fluid cells of p (1 - p), p the clamped phase content, and the fluid cell count */
template <int QP>
__global__ void __launch_bounds__(MSC_CU_RED_THREADS)
    band_content_kernel(msc_cu_view v, const double *h, double *partial) {
  double val[2] = {0, 0};
  for (size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x; c < v.n;
       c += (size_t)gridDim.x * blockDim.x) {
    if (v.kind[c] == MSC_CELL_SOLID) continue;
    const double p = fmin(fmax(phase_content<QP>(h, v.n, c), 0.0), 1.0);
    val[0] += p * (1.0 - p);
    val[1] += 1;
  }
  cu_block_reduce<2>(val, 0u, partial);
}

/* what the covered cells could not hand to their neighbours goes to the fluid in proportion to p (1 - p), in
 * equal shares when there is no interface (the CPU's spread_over_interface) */
template <int QP>
__global__ void spread_phase_kernel(msc_cu_view v, double *h, const double *stranded, double wsum,
                                    double fluid) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  if (v.kind[c] == MSC_CELL_SOLID) return;
  const double p = fmin(fmax(phase_content<QP>(h, v.n, c), 0.0), 1.0);
  const double dm = *stranded * (wsum > 1e-12 ? p * (1.0 - p) / wsum : 1.0 / fluid);
  for (int a = 0; a < QP; a++) h[(size_t)a * v.n + c] += lat_w(QP, a) * dm;
}

__global__ void changed_flags_kernel(size_t n, const uint8_t *old_kind, const uint8_t *kind, int32_t *idx,
                                     uint8_t *flag) {
  const size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x;
  if (c >= n) return;
  idx[c] = (int32_t)c;
  flag[c] = (old_kind[c] == MSC_CELL_SOLID) != (kind[c] == MSC_CELL_SOLID);
}

static size_t align256(size_t x) {
  return (x + 255) / 256 * 256;
}

/* the phase-content booking of the changed cells (see book_phase_kernel), in the scratch buffer after the
 * old map; *changed: some cell changed */
static int book_phase(msc_cu *b, const uint8_t *old_kind, const int32_t *old_owner, char *scratch,
                      size_t scratch_bytes, size_t used, bool *changed, msc_error *err) {
  const size_t n = b->n;
  int32_t *idx = (int32_t *)(scratch + used);
  used = align256(used + n * sizeof *idx);
  uint8_t *flag = (uint8_t *)(scratch + used);
  used = align256(used + n);
  int32_t *list = (int32_t *)(scratch + used);
  used = align256(used + n * sizeof *list);
  int *count = (int *)(scratch + used);
  double *stranded = (double *)(scratch + used + 64);
  used = align256(used + 128);
  size_t temp_bytes = 0;
  MSC_CU(cub::DeviceSelect::Flagged(NULL, temp_bytes, idx, flag, list, count, (int64_t)n, b->stream));
  if (used + temp_bytes > scratch_bytes)
    return msc_error_set(err, "", "cuda set_solids: scratch too small for the changed-cell list (%zu bytes)",
                         used + temp_bytes);
  changed_flags_kernel<<<(unsigned)((n + 255) / 256), 256, 0, b->stream>>>(n, old_kind, b->kind, idx, flag);
  MSC_CU_LAUNCHED("changed_flags");
  MSC_CU(
      cub::DeviceSelect::Flagged(scratch + used, temp_bytes, idx, flag, list, count, (int64_t)n, b->stream));
  int hcount = 0;
  MSC_CU(cudaMemcpyAsync(&hcount, count, sizeof hcount, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  *changed = hcount > 0;
  if (!hcount || !b->two_phase) return 0;
  const msc_cu_view v = msc_cu_make_view(b);
  double *h = b->h[b->cur];
  if (b->qp == 7)
    book_phase_kernel<7><<<1, 1, 0, b->stream>>>(v, old_kind, old_owner, list, count, h, stranded);
  else
    book_phase_kernel<15><<<1, 1, 0, b->stream>>>(v, old_kind, old_owner, list, count, h, stranded);
  MSC_CU_LAUNCHED("book_phase");
  double hs = 0;
  MSC_CU(cudaMemcpyAsync(&hs, stranded, sizeof hs, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  if (hs == 0.0) return 0;
  if (b->qp == 7)
    band_content_kernel<7><<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, h, b->partial);
  else
    band_content_kernel<15><<<MSC_CU_RED_BLOCKS, MSC_CU_RED_THREADS, 0, b->stream>>>(v, h, b->partial);
  MSC_CU_LAUNCHED("band_content");
  double r[2];
  if (msc_cu_finish(b, 2, 0u, r, err)) return -1;
  const double wsum = r[0], fluid = r[1];
  if (fluid <= 0) return 0;
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  if (b->qp == 7)
    spread_phase_kernel<7><<<grid, bx, 0, b->stream>>>(v, h, stranded, wsum, fluid);
  else
    spread_phase_kernel<15><<<grid, bx, 0, b->stream>>>(v, h, stranded, wsum, fluid);
  MSC_CU_LAUNCHED("spread_phase");
  return 0;
}

/* Boundary links into each sphere, one thread per sphere scanning its box in z, y, x order, so each sphere's
 * links come in a fixed order and the force sums are deterministic. count: pass 0; fill: pass 1. */
__global__ void links_kernel(msc_cu_view v, int q, const int64_t *start, int64_t *count, int32_t *cell,
                             int8_t *dir) {
  const int s = blockIdx.x * blockDim.x + threadIdx.x;
  if (s >= v.ns) return;
  const msc_solid_sphere sp = v.spheres[s];
  int lo[3], hi[3];
  bool wr[3];
  for (int d = 0; d < 3; d++) sphere_box(v, sp, d, &lo[d], &hi[d], &wr[d]);
  int64_t k = start ? start[s] : 0;
  for (int zz = lo[2]; zz <= hi[2]; zz++)
    for (int yy = lo[1]; yy <= hi[1]; yy++)
      for (int xx = lo[0]; xx <= hi[0]; xx++) {
        const int x = box_coord(v, 0, xx, wr[0]), y = box_coord(v, 1, yy, wr[1]),
                  z = box_coord(v, 2, zz, wr[2]);
        const size_t c = (size_t)x + (size_t)v.nx * ((size_t)y + (size_t)v.ny * (size_t)z);
        if (v.kind[c] != MSC_CELL_FLUID_NEAR_SOLID) continue;
        for (int a = 1; a < q; a++) {
          const long t = q == 27 ? nbr_cell(v, x, y, z, lat_e(27, a, 0), lat_e(27, a, 1), lat_e(27, a, 2))
                                 : nbr_cell(v, x, y, z, lat_e(19, a, 0), lat_e(19, a, 1), lat_e(19, a, 2));
          if (t < 0 || v.owner[t] != s) continue;
          if (cell) {
            cell[k] = (int32_t)c;
            dir[k] = (int8_t)a;
          }
          k++;
        }
      }
  if (count) count[s] = k;
}

static int build_links(msc_cu *b, msc_error *err) {
  const int ns = b->n_spheres;
  if (b->link_cell) MSC_CU(cudaFree(b->link_cell));
  if (b->link_a) MSC_CU(cudaFree(b->link_a));
  b->link_cell = NULL;
  b->link_a = NULL;
  b->n_links = 0;
  if (b->link_start) MSC_CU(cudaFree(b->link_start));
  b->link_start = NULL;
  if (!ns) return 0;
  MSC_CU(cudaMalloc((void **)&b->link_start, ((size_t)ns + 1) * sizeof *b->link_start));
  int64_t *hc = (int64_t *)malloc(((size_t)ns + 1) * sizeof *hc);
  if (!hc) return msc_error_set(err, "", "out of host memory for %d link counts", ns);
  const msc_cu_view v = msc_cu_make_view(b);
  const unsigned nb = (unsigned)((ns + 63) / 64);
  links_kernel<<<nb, 64, 0, b->stream>>>(v, b->q, NULL, b->link_start + 1, NULL, NULL);
  cudaError_t e = cudaPeekAtLastError();
  if (e == cudaSuccess)
    e = cudaMemcpyAsync(hc + 1, b->link_start + 1, (size_t)ns * sizeof *hc, cudaMemcpyDeviceToHost,
                        b->stream);
  if (e == cudaSuccess) e = cudaStreamSynchronize(b->stream);
  if (e != cudaSuccess) {
    free(hc);
    return msc_cu_fail(err, e, "counting boundary links", __FILE__, __LINE__);
  }
  hc[0] = 0;
  for (int s = 0; s < ns; s++) hc[s + 1] += hc[s];
  b->n_links = (size_t)hc[ns];
  e = cudaMemcpyAsync(b->link_start, hc, ((size_t)ns + 1) * sizeof *hc, cudaMemcpyHostToDevice, b->stream);
  if (e == cudaSuccess) e = cudaStreamSynchronize(b->stream);
  free(hc);
  if (e != cudaSuccess) return msc_cu_fail(err, e, "uploading link offsets", __FILE__, __LINE__);
  if (!b->n_links) return 0;
  MSC_CU(cudaMalloc((void **)&b->link_cell, b->n_links * sizeof *b->link_cell));
  MSC_CU(cudaMalloc((void **)&b->link_a, b->n_links * sizeof *b->link_a));
  links_kernel<<<nb, 64, 0, b->stream>>>(v, b->q, b->link_start, NULL, b->link_cell, b->link_a);
  MSC_CU_LAUNCHED("links");
  return 0;
}

/* device arrays of bodies: grown when needed, cos(theta) computed here with the host's libm (as the CPU) */
static int upload_bodies(msc_cu *b, const msc_solids *solids, msc_error *err) {
  const int ns = solids ? solids->n_spheres : 0, np = solids ? solids->n_planes : 0;
  if (ns > b->cap_spheres) {
    if (b->spheres) MSC_CU(cudaFree(b->spheres));
    if (b->sphere_cos) MSC_CU(cudaFree(b->sphere_cos));
    if (b->sphere_out) MSC_CU(cudaFree(b->sphere_out));
    b->spheres = NULL, b->sphere_cos = NULL, b->sphere_out = NULL, b->cap_spheres = 0;
    MSC_CU(cudaMalloc((void **)&b->spheres, (size_t)ns * sizeof *b->spheres));
    MSC_CU(cudaMalloc((void **)&b->sphere_cos, (size_t)ns * sizeof *b->sphere_cos));
    MSC_CU(cudaMalloc((void **)&b->sphere_out, (size_t)ns * MSC_CU_SPHERE_OUT * sizeof *b->sphere_out));
    b->cap_spheres = ns;
  }
  if (np > b->cap_planes) {
    if (b->planes) MSC_CU(cudaFree(b->planes));
    if (b->plane_cos) MSC_CU(cudaFree(b->plane_cos));
    b->planes = NULL, b->plane_cos = NULL, b->cap_planes = 0;
    MSC_CU(cudaMalloc((void **)&b->planes, (size_t)np * sizeof *b->planes));
    MSC_CU(cudaMalloc((void **)&b->plane_cos, (size_t)np * sizeof *b->plane_cos));
    b->cap_planes = np;
  }
  b->n_spheres = ns;
  b->n_planes = np;
  /* the moving-wall term is exactly +0 when no body moves: then the kernels skip it */
  b->moving = false;
  for (int i = 0; i < ns; i++)
    for (int d = 0; d < 3; d++)
      if (solids->spheres[i].velocity[d] != 0 || solids->spheres[i].angular_velocity[d] != 0)
        b->moving = true;
  for (int i = 0; i < np; i++)
    for (int d = 0; d < 3; d++)
      if (solids->planes[i].velocity[d] != 0) b->moving = true;
  const int nc = ns + np;
  double *cosv = (double *)malloc((size_t)(nc ? nc : 1) * sizeof *cosv);
  if (!cosv) return msc_error_set(err, "", "out of host memory for %d bodies", nc);
  for (int s = 0; s < ns; s++) cosv[s] = cos(solids->spheres[s].contact_angle_deg * M_PI / 180.0);
  for (int p = 0; p < np; p++) cosv[ns + p] = cos(solids->planes[p].contact_angle_deg * M_PI / 180.0);
  cudaError_t e = cudaSuccess;
  if (ns)
    e = cudaMemcpyAsync(b->spheres, solids->spheres, (size_t)ns * sizeof *b->spheres, cudaMemcpyHostToDevice,
                        b->stream);
  if (e == cudaSuccess && ns)
    e = cudaMemcpyAsync(b->sphere_cos, cosv, (size_t)ns * sizeof *cosv, cudaMemcpyHostToDevice, b->stream);
  if (e == cudaSuccess && np)
    e = cudaMemcpyAsync(b->planes, solids->planes, (size_t)np * sizeof *b->planes, cudaMemcpyHostToDevice,
                        b->stream);
  if (e == cudaSuccess && np)
    e = cudaMemcpyAsync(b->plane_cos, cosv + ns, (size_t)np * sizeof *cosv, cudaMemcpyHostToDevice,
                        b->stream);
  if (e == cudaSuccess) e = cudaStreamSynchronize(b->stream);
  free(cosv);
  if (e != cudaSuccess) return msc_cu_fail(err, e, "uploading solid bodies", __FILE__, __LINE__);
  return 0;
}

int msc_cu_set_solids(msc_cu *b, const msc_solids *solids, msc_error *err) {
  const int ns = solids ? solids->n_spheres : 0, np = solids ? solids->n_planes : 0;
  for (int d = 0; d < 3; d++)
    for (int s = 0; s < 2; s++)
      b->face_cos[d][s] = solids ? cos(solids->face_contact_angle_deg[d][s] * M_PI / 180.0) : 0.0;
  if (!b->plan.solids) {
    if (ns || np)
      return msc_error_set(err, "", "the plan has no solids but %d spheres and %d planes were given", ns, np);
    return 0; /* no solid map: the ghosts are the domain faces' only, filled with the halo */
  }
  MSC_CU(cudaSetDevice(b->device));
  if (upload_bodies(b, solids, err)) return -1;
  const size_t n = b->n;
  const bool had_map = b->step > 0 || b->phi_fresh;
  size_t scratch_bytes = 0;
  uint8_t *old_kind = NULL;
  int32_t *old_owner = NULL;
  if (had_map) {
    /* the old map and owners, then book_phase's lists (index, flag, selection: 9 bytes per cell) and cub's
     * temporary storage */
    size_t temp_bytes = 0;
    MSC_CU(cub::DeviceSelect::Flagged(NULL, temp_bytes, (int32_t *)NULL, (uint8_t *)NULL, (int32_t *)NULL,
                                      (int *)NULL, (int64_t)n, b->stream));
    const size_t need = align256(((n + 15) / 16) * 16 + n * sizeof(int32_t)) + align256(n * sizeof(int32_t)) +
                        align256(n) + align256(n * sizeof(int32_t)) + align256(128) + temp_bytes;
    void *sp;
    if (msc_cu_scratch(b, need, &sp, &scratch_bytes, err)) return -1;
    old_kind = (uint8_t *)sp;
    old_owner = (int32_t *)(old_kind + ((n + 15) / 16) * 16);
    MSC_CU(cudaMemcpyAsync(old_kind, b->kind, n, cudaMemcpyDeviceToDevice, b->stream));
    MSC_CU(cudaMemcpyAsync(old_owner, b->owner, n * sizeof *old_owner, cudaMemcpyDeviceToDevice, b->stream));
  }
  MSC_CU(cudaMemsetAsync(b->owner, 0x7f, n * sizeof *b->owner, b->stream));
  msc_cu_view v = msc_cu_make_view(b);
  if (ns) {
    stamp_spheres_kernel<<<ns, 256, 0, b->stream>>>(v, b->owner);
    MSC_CU_LAUNCHED("stamp_spheres");
  }
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  finish_owner_kernel<<<grid, bx, 0, b->stream>>>(v, b->owner, b->kind);
  MSC_CU_LAUNCHED("finish_owner");
  if (msc_cu_build_mask(b, err)) return -1;
  if (had_map) {
    double *g = b->g[b->cur];
    if (b->q == 19)
      refill_kernel<19><<<grid, bx, 0, b->stream>>>(v, old_kind, old_owner, g);
    else
      refill_kernel<27><<<grid, bx, 0, b->stream>>>(v, old_kind, old_owner, g);
    MSC_CU_LAUNCHED("refill");
    bool changed = false;
    const size_t used = align256((size_t)((char *)(old_owner + n) - (char *)old_kind));
    if (book_phase(b, old_kind, old_owner, (char *)old_kind, scratch_bytes, used, &changed, err)) return -1;
    /* phi is gathered again with the new map, so the next collision sees the booked contents */
    if (changed) b->phi_fresh = false;
  }
  if (build_links(b, err)) return -1;
  if (b->plan.wetting && msc_cu_build_ghosts(b, err)) return -1;
  MSC_CU(cudaStreamSynchronize(b->stream));
  return 0;
}
