/* The CPU reference backend: allocation of what the plan turns on, initial fields, reductions, field access
 * and checkpoints. The kernels are in step.c, boundaries in boundary.c and wetting.c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lbm/cpu_state.h"
#include "lbm/lattice.h"

/* cpuperf: population arrays start on a cache line, so that the bulk path's blocks of 8 cells (64 bytes) are
 * aligned and its streaming stores apply (docs/model.md section 12.1); freed with free() */
static double *alloc_populations(size_t count) {
  return aligned_alloc(64, (count * sizeof(double) + 63) / 64 * 64);
}

static void cpu_destroy(msc_backend *b) {
  if (!b) return;
  for (int i = 0; i < 2; i++) {
    free(b->g[i]);
    free(b->h[i]);
  }
  free(b->phi);
  for (int d = 0; d < 3; d++) free(b->nbr[d]);
  free(b->kind);
  free(b->owner);
  free(b->spheres);
  free(b->planes);
  free(b->ghosts);
  free(b->links);
  free(b->link_start);
  free(b);
}

static int cpu_create(const msc_lattice_params *lat, const msc_plan *plan, int device_index,
                      msc_backend **out, msc_error *err) {
  (void)device_index;
  *out = NULL;
  if (!plan->lattice || lat->n_fluids < 1)
    return msc_error_set(err, "", "cpu backend: the plan has no lattice");
  for (int d = 0; d < 3; d++)
    if (lat->n[d] < 1) return msc_error_set(err, "", "cpu backend: %d cells along axis %d", lat->n[d], d);
  const int q = msc_lattice_q(lat->lattice);
  if (q != 19 && q != 27)
    return msc_error_set(err, "/numerics/lattice", "hydrodynamic lattice must be D3Q19 or D3Q27");
  const bool two = plan->phase_field;
  const int qp = two ? msc_lattice_q(lat->phase_lattice) : 0;
  if (two && qp != 7 && qp != 15)
    return msc_error_set(err, "/numerics/phase_lattice", "phase-field lattice must be D3Q7 or D3Q15");
  if (two && lat->n_fluids != 2)
    return msc_error_set(err, "", "phase field planned but %d fluids", lat->n_fluids);
  msc_lbm *b = calloc(1, sizeof *b);
  if (!b) return msc_error_set(err, "", "out of memory for the backend");
  b->lat = *lat;
  b->plan = *plan;
  b->nx = lat->n[0], b->ny = lat->n[1], b->nz = lat->n[2];
  b->n = (size_t)b->nx * (size_t)b->ny * (size_t)b->nz;
  b->q = q;
  b->qp = qp;
  b->two_phase = two;
  const size_t n = b->n;
  int fail = 0;
  for (int i = 0; i < 2; i++) {
    b->g[i] = alloc_populations((size_t)q * n);
    fail |= !b->g[i];
    if (two) {
      b->h[i] = alloc_populations((size_t)qp * n);
      fail |= !b->h[i];
    }
  }
  if (two) {
    b->spx = (size_t)b->nx + 2;
    b->spy = b->spx * ((size_t)b->ny + 2);
    b->npad = b->spy * ((size_t)b->nz + 2);
    b->phi = calloc(b->npad, sizeof(double));
    fail |= !b->phi;
  }
  for (int d = 0; d < 3; d++) {
    const int nd = lat->n[d];
    b->nbr[d] = malloc(3 * (size_t)nd * sizeof(int));
    fail |= !b->nbr[d];
    if (!b->nbr[d]) continue;
    for (int i = 0; i < nd; i++)
      for (int k = 0; k < 3; k++) {
        int j = i + k - 1;
        if (j < 0 || j >= nd) j = lat->boundary[d] == MSC_BOUNDARY_PERIODIC ? (j + nd) % nd : -1;
        b->nbr[d][3 * i + k] = j;
      }
  }
  if (plan->solids) {
    b->kind = calloc(n, 1);
    b->owner = malloc(n * sizeof *b->owner);
    b->link_start = calloc(1, sizeof *b->link_start);
    fail |= !b->kind || !b->owner || !b->link_start;
    if (b->owner)
      for (size_t c = 0; c < n; c++) b->owner[c] = -1;
  }
  if (fail) {
    cpu_destroy(b);
    return msc_error_set(err, "", "out of memory for a %d x %d x %d lattice", lat->n[0], lat->n[1],
                         lat->n[2]);
  }
  b->rho_ref = lat->rho_liquid_lat;
  for (int d = 0; d < 3; d++) /* added (mpi, issue 10): geometry of a lattice that is not a window */
    b->geo_period[d] = lat->boundary[d] == MSC_BOUNDARY_PERIODIC ? lat->n[d] : 0;
  *out = b;
  return 0;
}

static int cpu_set_solids(msc_backend *b, const msc_solids *solids, msc_error *err) {
  return msc_lbm_build_solids(b, solids, err);
}

static bool is_solid(const msc_lbm *b, size_t c) {
  return b->kind && b->kind[c] == MSC_CELL_SOLID;
}

static int cpu_init_fields(msc_backend *b, const double *phi, const double *pressure, msc_error *err) {
  if (b->two_phase && !phi)
    return msc_error_set(err, "", "init_fields: two fluids need an initial phase field");
  const size_t n = b->n;
  double phisum = 0, cells = 0;
  if (b->two_phase) {
    for (int z = 0; z < b->nz; z++)
      for (int y = 0; y < b->ny; y++)
        for (int x = 0; x < b->nx; x++) {
          const size_t c = msc_lbm_idx(b, x, y, z);
          if (!isfinite(phi[c]))
            return msc_error_set(err, "", "init_fields: phi is not finite at cell %zu", c);
          b->phi[msc_lbm_pad(b, x, y, z)] = phi[c];
          if (!is_solid(b, c)) {
            phisum += phi[c];
            cells += 1;
          }
        }
    msc_lbm_fill_ghosts(b);
    b->rho_ref = cells > 0 ? msc_lbm_rho(b, phisum / cells) : b->lat.rho_liquid_lat;
  } else {
    b->rho_ref = b->lat.rho_liquid_lat;
  }
  msc_velset v, vp;
  msc_velset_get(b->lat.lattice, &v);
  if (b->two_phase) msc_velset_get(b->lat.phase_lattice, &vp);
  const double tpm = b->two_phase ? b->lat.tau_phase - 0.5 : 0,
               fw = b->two_phase ? 4.0 / b->lat.width_lat : 0;
  for (int z = 0; z < b->nz; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        const double ph = b->two_phase ? phi[c] : 1.0;
        const double rho = b->two_phase ? msc_lbm_rho(b, ph) : b->lat.rho_liquid_lat;
        const double pstar = pressure && !is_solid(b, c) ? pressure[c] / (rho * v.cs2) : 0.0;
        for (int a = 0; a < v.q; a++)
          b->g[0][(size_t)a * n + c] = b->g[1][(size_t)a * n + c] = v.w[a] * pstar;
        if (!b->two_phase) continue;
        double grad[3] = {0, 0, 0}, lap;
        msc_lbm_grad_phi(b, x, y, z, grad, &lap);
        const double gn = sqrt(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]) + 1e-12;
        const double lam = fw * ph * (1 - ph) * tpm / gn;
        for (int a = 0; a < vp.q; a++) {
          const double en = vp.e[a][0] * grad[0] + vp.e[a][1] * grad[1] + vp.e[a][2] * grad[2];
          b->h[0][(size_t)a * n + c] = b->h[1][(size_t)a * n + c] = vp.w[a] * (ph + lam * en);
        }
      }
  b->cur = 0;
  b->step = 0;
  b->phi_fresh = false;
  return 0;
}

static int cpu_step(msc_backend *b, long nsteps, msc_error *err) {
  if (nsteps < 0) return msc_error_set(err, "", "step: negative step count %ld", nsteps);
  for (long i = 0; i < nsteps; i++) msc_lbm_step_once(b);
  return 0;
}

static int cpu_change_volume(msc_backend *b, double dvolume, double *applied, msc_error *err) {
  return msc_lbm_change_volume(b, dvolume, applied, err);
}

static int cpu_reduce(msc_backend *b, msc_reduction *out, msc_error *err) {
  (void)err;
  msc_lbm_phi_update(b);
  if (out->forces_only) { /* the coupled step: the lattice-wide pass costs more than the whole sweep */
    msc_lbm_sphere_forces(b, out);
    return 0;
  }
  double vol = 0, cells = 0, cells_region = 0, vmax = 0, ke = 0, kel = 0, pmin = INFINITY, pmax = -INFINITY;
  bool finite = true;
  const int nx = b->nx, ny = b->ny, nz = b->nz;
#pragma omp parallel for collapse(2) reduction(+ : vol, cells, cells_region, ke, kel) reduction(max : vmax, pmax) if (b->n >= MSC_LBM_OMP_MIN_CELLS) \
    reduction(min : pmin) reduction(&& : finite) schedule(static)
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        if (is_solid(b, c)) continue;
        double pstar, u[3];
        msc_lbm_cell_macro(b, c, x, y, z, &pstar, u, NULL);
        const double ph = b->two_phase ? b->phi[msc_lbm_pad(b, x, y, z)] : 1.0;
        const double u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        if (!isfinite(ph) || !isfinite(u2) || !isfinite(pstar)) finite = false;
        const double rho = b->two_phase ? msc_lbm_rho(b, ph) : b->lat.rho_liquid_lat;
        vol += ph;
        cells += 1;
        cells_region += msc_lbm_region_weight(b, out, x, y, z);
        ke += 0.5 * rho * u2;
        kel += 0.5 * rho * u2 * fmin(fmax(ph, 0.0), 1.0);
        vmax = fmax(vmax, sqrt(u2));
        pmin = fmin(pmin, ph);
        pmax = fmax(pmax, ph);
      }
  out->volume_liquid = b->two_phase ? vol : cells;
  out->volume_fluid = cells;
  out->volume_fluid_region = cells_region;
  out->max_speed = vmax;
  out->kinetic_energy = ke;
  out->kinetic_energy_liquid = kel;
  out->phi_min = pmin;
  out->phi_max = pmax;
  out->finite = finite && isfinite(vol) && isfinite(ke);
  msc_lbm_sphere_forces(b, out);
  return 0;
}

static int cpu_fetch_field(msc_backend *b, msc_field_bits which, double *host, msc_error *err) {
  const int nx = b->nx, ny = b->ny, nz = b->nz;
  if (which == MSC_FIELD_PHI && !b->two_phase)
    return msc_error_set(err, "", "fetch_field: no phase field (one fluid)");
  if (which != MSC_FIELD_PHI && which != MSC_FIELD_PRESSURE && which != MSC_FIELD_VELOCITY &&
      which != MSC_FIELD_SOLID)
    return msc_error_set(err, "", "fetch_field: unknown field %u", (unsigned)which);
  msc_lbm_phi_update(b);
#pragma omp parallel for collapse(2) schedule(static) if (b->n >= MSC_LBM_OMP_MIN_CELLS)
  for (int z = 0; z < nz; z++)
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        const size_t c = msc_lbm_idx(b, x, y, z);
        const bool solid = is_solid(b, c);
        if (which == MSC_FIELD_SOLID) {
          host[c] = solid ? 1.0 : 0.0;
        } else if (which == MSC_FIELD_PHI) {
          host[c] = b->phi[msc_lbm_pad(b, x, y, z)];
        } else {
          double pstar = 0, u[3] = {0, 0, 0};
          if (!solid) msc_lbm_cell_macro(b, c, x, y, z, &pstar, u, NULL);
          if (which == MSC_FIELD_PRESSURE) {
            const double ph = b->two_phase ? b->phi[msc_lbm_pad(b, x, y, z)] : 1.0;
            host[c] = pstar * (b->two_phase ? msc_lbm_rho(b, ph) : b->lat.rho_liquid_lat) / 3.0;
          } else {
            for (int d = 0; d < 3; d++) host[3 * c + d] = u[d];
          }
        }
      }
  return 0;
}

/* Checkpoint blob: header, g and h of the current buffer, the padded phi grid. The solids are set again by
 * the caller (set_solids) before load_state. */
typedef struct blob_header {
  char magic[8];
  int64_t n, q, qp, step, phi_fresh;
  double rho_ref;
} blob_header;

static int cpu_save_state(msc_backend *b, void **blob, size_t *size, msc_error *err) {
  const size_t n = b->n;
  const size_t sg = (size_t)b->q * n * sizeof(double), sh = (size_t)b->qp * n * sizeof(double);
  const size_t sp = b->two_phase ? b->npad * sizeof(double) : 0;
  const size_t total = sizeof(blob_header) + sg + sh + sp;
  char *p = malloc(total);
  if (!p) return msc_error_set(err, "", "save_state: out of memory for %zu bytes", total);
  blob_header hd = {
      {'M', 'S', 'C', 'L', 'B', 'M', '1', 0}, (int64_t)n, b->q, b->qp, b->step, b->phi_fresh, b->rho_ref};
  memcpy(p, &hd, sizeof hd);
  memcpy(p + sizeof hd, b->g[b->cur], sg);
  if (sh) memcpy(p + sizeof hd + sg, b->h[b->cur], sh);
  if (sp) memcpy(p + sizeof hd + sg + sh, b->phi, sp);
  *blob = p;
  *size = total;
  return 0;
}

static int cpu_load_state(msc_backend *b, const void *blob, size_t size, msc_error *err) {
  blob_header hd;
  if (size < sizeof hd) return msc_error_set(err, "", "load_state: blob too small (%zu bytes)", size);
  memcpy(&hd, blob, sizeof hd);
  const size_t n = b->n;
  const size_t sg = (size_t)b->q * n * sizeof(double), sh = (size_t)b->qp * n * sizeof(double);
  const size_t sp = b->two_phase ? b->npad * sizeof(double) : 0;
  if (memcmp(hd.magic, "MSCLBM1", 8) != 0 || hd.n != (int64_t)n || hd.q != b->q || hd.qp != b->qp ||
      size != sizeof hd + sg + sh + sp)
    return msc_error_set(err, "", "load_state: the blob does not match this lattice");
  const char *p = blob;
  b->cur = 0;
  memcpy(b->g[0], p + sizeof hd, sg);
  if (sh) memcpy(b->h[0], p + sizeof hd + sg, sh);
  if (sp) memcpy(b->phi, p + sizeof hd + sg + sh, sp);
  b->step = hd.step;
  b->phi_fresh = hd.phi_fresh != 0;
  b->rho_ref = hd.rho_ref;
  return 0;
}

const msc_backend_ops msc_backend_cpu = {
    .name = "cpu",
    .create = cpu_create,
    .set_solids = cpu_set_solids,
    .init_fields = cpu_init_fields,
    .step = cpu_step,
    .change_volume = cpu_change_volume,
    .reduce = cpu_reduce,
    .fetch_field = cpu_fetch_field,
    .save_state = cpu_save_state,
    .load_state = cpu_load_state,
    .destroy = cpu_destroy,
};
