/* Wetting by the geometric contact-angle condition through ghost phi (docs/model.md section 6), as in
 * engine/lbm/wetting.c: a solid cell next to fluid takes phi_s = logistic(logit(phi_probe) + shift),
 * phi_probe interpolated over the fluid corners around a probe point along the wall normal. The ghost list is
 * built on the device (one thread per cell, appended through an atomic counter: the order of ghosts is
 * irrelevant, each is independent), then the halo of the padded phi grid is filled axis by axis. */
#include <string.h>

#include "cuda/cell.cuh"

#define MSC_WETTING_PROBE_BEYOND 0.0 /* the CPU's value: engine/lbm/wetting.c */

MSC_DEV double logit_clamped(double p) {
  p = fmin(fmax(p, 1e-6), 1.0 - 1e-6);
  return log(p / (1.0 - p));
}

MSC_DEV double logistic(double s) {
  return 1.0 / (1.0 + exp(-s));
}

/* wrap of an arbitrary offset along axis d, -1 beyond a wall (the CPU's wrap_axis) */
MSC_DEV int wrap_any(const msc_cu_view &v, int d, int i) {
  const int nd = d == 0 ? v.nx : d == 1 ? v.ny : v.nz;
  if (i >= 0 && i < nd) return i;
  if (!v.periodic[d]) return -1;
  i %= nd;
  return i < 0 ? i + nd : i;
}

MSC_DEV bool fluid_at(const msc_cu_view &v, int x, int y, int z) {
  return v.kind[(size_t)x + (size_t)v.nx * ((size_t)y + (size_t)v.ny * (size_t)z)] != MSC_CELL_SOLID;
}

__global__ void ghost_build_kernel(msc_cu_view v, const double *sphere_cos, const double *plane_cos,
                                   double width, msc_cu_ghosts out, unsigned long long *counter) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  if (v.kind[c] != MSC_CELL_SOLID) return;
  bool next_to_fluid = false;
  for (int a = 1; a < 27 && !next_to_fluid; a++) {
    const int sx = wrap_any(v, 0, x + lat_e(27, a, 0)), sy = wrap_any(v, 1, y + lat_e(27, a, 1)),
              sz = wrap_any(v, 2, z + lat_e(27, a, 2));
    if (sx >= 0 && sy >= 0 && sz >= 0 && fluid_at(v, sx, sy, sz)) next_to_fluid = true;
  }
  if (!next_to_fluid) return;
  const unsigned long long k = atomicAdd(counter, 1ull);
  if (!out.pad) return;
  struct {
    int64_t pad, corner[8];
    double weight[8], shift;
    int n_corners;
  } gh;
  const double xc[3] = {x + 0.5, y + 0.5, z + 0.5};
  double nw[3], depth, cth;
  const int owner = v.owner[c];
  if (owner < v.ns) {
    const msc_solid_sphere *s = &v.spheres[owner];
    double r[3], rn = 0;
    for (int d = 0; d < 3; d++) {
      r[d] = cu_min_image(v, d, xc[d] - s->center[d]);
      rn += r[d] * r[d];
    }
    rn = sqrt(rn);
    if (rn < 1e-9) {
      nw[0] = 0, nw[1] = 0, nw[2] = 1;
    } else {
      for (int d = 0; d < 3; d++) nw[d] = r[d] / rn;
    }
    depth = s->radius - rn;
    cth = sphere_cos[owner];
  } else {
    const msc_solid_plane *p = &v.planes[owner - v.ns];
    for (int d = 0; d < 3; d++) nw[d] = p->normal[d];
    depth = p->offset - (nw[0] * xc[0] + nw[1] * xc[1] + nw[2] * xc[2]);
    cth = plane_cos[owner - v.ns];
  }
  double dist = fmax(depth, 0.0) + MSC_WETTING_PROBE_BEYOND;
  const double xp[3] = {xc[0] + dist * nw[0], xc[1] + dist * nw[1], xc[2] + dist * nw[2]};
  int i0[3];
  double f[3];
  for (int d = 0; d < 3; d++) {
    const double xi = xp[d] - 0.5;
    i0[d] = (int)floor(xi);
    f[d] = xi - i0[d];
  }
  double wsum = 0, corner_dist[8];
  bool fallback = false;
  gh.n_corners = 0;
  for (int m = 0; m < 8; m++) {
    const int o[3] = {m & 1, (m >> 1) & 1, (m >> 2) & 1};
    const int cx = wrap_any(v, 0, i0[0] + o[0]), cy = wrap_any(v, 1, i0[1] + o[1]),
              cz = wrap_any(v, 2, i0[2] + o[2]);
    if (cx < 0 || cy < 0 || cz < 0 || !fluid_at(v, cx, cy, cz)) continue;
    const double w = (o[0] ? f[0] : 1 - f[0]) * (o[1] ? f[1] : 1 - f[1]) * (o[2] ? f[2] : 1 - f[2]);
    if (w <= 1e-12) continue;
    gh.corner[gh.n_corners] = (int64_t)cu_pad(v, cx, cy, cz);
    gh.weight[gh.n_corners] = w;
    corner_dist[gh.n_corners] = (i0[0] + o[0] + 0.5 - xc[0]) * nw[0] + (i0[1] + o[1] + 0.5 - xc[1]) * nw[1] +
                                (i0[2] + o[2] + 0.5 - xc[2]) * nw[2];
    gh.n_corners++;
    wsum += w;
  }
  if (gh.n_corners == 0) {
    /* no fluid corner around the probe: the fluid neighbour best aligned with the normal */
    double best = -2;
    for (int a = 1; a < 27; a++) {
      const int sx = wrap_any(v, 0, x + lat_e(27, a, 0)), sy = wrap_any(v, 1, y + lat_e(27, a, 1)),
                sz = wrap_any(v, 2, z + lat_e(27, a, 2));
      if (sx < 0 || sy < 0 || sz < 0 || !fluid_at(v, sx, sy, sz)) continue;
      const double en = lat_e(27, a, 0) * nw[0] + lat_e(27, a, 1) * nw[1] + lat_e(27, a, 2) * nw[2];
      if (en > best) {
        best = en;
        gh.corner[0] = (int64_t)cu_pad(v, sx, sy, sz);
      }
    }
    gh.n_corners = 1;
    gh.weight[0] = 1.0;
    fallback = true;
    wsum = 1.0;
    dist = fmax(best, 0.0);
  }
  for (int m = 0; m < gh.n_corners; m++) gh.weight[m] /= wsum;
  gh.pad = (int64_t)cu_pad(v, x, y, z);
  /* the renormalised weights move the effective probe: the weighted normal distance of the sampled corners */
  if (!fallback) {
    dist = 0;
    for (int m = 0; m < gh.n_corners; m++) dist += gh.weight[m] * corner_dist[m];
  }
  gh.shift = dist * cth * 4.0 / width;
  out.pad[k] = gh.pad;
  out.shift[k] = gh.shift;
  out.nc[k] = (uint8_t)gh.n_corners;
  for (int m = 0; m < gh.n_corners; m++) {
    out.corner[(size_t)m * out.cap + k] = gh.corner[m];
    out.weight[(size_t)m * out.cap + k] = gh.weight[m];
  }
}

int msc_cu_build_ghosts(msc_cu *b, msc_error *err) {
  if (b->ghost_buf) MSC_CU(cudaFree(b->ghost_buf));
  b->ghost_buf = NULL;
  memset(&b->ghosts, 0, sizeof b->ghosts);
  b->n_ghosts = 0;
  if (!b->kind) return 0;
  const msc_cu_view v = msc_cu_make_view(b);
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  unsigned long long count = 0;
  for (int pass = 0; pass < 2; pass++) {
    MSC_CU(cudaMemsetAsync(b->counter, 0, sizeof *b->counter, b->stream));
    ghost_build_kernel<<<grid, bx, 0, b->stream>>>(v, b->sphere_cos, b->plane_cos, b->lat.width_lat,
                                                   b->ghosts, b->counter);
    MSC_CU_LAUNCHED("ghost_build");
    if (pass == 1) break;
    MSC_CU(cudaMemcpyAsync(&count, b->counter, sizeof count, cudaMemcpyDeviceToHost, b->stream));
    MSC_CU(cudaStreamSynchronize(b->stream));
    if (!count) return 0;
    /* per ghost: pad, 8 corners, 8 weights, shift (8 bytes each), corner count (1) */
    const size_t bytes = count * (18 * 8 + 1);
    MSC_CU(cudaMalloc(&b->ghost_buf, bytes));
    char *p = (char *)b->ghost_buf;
    b->ghosts.cap = count;
    b->ghosts.pad = (int64_t *)p;
    b->ghosts.corner = b->ghosts.pad + count;
    b->ghosts.weight = (double *)(b->ghosts.corner + 8 * count);
    b->ghosts.shift = b->ghosts.weight + 8 * count;
    b->ghosts.nc = (uint8_t *)(b->ghosts.shift + count);
  }
  MSC_CU(cudaStreamSynchronize(b->stream));
  b->n_ghosts = count;
  return 0;
}

/* Each ghost reads only fluid cells (its corners) and writes its own solid cell: independent ghosts. */
__global__ void ghost_fill_kernel(msc_cu_view v, msc_cu_ghosts gh, size_t ng) {
  const size_t i = (size_t)blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= ng) return;
  double pf = 0;
  const int nc = gh.nc[i];
  for (int m = 0; m < nc; m++)
    pf += gh.weight[(size_t)m * gh.cap + i] * v.phi[gh.corner[(size_t)m * gh.cap + i]];
  v.phi[gh.pad[i]] = logistic(logit_clamped(pf) + gh.shift[i]);
}

/* one face pair of the halo along axis d; axes before d are covered over their padded range, so edges and
 * corners follow (the CPU's fill_halo) */
__global__ void halo_kernel(msc_cu_view v, int d, double sh_lo, double sh_hi) {
  const int n[3] = {v.nx, v.ny, v.nz};
  const int d1 = (d + 1) % 3, d2 = (d + 2) % 3;
  const int lo1 = d1 < d ? -1 : 0, hi1 = d1 < d ? n[d1] : n[d1] - 1;
  const int lo2 = d2 < d ? -1 : 0, hi2 = d2 < d ? n[d2] : n[d2] - 1;
  const long len1 = hi1 - lo1 + 1, len2 = hi2 - lo2 + 1;
  const long i = (long)blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= len1 * len2) return;
  int p[3];
  p[d1] = lo1 + (int)(i % len1);
  p[d2] = lo2 + (int)(i / len1);
  p[d] = -1;
  const size_t g_lo = cu_pad(v, p[0], p[1], p[2]);
  p[d] = n[d];
  const size_t g_hi = cu_pad(v, p[0], p[1], p[2]);
  p[d] = 0;
  const size_t first = cu_pad(v, p[0], p[1], p[2]);
  p[d] = n[d] - 1;
  const size_t last = cu_pad(v, p[0], p[1], p[2]);
  double *phi = v.phi;
  if (v.periodic[d]) {
    phi[g_lo] = phi[last];
    phi[g_hi] = phi[first];
  } else {
    phi[g_lo] = logistic(logit_clamped(phi[first]) + sh_lo);
    phi[g_hi] = logistic(logit_clamped(phi[last]) + sh_hi);
  }
}

int msc_cu_fill_ghosts(msc_cu *b, msc_error *err) {
  const msc_cu_view v = msc_cu_make_view(b);
  if (b->n_ghosts) {
    const unsigned nb = (unsigned)((b->n_ghosts + 127) / 128);
    ghost_fill_kernel<<<nb, 128, 0, b->stream>>>(v, b->ghosts, b->n_ghosts);
    MSC_CU_LAUNCHED("ghost_fill");
  }
  const double fw = 4.0 / b->lat.width_lat;
  const long n[3] = {b->nx, b->ny, b->nz};
  for (int d = 0; d < 3; d++) {
    const int d1 = (d + 1) % 3, d2 = (d + 2) % 3;
    const long len1 = n[d1] + (d1 < d ? 2 : 0), len2 = n[d2] + (d2 < d ? 2 : 0);
    const long count = len1 * len2;
    halo_kernel<<<(unsigned)((count + 255) / 256), 256, 0, b->stream>>>(v, d, b->face_cos[d][0] * fw,
                                                                        b->face_cos[d][1] * fw);
    MSC_CU_LAUNCHED("halo");
  }
  return 0;
}
