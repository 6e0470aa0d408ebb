/* The CUDA backend: allocation of what the plan turns on, initial fields, the step loop, checkpoints and the
 * ops table. Kernels live one concern per file (collide_hydro.cu, collide_phase.cu, wetting.cu, solids.cu,
 * forces.cu, reduce.cu, fields.cu, volume.cu). Streaming: in place by default (one copy of each set, AA
 * pattern, inplace.cu), or A/B buffers with pull like the CPU reference (msc_cuda_set_streaming). Every
 * operation between steps that touches populations first brings them back to the CPU's layout
 * (msc_cu_canonical), so checkpoints, refill, forces and reductions see what the A/B path sees. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cuda/cuda_info.h"
#include "cuda/reduce.cuh"

int msc_cu_fail(msc_error *err, cudaError_t e, const char *what, const char *file, int line) {
  const char *base = strrchr(file, '/');
  return msc_error_set(err, "", "cuda: %s failed: %s (%s) at %s:%d", what, cudaGetErrorString(e),
                       cudaGetErrorName(e), base ? base + 1 : file, line);
}

msc_cu_view msc_cu_make_view(const msc_cu *b) {
  msc_cu_view v;
  memset(&v, 0, sizeof v);
  const msc_lattice_params *l = &b->lat;
  v.nx = b->nx, v.ny = b->ny, v.nz = b->nz;
  for (int d = 0; d < 3; d++) v.periodic[d] = l->boundary[d] == MSC_BOUNDARY_PERIODIC;
  v.n = b->n;
  v.spx = b->spx, v.spy = b->spy;
  v.gs = b->g[b->cur];
  v.hs = b->two_phase ? b->h[b->cur] : NULL;
  v.phi = b->phi;
  v.kind = b->kind;
  v.mask = b->mask;
  v.owner = b->owner;
  v.spheres = b->spheres;
  v.ns = b->n_spheres;
  v.planes = b->planes;
  v.np = b->n_planes;
  v.moving = b->moving;
  v.mask_interior = b->sweep_mask_interior;
  v.mrt = l->collision == MSC_COLLISION_MRT;
  v.layout = b->layout;
  /* the CPU's msc_kparams_make, term by term */
  const bool two = b->two_phase;
  msc_cu_kparams *k = &v.k;
  k->rho_g = two ? l->rho_gas_lat : l->rho_liquid_lat;
  k->drho = two ? l->rho_liquid_lat - l->rho_gas_lat : 0.0;
  k->beta = l->beta_lat;
  k->kappa = l->kappa_lat;
  k->nu_l = l->nu_liquid_lat;
  k->nu_g = two ? l->nu_gas_lat : l->nu_liquid_lat;
  k->mu_l = l->rho_liquid_lat * k->nu_l;
  k->mu_g = (two ? l->rho_gas_lat : l->rho_liquid_lat) * k->nu_g;
  k->inv_mu_l = 1.0 / k->mu_l;
  k->inv_mu_g = 1.0 / k->mu_g;
  k->harmonic = l->viscosity_interpolation == MSC_VISC_HARMONIC;
  k->link_force = two && l->density_link_force != 0;
  k->omega_phase = two ? 1.0 / l->tau_phase : 0.0;
  k->tau_phase_m_half = two ? l->tau_phase - 0.5 : 0.0;
  k->four_over_w = two ? 4.0 / l->width_lat : 0.0;
  for (int d = 0; d < 3; d++) {
    k->grav[d] = b->plan.body_force ? l->gravity_lat[d] : 0.0;
    k->fext[d] = l->body_force_lat[d];
  }
  k->rho_ref = b->rho_ref;
  return v;
}

int msc_cu_scratch(msc_cu *b, size_t need, void **p, size_t *bytes, msc_error *err) {
  *p = NULL;
  *bytes = 0;
  if (!b->inplace) {
    const size_t have = (size_t)b->q * b->n * sizeof(double);
    if (need > have)
      return msc_error_set(err, "", "cuda: scratch of %zu bytes needed, the idle buffer has %zu", need, have);
    *p = b->g[1 - b->cur];
    *bytes = have;
    return 0;
  }
  if (b->scratch_bytes < need) {
    if (b->scratch) MSC_CU(cudaFree(b->scratch));
    b->scratch = NULL;
    b->scratch_bytes = 0;
    const cudaError_t e = cudaMalloc(&b->scratch, need);
    if (e != cudaSuccess) {
      b->scratch = NULL;
      return msc_error_set(err, "", "cuda: out of device memory for %zu bytes of scratch: %s", need,
                           cudaGetErrorString(e));
    }
    b->scratch_bytes = need;
  }
  *p = b->scratch;
  *bytes = b->scratch_bytes;
  return 0;
}

static void scratch_release(msc_cu *b) {
  if (b->scratch) cudaFree(b->scratch);
  b->scratch = NULL;
  b->scratch_bytes = 0;
}

static void cu_destroy(msc_backend *b) {
  if (!b) return;
  cudaSetDevice(b->device);
  /* errors while tearing down cannot be reported (destroy returns nothing); every pointer is freed anyway */
  void *ptrs[] = {b->g[0],       b->g[1],       b->h[0],      b->h[1],      b->phi,
                  b->kind,       b->mask,       b->owner,     b->spheres,   b->planes,
                  b->sphere_cos, b->plane_cos,  b->ghost_buf, b->link_cell, b->link_a,
                  b->link_start, b->sphere_out, b->partial,   b->counter,   b->scratch};
  for (size_t i = 0; i < sizeof ptrs / sizeof ptrs[0]; i++)
    if (ptrs[i]) cudaFree(ptrs[i]);
  if (b->stream) cudaStreamDestroy(b->stream);
  free(b);
}

static int q_of(msc_lattice_kind k) {
  return k == MSC_LATTICE_D3Q19 ? 19 : k == MSC_LATTICE_D3Q27 ? 27 : k == MSC_LATTICE_D3Q7 ? 7 : 15;
}

static int alloc(msc_cu *b, void **p, size_t bytes, const char *what, msc_error *err) {
  const cudaError_t e = cudaMalloc(p, bytes);
  if (e != cudaSuccess) {
    *p = NULL;
    size_t fr = 0, tot = 0;
    cudaMemGetInfo(&fr, &tot);
    return msc_error_set(err, "",
                         "cuda: out of device memory for %s (%zu bytes; %zu of %zu free on device %d): %s",
                         what, bytes, fr, tot, b->device, cudaGetErrorString(e));
  }
  return 0;
}

static int cu_create_inner(msc_cu *b, const msc_lattice_params *lat, const msc_plan *plan, msc_error *err) {
  const size_t n = b->n;
  const bool two = b->two_phase;
  MSC_CU(cudaStreamCreateWithFlags(&b->stream, cudaStreamNonBlocking));
  for (int i = 0; i < (b->inplace ? 1 : 2); i++) {
    if (alloc(b, (void **)&b->g[i], (size_t)b->q * n * sizeof(double), "hydrodynamic populations", err))
      return -1;
    if (two &&
        alloc(b, (void **)&b->h[i], (size_t)b->qp * n * sizeof(double), "phase-field populations", err))
      return -1;
  }
  if (two) {
    b->spx = (size_t)b->nx + 2;
    b->spy = b->spx * ((size_t)b->ny + 2);
    b->npad = b->spy * ((size_t)b->nz + 2);
    if (alloc(b, (void **)&b->phi, b->npad * sizeof(double), "phi", err)) return -1;
    MSC_CU(cudaMemsetAsync(b->phi, 0, b->npad * sizeof(double), b->stream));
  }
  if (plan->solids) {
    if (alloc(b, (void **)&b->kind, n, "solid map", err)) return -1;
    if (alloc(b, (void **)&b->owner, n * sizeof *b->owner, "solid owners", err)) return -1;
    MSC_CU(cudaMemsetAsync(b->kind, 0, n, b->stream));
    MSC_CU(cudaMemsetAsync(b->owner, 0xff, n * sizeof *b->owner, b->stream)); /* -1: fluid */
    if (alloc(b, (void **)&b->mask, n * sizeof *b->mask, "solid link mask", err)) return -1;
    if (msc_cu_build_mask(b, err)) return -1; /* the wall faces' links, before any set_solids */
  }
  if (alloc(b, (void **)&b->partial, (MSC_CU_RED_BLOCKS + 1) * MSC_CU_RED_SLOTS * sizeof(double),
            "reductions", err))
    return -1;
  if (alloc(b, (void **)&b->counter, sizeof *b->counter, "counter", err)) return -1;
  (void)lat;
  return 0;
}

static int cu_create(const msc_lattice_params *lat, const msc_plan *plan, int device_index, msc_backend **out,
                     msc_error *err) {
  *out = NULL;
  if (!plan->lattice || lat->n_fluids < 1)
    return msc_error_set(err, "", "cuda backend: the plan has no lattice");
  for (int d = 0; d < 3; d++)
    if (lat->n[d] < 1) return msc_error_set(err, "", "cuda backend: %d cells along axis %d", lat->n[d], d);
  const int q = q_of(lat->lattice);
  if (q != 19 && q != 27)
    return msc_error_set(err, "/numerics/lattice", "hydrodynamic lattice must be D3Q19 or D3Q27");
  const bool two = plan->phase_field;
  const int qp = two ? q_of(lat->phase_lattice) : 0;
  if (two && qp != 7 && qp != 15)
    return msc_error_set(err, "/numerics/phase_lattice", "phase-field lattice must be D3Q7 or D3Q15");
  if (two && lat->n_fluids != 2)
    return msc_error_set(err, "", "phase field planned but %d fluids", lat->n_fluids);
  if ((double)lat->n[0] * lat->n[1] * lat->n[2] > 2147483647.0)
    return msc_error_set(err, "", "cuda backend: %d x %d x %d cells exceed 2^31", lat->n[0], lat->n[1],
                         lat->n[2]);
  int count = 0;
  cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess || count == 0)
    return msc_error_set(err, "", "cuda backend: no CUDA device (%s)",
                         e != cudaSuccess ? cudaGetErrorString(e) : "0 found");
  if (device_index < 0 || device_index >= count)
    return msc_error_set(err, "/device", "cuda backend: device %d does not exist (%d found)", device_index,
                         count);
  msc_cu *b = (msc_cu *)calloc(1, sizeof *b);
  if (!b) return msc_error_set(err, "", "out of memory for the backend");
  b->lat = *lat;
  b->plan = *plan;
  b->device = device_index;
  b->nx = lat->n[0], b->ny = lat->n[1], b->nz = lat->n[2];
  b->n = (size_t)b->nx * (size_t)b->ny * (size_t)b->nz;
  b->q = q;
  b->qp = qp;
  b->two_phase = two;
  b->rho_ref = lat->rho_liquid_lat;
  b->block_y = 4; /* 32 x 4 tiles: measured faster than rows of 128 (bench/RESULTS.md, 2026-12-12) */
  /* the in-place sweep with solids (inplace.cu): the offset-indexed boundary path, on: 553/553 CPU = GPU
   * comparisons and +22 / +39 / +40 % GLUPS with grains at 128^3 / 256^3 / 512^3 (NVIDIA H200, session 8,
   * bench/RESULTS.md); MSC_CU_SWEEP_MASK_IN=0 gives the wrapped path of session 7, for the bench */
  {
    const char *mask_in = getenv("MSC_CU_SWEEP_MASK_IN");
    b->sweep_mask_interior = !mask_in || atoi(mask_in) != 0;
  }
  /* one copy of each set (AA pattern; msc_cuda_set_streaming selects A/B), except with moving solids: their
   * set_solids every step would cost the swaps to the CPU's layout and back (2-4 population passes) each
   * step, so they keep the A/B buffers until the refill reads the AA layouts (docs/cuda.md, owed) */
  b->inplace = !plan->moving_solids;
  b->layout = MSC_CU_LAYOUT_CANON;
  e = cudaSetDevice(device_index);
  if (e != cudaSuccess) {
    free(b);
    return msc_cu_fail(err, e, "cudaSetDevice", __FILE__, __LINE__);
  }
  if (cu_create_inner(b, lat, plan, err)) {
    cu_destroy(b);
    return -1;
  }
  *out = b;
  return 0;
}

static int cu_set_solids(msc_backend *b, const msc_solids *solids, msc_error *err) {
  MSC_CU(cudaSetDevice(b->device));
  /* the link swap out of ODD needs the map that wrote it: back to the CPU's layout before the map changes */
  if (msc_cu_canonical(b, err)) return -1;
  return msc_cu_set_solids(b, solids, err);
}

/* equilibrium at rest (or at the given pressure), as the CPU's cpu_init_fields, into g[0], h[0] */
template <int Q, int QP>
__global__ void init_kernel(msc_cu_view v, const double *phi_in, const double *pressure, double tpm,
                            double fw, double rho_l, double *g, double *h) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  const size_t n = v.n;
  const bool solid = v.kind && v.kind[c] == MSC_CELL_SOLID;
  const double ph = QP ? phi_in[c] : 1.0;
  const double rho = QP ? v.k.rho_g + ph * v.k.drho : rho_l;
  const double cs2 = 1.0 / 3.0;
  const double pstar = pressure && !solid ? pressure[c] / (rho * cs2) : 0.0;
#pragma unroll
  for (int a = 0; a < Q; a++) g[(size_t)a * n + c] = lat_w(Q, a) * pstar;
  if constexpr (QP != 0) {
    double grad[3] = {0, 0, 0}, lap;
    cu_grad_lap<Q>(v, cu_pad(v, x, y, z), grad, &lap);
    const double gn = sqrt(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]) + 1e-12;
    const double lam = fw * ph * (1 - ph) * tpm / gn;
#pragma unroll
    for (int a = 0; a < QP; a++) {
      const double en = lat_e(QP, a, 0) * grad[0] + lat_e(QP, a, 1) * grad[1] + lat_e(QP, a, 2) * grad[2];
      h[(size_t)a * n + c] = lat_w(QP, a) * (ph + lam * en);
    }
  }
}

__global__ void scatter_phi_kernel(msc_cu_view v, const double *phi_in) {
  int x, y, z;
  size_t c;
  if (!cu_cell_of_thread(v, &x, &y, &z, &c)) return;
  v.phi[cu_pad(v, x, y, z)] = phi_in[c];
}

static int cu_init_fields(msc_backend *b, const double *phi, const double *pressure, msc_error *err) {
  if (b->two_phase && !phi)
    return msc_error_set(err, "", "init_fields: two fluids need an initial phase field");
  MSC_CU(cudaSetDevice(b->device));
  const size_t n = b->n;
  /* inputs go through g[1] (rewritten below from g[0]); in place through a scratch freed at the end */
  void *inbuf = b->g[1];
  size_t inbytes = 0;
  if (b->inplace && msc_cu_scratch(b, 2 * n * sizeof(double), &inbuf, &inbytes, err)) return -1;
  (void)inbytes;
  double *d_phi = (double *)inbuf, *d_p = (double *)inbuf + n;
  if (b->two_phase) {
    for (size_t c = 0; c < n; c++)
      if (!isfinite(phi[c])) return msc_error_set(err, "", "init_fields: phi is not finite at cell %zu", c);
    /* rho_ref on the host, in the CPU's order, so both backends start from the same bits */
    uint8_t *kind = NULL;
    if (b->kind) {
      kind = (uint8_t *)malloc(n);
      if (!kind) return msc_error_set(err, "", "init_fields: out of host memory");
      cudaError_t e = cudaMemcpyAsync(kind, b->kind, n, cudaMemcpyDeviceToHost, b->stream);
      if (e == cudaSuccess) e = cudaStreamSynchronize(b->stream);
      if (e != cudaSuccess) {
        free(kind);
        return msc_cu_fail(err, e, "reading the solid map", __FILE__, __LINE__);
      }
    }
    double phisum = 0, cells = 0;
    for (size_t c = 0; c < n; c++)
      if (!kind || kind[c] != MSC_CELL_SOLID) {
        phisum += phi[c];
        cells += 1;
      }
    free(kind);
    b->rho_ref = cells > 0
                     ? b->lat.rho_gas_lat + phisum / cells * (b->lat.rho_liquid_lat - b->lat.rho_gas_lat)
                     : b->lat.rho_liquid_lat;
    MSC_CU(cudaMemcpyAsync(d_phi, phi, n * sizeof *phi, cudaMemcpyHostToDevice, b->stream));
    dim3 bx;
    const dim3 grid = msc_cu_cell_grid(b, &bx);
    scatter_phi_kernel<<<grid, bx, 0, b->stream>>>(msc_cu_make_view(b), d_phi);
    MSC_CU_LAUNCHED("scatter_phi");
    if (msc_cu_fill_ghosts(b, err)) return -1;
  } else {
    b->rho_ref = b->lat.rho_liquid_lat;
  }
  if (pressure)
    MSC_CU(cudaMemcpyAsync(d_p, pressure, n * sizeof *pressure, cudaMemcpyHostToDevice, b->stream));
  const msc_cu_view v = msc_cu_make_view(b);
  const double tpm = b->two_phase ? b->lat.tau_phase - 0.5 : 0,
               fw = b->two_phase ? 4.0 / b->lat.width_lat : 0;
  const double *dp = pressure ? d_p : NULL;
  dim3 bx;
  const dim3 grid = msc_cu_cell_grid(b, &bx);
  const int qp = b->two_phase ? b->qp : 0;
  const double rl = b->lat.rho_liquid_lat;
  double *g0 = b->g[0], *h0 = b->h[0];
  if (b->q == 19 && qp == 0)
    init_kernel<19, 0><<<grid, bx, 0, b->stream>>>(v, d_phi, dp, tpm, fw, rl, g0, h0);
  else if (b->q == 19 && qp == 7)
    init_kernel<19, 7><<<grid, bx, 0, b->stream>>>(v, d_phi, dp, tpm, fw, rl, g0, h0);
  else if (b->q == 19)
    init_kernel<19, 15><<<grid, bx, 0, b->stream>>>(v, d_phi, dp, tpm, fw, rl, g0, h0);
  else if (qp == 0)
    init_kernel<27, 0><<<grid, bx, 0, b->stream>>>(v, d_phi, dp, tpm, fw, rl, g0, h0);
  else if (qp == 7)
    init_kernel<27, 7><<<grid, bx, 0, b->stream>>>(v, d_phi, dp, tpm, fw, rl, g0, h0);
  else
    init_kernel<27, 15><<<grid, bx, 0, b->stream>>>(v, d_phi, dp, tpm, fw, rl, g0, h0);
  MSC_CU_LAUNCHED("init");
  if (!b->inplace) {
    MSC_CU(cudaMemcpyAsync(b->g[1], b->g[0], (size_t)b->q * n * sizeof(double), cudaMemcpyDeviceToDevice,
                           b->stream));
    if (b->two_phase)
      MSC_CU(cudaMemcpyAsync(b->h[1], b->h[0], (size_t)b->qp * n * sizeof(double), cudaMemcpyDeviceToDevice,
                             b->stream));
  }
  MSC_CU(cudaStreamSynchronize(b->stream));
  if (b->inplace) scratch_release(b);
  b->cur = 0;
  b->layout = MSC_CU_LAYOUT_CANON;
  b->step = 0;
  b->phi_fresh = false;
  return 0;
}

static int cu_step(msc_backend *b, long nsteps, msc_error *err) {
  if (nsteps < 0) return msc_error_set(err, "", "step: negative step count %ld", nsteps);
  MSC_CU(cudaSetDevice(b->device));
  if (nsteps > 0 && msc_cu_enter_inplace(b, err)) return -1;
  for (long i = 0; i < nsteps; i++) {
    if (msc_cu_phi_update(b, err)) return -1;
    if (msc_cu_sweep(b, err)) return -1;
    b->phi_fresh = false;
    b->step++;
  }
  MSC_CU(cudaStreamSynchronize(b->stream));
  return 0;
}

static int cu_change_volume(msc_backend *b, double dvolume, double *applied, msc_error *err) {
  MSC_CU(cudaSetDevice(b->device));
  if (msc_cu_canonical(b, err)) return -1;
  return msc_cu_change_volume(b, dvolume, applied, err);
}

static int cu_reduce(msc_backend *b, msc_reduction *out, msc_error *err) {
  MSC_CU(cudaSetDevice(b->device));
  if (msc_cu_canonical(b, err)) return -1;
  return msc_cu_reduce(b, out, err);
}

static int cu_fetch_field(msc_backend *b, msc_field_bits which, double *host, msc_error *err) {
  MSC_CU(cudaSetDevice(b->device));
  if (msc_cu_canonical(b, err)) return -1;
  return msc_cu_fetch_field(b, which, host, err);
}

/* The checkpoint blob has the CPU backend's layout (header, g and h of the current buffer, the padded phi),
 * so a checkpoint written by either backend restores on the other; in place, the populations are brought
 * back to that layout first (the next step re-enters the AA layout), so no parity is stored. */
typedef struct blob_header {
  char magic[8];
  int64_t n, q, qp, step, phi_fresh;
  double rho_ref;
} blob_header;

static int cu_save_state(msc_backend *b, void **blob, size_t *size, msc_error *err) {
  MSC_CU(cudaSetDevice(b->device));
  if (msc_cu_canonical(b, err)) return -1;
  const size_t n = b->n;
  const size_t sg = (size_t)b->q * n * sizeof(double), sh = (size_t)b->qp * n * sizeof(double);
  const size_t sp = b->two_phase ? b->npad * sizeof(double) : 0;
  const size_t total = sizeof(blob_header) + sg + sh + sp;
  char *p = (char *)malloc(total);
  if (!p) return msc_error_set(err, "", "save_state: out of memory for %zu bytes", total);
  blob_header hd = {
      {'M', 'S', 'C', 'L', 'B', 'M', '1', 0}, (int64_t)n, b->q, b->qp, b->step, b->phi_fresh, b->rho_ref};
  memcpy(p, &hd, sizeof hd);
  cudaError_t e = cudaMemcpyAsync(p + sizeof hd, b->g[b->cur], sg, cudaMemcpyDeviceToHost, b->stream);
  if (e == cudaSuccess && sh)
    e = cudaMemcpyAsync(p + sizeof hd + sg, b->h[b->cur], sh, cudaMemcpyDeviceToHost, b->stream);
  if (e == cudaSuccess && sp)
    e = cudaMemcpyAsync(p + sizeof hd + sg + sh, b->phi, sp, cudaMemcpyDeviceToHost, b->stream);
  if (e == cudaSuccess) e = cudaStreamSynchronize(b->stream);
  if (e != cudaSuccess) {
    free(p);
    return msc_cu_fail(err, e, "save_state copy", __FILE__, __LINE__);
  }
  *blob = p;
  *size = total;
  return 0;
}

static int cu_load_state(msc_backend *b, const void *blob, size_t size, msc_error *err) {
  blob_header hd;
  if (size < sizeof hd) return msc_error_set(err, "", "load_state: blob too small (%zu bytes)", size);
  memcpy(&hd, blob, sizeof hd);
  const size_t n = b->n;
  const size_t sg = (size_t)b->q * n * sizeof(double), sh = (size_t)b->qp * n * sizeof(double);
  const size_t sp = b->two_phase ? b->npad * sizeof(double) : 0;
  if (memcmp(hd.magic, "MSCLBM1", 8) != 0 || hd.n != (int64_t)n || hd.q != b->q || hd.qp != b->qp ||
      size != sizeof hd + sg + sh + sp)
    return msc_error_set(err, "", "load_state: the blob does not match this lattice");
  MSC_CU(cudaSetDevice(b->device));
  const char *p = (const char *)blob;
  b->cur = 0;
  b->layout = MSC_CU_LAYOUT_CANON;
  MSC_CU(cudaMemcpyAsync(b->g[0], p + sizeof hd, sg, cudaMemcpyHostToDevice, b->stream));
  if (sh) MSC_CU(cudaMemcpyAsync(b->h[0], p + sizeof hd + sg, sh, cudaMemcpyHostToDevice, b->stream));
  if (sp) MSC_CU(cudaMemcpyAsync(b->phi, p + sizeof hd + sg + sh, sp, cudaMemcpyHostToDevice, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  b->step = hd.step;
  b->phi_fresh = hd.phi_fresh != 0;
  b->rho_ref = hd.rho_ref;
  return 0;
}

/* positional (C++17 has no designated initializers): the order of msc_backend_ops */
static const msc_backend_ops cuda_ops = {
    "cuda",    cu_create,      cu_set_solids, cu_init_fields, cu_step,    cu_change_volume,
    cu_reduce, cu_fetch_field, cu_save_state, cu_load_state,  cu_destroy, msc_cuda_cluster_sums,
    NULL, /* attach_dem: the DEM runs whole in this process */
    NULL, /* share_root: one process holds the record */
};

extern "C" const msc_backend_ops *msc_backend_cuda(void) {
  return &cuda_ops;
}

/* ---- counted traffic and memory (cuda_info.h) ---- */
extern "C" size_t msc_cuda_bytes_per_cell_step(const msc_backend *b) {
  /* sweep: read + write every g and h population, read phi once (neighbours through L1/L2), the solid map;
   * gather: read the h populations, write phi, the solid map. Halo and ghosts are surface terms. */
  const size_t d = sizeof(double), k = b->kind ? 1 : 0;
  size_t bytes = 2 * (size_t)b->q * d + k;
  if (b->two_phase) bytes += 2 * (size_t)b->qp * d + d + (size_t)b->qp * d + d + k;
  return bytes;
}

extern "C" size_t msc_cuda_bytes_per_solid_cell_step(const msc_backend *b) {
  /* a solid cell: its map byte is read by the sweep and (two fluids) the gather, nothing else */
  return b->kind ? (b->two_phase ? 2 : 1) : 0;
}

extern "C" int msc_cuda_set_block_rows(msc_backend *b, int rows) {
  b->block_y = rows == 4 ? 4 : 1;
  return b->block_y;
}

/* Times the parts of a step with device events (gather, ghosts and halo, sweep), ms per step, median-free
 * mean over nsteps steps. For the benchmark: where the time of a step goes. */
extern "C" int msc_cuda_step_breakdown(msc_backend *b, long nsteps, double ms[3], msc_error *err) {
  MSC_CU(cudaSetDevice(b->device));
  if (nsteps > 0 && msc_cu_enter_inplace(b, err)) return -1;
  cudaEvent_t ev[4];
  for (int i = 0; i < 4; i++) MSC_CU(cudaEventCreate(&ev[i]));
  double acc[3] = {0, 0, 0};
  int rc = 0;
  for (long s = 0; s < nsteps && !rc; s++) {
    cudaEventRecord(ev[0], b->stream);
    if (b->two_phase && !b->phi_fresh) rc = msc_cu_gather_phi(b, err);
    cudaEventRecord(ev[1], b->stream);
    if (!rc && b->two_phase) rc = msc_cu_fill_ghosts(b, err);
    b->phi_fresh = b->two_phase;
    cudaEventRecord(ev[2], b->stream);
    if (!rc) rc = msc_cu_sweep(b, err);
    cudaEventRecord(ev[3], b->stream);
    b->phi_fresh = false;
    b->step++;
    if (!rc) {
      const cudaError_t e = cudaEventSynchronize(ev[3]);
      if (e != cudaSuccess) rc = msc_cu_fail(err, e, "step breakdown", __FILE__, __LINE__);
    }
    for (int i = 0; i < 3 && !rc; i++) {
      float f = 0;
      cudaEventElapsedTime(&f, ev[i], ev[i + 1]);
      acc[i] += f;
    }
  }
  for (int i = 0; i < 4; i++) cudaEventDestroy(ev[i]);
  for (int i = 0; i < 3; i++) ms[i] = nsteps > 0 ? acc[i] / (double)nsteps : 0;
  return rc;
}

extern "C" size_t msc_cuda_bytes_per_cell_memory(const msc_backend *b) {
  const size_t d = sizeof(double), copies = b->inplace ? 1 : 2;
  size_t bytes = copies * (size_t)b->q * d;
  if (b->two_phase) bytes += copies * (size_t)b->qp * d + d;    /* + the halo of phi, a surface term */
  if (b->kind) bytes += 1 + sizeof(int32_t) + sizeof(uint32_t); /* map, owner, link mask */
  return bytes;
}

extern "C" int msc_cuda_set_streaming(msc_backend *b, int inplace, msc_error *err) {
  MSC_CU(cudaSetDevice(b->device));
  const bool want = inplace != 0;
  if (want == b->inplace) return 0;
  if (msc_cu_canonical(b, err)) return -1;
  MSC_CU(cudaStreamSynchronize(b->stream));
  const size_t sg = (size_t)b->q * b->n * sizeof(double), sh = (size_t)b->qp * b->n * sizeof(double);
  if (want) { /* keep the current buffer as the one copy */
    if (b->cur == 1) {
      MSC_CU(cudaMemcpyAsync(b->g[0], b->g[1], sg, cudaMemcpyDeviceToDevice, b->stream));
      if (b->two_phase) MSC_CU(cudaMemcpyAsync(b->h[0], b->h[1], sh, cudaMemcpyDeviceToDevice, b->stream));
      MSC_CU(cudaStreamSynchronize(b->stream));
    }
    MSC_CU(cudaFree(b->g[1]));
    b->g[1] = NULL;
    if (b->h[1]) MSC_CU(cudaFree(b->h[1]));
    b->h[1] = NULL;
    b->cur = 0;
    b->inplace = true;
  } else {
    if (alloc(b, (void **)&b->g[1], sg, "hydrodynamic populations (A/B)", err)) return -1;
    if (b->two_phase && alloc(b, (void **)&b->h[1], sh, "phase-field populations (A/B)", err)) return -1;
    /* as init_fields leaves them: both copies equal (solid cells never written by a sweep stay defined) */
    MSC_CU(cudaMemcpyAsync(b->g[1], b->g[0], sg, cudaMemcpyDeviceToDevice, b->stream));
    if (b->two_phase) MSC_CU(cudaMemcpyAsync(b->h[1], b->h[0], sh, cudaMemcpyDeviceToDevice, b->stream));
    MSC_CU(cudaStreamSynchronize(b->stream));
    scratch_release(b);
    b->cur = 0;
    b->inplace = false;
  }
  b->layout = MSC_CU_LAYOUT_CANON;
  return 0;
}

extern "C" int msc_cuda_streaming_inplace(const msc_backend *b) {
  return b->inplace ? 1 : 0;
}
