/* The CPU backend over MPI ranks, one z slab per rank (meniscus/backend_mpi.h, docs/scale-out.md section 3).
 *
 * Rank k owns global planes [lo, hi) and holds a CPU lattice of planes [lo - G, hi + G) (G ghost planes on
 * each side that has a neighbour; none beyond a wall). The local z axis is a wall axis: its faces at the
 * ends of the ghost zone give wrong values there, but those spread by one plane per step at most and the
 * ghost planes are overwritten with the owners' values before every step, so owned cells never see them. */
#include "meniscus/backend_mpi.h"

#include <math.h>
#include <mpi.h>
#include <stdlib.h>
#include <string.h>

#include "lbm/subdomain.h"
#include "meniscus/mpi_collect.h"

typedef struct mpi_backend {
  MPI_Comm comm;
  int rank, size;
  msc_lattice_params glat; /* the whole lattice */
  msc_plan plan;
  msc_backend *local; /* the window */
  int nz_global;
  int lo, hi;                /* owned global planes */
  int z0;                    /* global plane of local plane 0 (may be < 0 on a periodic axis) */
  int own_lo, own_hi;        /* owned local planes */
  int nz_local;              /* planes of the window */
  int lower, upper;          /* neighbour ranks, -1 beyond a wall */
  int depth_g, depth_h;      /* ghost planes exchanged of g and h */
  size_t plane, nlocal;      /* cells of a plane, of the window */
  size_t plane_pad;          /* cells of a plane of the padded phi grid */
  bool halo_fresh;           /* ghost planes hold the owners' current values */
  double *send[2], *recv[2]; /* [0]: to / from lower, [1]: to / from upper */
  size_t buf_len;
  double *field; /* window-sized buffer for fetch_field (3 components) */
  int *counts, *displs;
  int ns_global; /* spheres of the last set_solids */
} mpi_backend;

static mpi_backend *as_mpi(msc_backend *b) {
  return (mpi_backend *)b;
}

static int mpi_fail(msc_error *err, const char *what, int rc) {
  char s[MPI_MAX_ERROR_STRING];
  int len = 0;
  if (MPI_Error_string(rc, s, &len) != MPI_SUCCESS) len = 0;
  s[len < MPI_MAX_ERROR_STRING ? len : MPI_MAX_ERROR_STRING - 1] = '\0';
  return msc_error_set(err, "", "mpi backend: %s failed: %s (code %d)", what, s, rc);
}

static void mpi_destroy(msc_backend *bb) {
  mpi_backend *m = as_mpi(bb);
  if (!m) return;
  if (m->local) msc_backend_cpu.destroy(m->local);
  for (int i = 0; i < 2; i++) {
    free(m->send[i]);
    free(m->recv[i]);
  }
  free(m->field);
  free(m->counts);
  free(m->displs);
  if (m->comm != MPI_COMM_NULL) MPI_Comm_free(&m->comm);
  free(m);
}

/* All ranks agree that a step worked: the logical and of ok over comm. */
static int agree(mpi_backend *m, int rc_local, msc_error *err) {
  int ok = rc_local == 0, all = 0;
  const int rc = MPI_Allreduce(&ok, &all, 1, MPI_INT, MPI_LAND, m->comm);
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Allreduce", rc);
  if (all) return 0;
  if (rc_local == 0) return msc_error_set(err, "", "mpi backend: another rank failed (see its log)");
  return -1;
}

static int mpi_create(const msc_lattice_params *lat, const msc_plan *plan, int device_index,
                      msc_backend **out, msc_error *err) {
  *out = NULL;
  mpi_backend *m = calloc(1, sizeof *m);
  if (!m) return msc_error_set(err, "", "out of memory for the mpi backend");
  m->comm = MPI_COMM_NULL;
  int rc = MPI_Comm_dup(MPI_COMM_WORLD, &m->comm);
  if (rc != MPI_SUCCESS) {
    free(m);
    return mpi_fail(err, "MPI_Comm_dup", rc);
  }
  MPI_Comm_set_errhandler(m->comm, MPI_ERRORS_RETURN);
  MPI_Comm_rank(m->comm, &m->rank);
  MPI_Comm_size(m->comm, &m->size);
  m->glat = *lat;
  m->plan = *plan;
  m->nz_global = lat->n[2];
  const int P = m->size, nz = lat->n[2];
  const bool periodic = lat->boundary[2] == MSC_BOUNDARY_PERIODIC;
  m->depth_g = MSC_MPI_GHOST_G;
  m->depth_h = plan->phase_field ? MSC_MPI_GHOST_H : 0;
  const int G = P > 1 ? (m->depth_h > m->depth_g ? m->depth_h : m->depth_g) : 0;
  /* the slab rule of meniscus/decomp.h: the first nz mod P slabs get one plane more */
  const int base = nz / P, extra = nz % P, k = m->rank;
  m->lo = k * base + (k < extra ? k : extra);
  m->hi = m->lo + base + (k < extra ? 1 : 0);
  if (P > 1 && base < G) {
    mpi_destroy((msc_backend *)m);
    return msc_error_set(err, "",
                         "mpi backend: %d ranks give slabs of %d planes along z (%d cells), fewer than "
                         "the %d ghost planes a slab must supply; use at most %d ranks",
                         P, base, nz, G, nz / (G > 0 ? G : 1));
  }
  m->lower = k > 0 ? k - 1 : (periodic && P > 1 ? P - 1 : -1);
  m->upper = k < P - 1 ? k + 1 : (periodic && P > 1 ? 0 : -1);
  if (P == 1) m->lower = m->upper = -1;
  const int glo = m->lower >= 0 ? G : 0, ghi = m->upper >= 0 ? G : 0;
  m->z0 = m->lo - glo;
  m->own_lo = glo;
  m->own_hi = glo + (m->hi - m->lo);
  m->nz_local = m->own_hi + ghi;
  msc_lattice_params local = *lat;
  local.n[2] = m->nz_local;
  if (P > 1) local.boundary[2] = MSC_BOUNDARY_WALL;
  int crc = msc_backend_cpu.create(&local, plan, device_index, &m->local, err);
  if (agree(m, crc, err)) {
    mpi_destroy((msc_backend *)m);
    return -1;
  }
  if (P > 1) msc_lbm_sub_set_window(m->local, m->z0, periodic ? nz : 0);
  m->plane = (size_t)lat->n[0] * (size_t)lat->n[1];
  m->plane_pad = ((size_t)lat->n[0] + 2) * ((size_t)lat->n[1] + 2);
  m->nlocal = m->plane * (size_t)m->nz_local;
  int q = 0, qp = 0;
  size_t cells = 0;
  msc_lbm_sub_dist(m->local, 0, &q, &cells);
  msc_lbm_sub_dist(m->local, 1, &qp, &cells);
  /* one message per side: g (depth_g planes), h (depth_h), phi (depth_h padded planes, only while fresh) */
  m->buf_len = ((size_t)q * (size_t)m->depth_g + (size_t)qp * (size_t)m->depth_h) * m->plane +
               (size_t)m->depth_h * m->plane_pad;
  bool fail = false;
  if (P > 1)
    for (int i = 0; i < 2; i++) {
      m->send[i] = malloc(m->buf_len * sizeof(double));
      m->recv[i] = malloc(m->buf_len * sizeof(double));
      fail |= !m->send[i] || !m->recv[i];
    }
  m->field = malloc(3 * m->nlocal * sizeof(double));
  m->counts = malloc((size_t)P * sizeof(int));
  m->displs = malloc((size_t)P * sizeof(int));
  fail |= !m->field || !m->counts || !m->displs;
  if (agree(m, fail ? msc_error_set(err, "", "out of memory for the mpi backend's buffers") : 0, err)) {
    mpi_destroy((msc_backend *)m);
    return -1;
  }
  *out = (msc_backend *)m;
  return 0;
}

/* ---- halo exchange of the ghost planes ---- */

/* Copies `depth` planes starting at local plane z of every population (and phi) between the window and buf;
 * to_buf packs, else unpacks. Returns the doubles moved. */
static size_t planes_copy(mpi_backend *m, int zg, int zh, bool with_phi, double *buf, bool to_buf) {
  size_t at = 0;
  for (int which = 0; which < 2; which++) {
    int q = 0;
    size_t n = 0;
    double *f = msc_lbm_sub_dist(m->local, which, &q, &n);
    const int depth = which == 0 ? m->depth_g : m->depth_h;
    const int z = which == 0 ? zg : zh;
    if (!f) continue;
    const size_t len = (size_t)depth * m->plane;
    for (int a = 0; a < q; a++) {
      double *p = f + (size_t)a * n + (size_t)z * m->plane;
      if (to_buf)
        memcpy(buf + at, p, len * sizeof(double));
      else
        memcpy(p, buf + at, len * sizeof(double));
      at += len;
    }
  }
  if (with_phi) {
    double *phi = msc_lbm_sub_phi(m->local);
    const size_t len = (size_t)m->depth_h * m->plane_pad;
    double *p = phi + (size_t)(zh + 1) * m->plane_pad;
    if (to_buf)
      memcpy(buf + at, p, len * sizeof(double));
    else
      memcpy(p, buf + at, len * sizeof(double));
    at += len;
  }
  return at;
}

enum { TAG_UP = 71, TAG_DOWN = 72 };

/* Overwrites the ghost planes with the neighbours' owned planes: g to depth_g, h to depth_h, and phi to
 * depth_h when the window's phi is fresh (so that a following step reads what one rank would). */
static int exchange(mpi_backend *m, msc_error *err) {
  if (m->halo_fresh || m->size == 1) {
    m->halo_fresh = true;
    return 0;
  }
  const bool with_phi = msc_lbm_sub_phi_fresh(m->local);
  MPI_Request req[4];
  int nreq = 0, rc = MPI_SUCCESS;
  size_t len = 0;
  /* receive first: from lower into the planes below own_lo, from upper into those from own_hi */
  if (m->lower >= 0) {
    len = planes_copy(m, m->own_lo - m->depth_g, m->own_lo - m->depth_h, with_phi, m->recv[0], true);
    rc |= MPI_Irecv(m->recv[0], (int)len, MPI_DOUBLE, m->lower, TAG_UP, m->comm, &req[nreq++]);
  }
  if (m->upper >= 0) {
    len = planes_copy(m, m->own_hi, m->own_hi, with_phi, m->recv[1], true);
    rc |= MPI_Irecv(m->recv[1], (int)len, MPI_DOUBLE, m->upper, TAG_DOWN, m->comm, &req[nreq++]);
  }
  if (m->lower >= 0) {
    len = planes_copy(m, m->own_lo, m->own_lo, with_phi, m->send[0], true);
    rc |= MPI_Isend(m->send[0], (int)len, MPI_DOUBLE, m->lower, TAG_DOWN, m->comm, &req[nreq++]);
  }
  if (m->upper >= 0) {
    len = planes_copy(m, m->own_hi - m->depth_g, m->own_hi - m->depth_h, with_phi, m->send[1], true);
    rc |= MPI_Isend(m->send[1], (int)len, MPI_DOUBLE, m->upper, TAG_UP, m->comm, &req[nreq++]);
  }
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Isend/Irecv", rc);
  rc = MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE);
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Waitall", rc);
  if (m->lower >= 0)
    planes_copy(m, m->own_lo - m->depth_g, m->own_lo - m->depth_h, with_phi, m->recv[0], false);
  if (m->upper >= 0) planes_copy(m, m->own_hi, m->own_hi, with_phi, m->recv[1], false);
  m->halo_fresh = true;
  return 0;
}

/* ---- chained sums: rank k continues the running values of rank k - 1 (ranks are in z order) ---- */

static int chain_begin(mpi_backend *m, double *v, int n, msc_error *err) {
  if (m->rank == 0) return 0;
  const int rc = MPI_Recv(v, n, MPI_DOUBLE, m->rank - 1, 73, m->comm, MPI_STATUS_IGNORE);
  return rc == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Recv (chain)", rc);
}

static int chain_end(mpi_backend *m, double *v, int n, msc_error *err) {
  int rc = MPI_SUCCESS;
  if (m->rank < m->size - 1) rc = MPI_Send(v, n, MPI_DOUBLE, m->rank + 1, 73, m->comm);
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Send (chain)", rc);
  rc = MPI_Bcast(v, n, MPI_DOUBLE, m->size - 1, m->comm);
  return rc == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Bcast (chain)", rc);
}

/* ---- the backend table ---- */

static int mpi_set_solids(msc_backend *bb, const msc_solids *solids, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.set_solids(m->local, solids, err);
  /* refill of uncovered cells reads the neighbours' current populations */
  if (exchange(m, err)) return -1;
  /* the window knows where it sits (msc_lbm_sub_set_window): the solids go in as the scene has them */
  const int rc = msc_backend_cpu.set_solids(m->local, solids, err);
  if (rc == 0) msc_lbm_sub_keep_links(m->local, m->own_lo, m->own_hi);
  m->ns_global = solids ? solids->n_spheres : 0;
  m->halo_fresh = false;
  if (agree(m, rc, err)) return -1;
  /* a moved solid that covered or uncovered a cell anywhere makes phi stale on one rank (boundary.c): so it
   * is stale everywhere, as on one rank, and every rank agrees whether phi travels with the next exchange */
  int fresh = msc_lbm_sub_phi_fresh(m->local), all_fresh = 0;
  const int mrc = MPI_Allreduce(&fresh, &all_fresh, 1, MPI_INT, MPI_LAND, m->comm);
  if (mrc != MPI_SUCCESS) return mpi_fail(err, "MPI_Allreduce", mrc);
  if (!all_fresh) msc_lbm_sub_touch(m->local);
  return 0;
}

static int global_plane(const mpi_backend *m, int local_z) {
  int z = m->z0 + local_z;
  const int n = m->nz_global;
  z %= n;
  return z < 0 ? z + n : z;
}

static int mpi_init_fields(msc_backend *bb, const double *phi, const double *pressure, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.init_fields(m->local, phi, pressure, err);
  double *lphi = NULL, *lp = NULL;
  int rc = 0;
  if (phi && !(lphi = malloc(m->nlocal * sizeof *lphi))) rc = -1;
  if (pressure && !(lp = malloc(m->nlocal * sizeof *lp))) rc = -1;
  if (rc) {
    free(lphi);
    free(lp);
    return agree(m, msc_error_set(err, "", "out of memory for the window's initial fields"), err);
  }
  for (int z = 0; z < m->nz_local; z++) {
    const size_t from = (size_t)global_plane(m, z) * m->plane, to = (size_t)z * m->plane;
    if (lphi) memcpy(lphi + to, phi + from, m->plane * sizeof *lphi);
    if (lp) memcpy(lp + to, pressure + from, m->plane * sizeof *lp);
  }
  rc = msc_backend_cpu.init_fields(m->local, lphi, lp, err);
  free(lphi);
  free(lp);
  if (agree(m, rc, err)) return -1;
  /* rho_ref is the mean over the whole lattice, added in the single-rank order */
  double v[2] = {0, 0};
  if (chain_begin(m, v, 2, err)) return -1;
  msc_lbm_sub_phi_sum(m->local, m->own_lo, m->own_hi, &v[0], &v[1]);
  if (chain_end(m, v, 2, err)) return -1;
  msc_lbm_sub_set_rho_ref(m->local, v[0], v[1]);
  m->halo_fresh = false;
  return 0;
}

static int mpi_step(msc_backend *bb, long n, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.step(m->local, n, err);
  if (n < 0) return msc_error_set(err, "", "step: negative step count %ld", n);
  for (long i = 0; i < n; i++) {
    if (exchange(m, err)) return -1;
    if (msc_backend_cpu.step(m->local, 1, err)) return -1;
    m->halo_fresh = false;
  }
  return 0;
}

static int mpi_change_volume(msc_backend *bb, double dvolume, double *applied, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.change_volume(m->local, dvolume, applied, err);
  if (!m->plan.phase_field)
    return msc_error_set(err, "", "change_volume needs two fluids (the plan has no phase field)");
  if (!isfinite(dvolume)) return msc_error_set(err, "", "change_volume: volume %g is not finite", dvolume);
  if (exchange(m, err)) return -1;
  msc_lbm_sub_phi_update(m->local);
  /* volume.c, with each sum chained over the ranks */
  double done = 0;
  for (int pass = 0; pass < 3; pass++) {
    const double left = dvolume - done;
    if (fabs(left) <= 1e-12 * fmax(fabs(dvolume), 1e-300)) break;
    double band = 0;
    if (chain_begin(m, &band, 1, err)) return -1;
    msc_lbm_sub_band(m->local, m->own_lo, m->own_hi, &band);
    if (chain_end(m, &band, 1, err)) return -1;
    if (band <= 1e-14) break;
    const double A = left / band;
    double added = 0;
    if (chain_begin(m, &added, 1, err)) return -1;
    msc_lbm_sub_apply_volume(m->local, m->own_lo, m->own_hi, A, &added);
    if (chain_end(m, &added, 1, err)) return -1;
    done += added;
  }
  double v[2] = {0, 0};
  if (chain_begin(m, v, 2, err)) return -1;
  msc_lbm_sub_phi_sum(m->local, m->own_lo, m->own_hi, &v[0], &v[1]);
  if (chain_end(m, v, 2, err)) return -1;
  if (v[1] > 0) msc_lbm_sub_set_rho_ref(m->local, v[0], v[1]);
  msc_lbm_sub_touch(m->local);
  m->halo_fresh = false;
  if (applied) *applied = done;
  return 0;
}

static int mpi_reduce(msc_backend *bb, msc_reduction *out, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.reduce(m->local, out, err);
  if (exchange(m, err)) return -1;
  msc_lbm_sub_phi_update(m->local);
  /* the cell sums, chained: rank 0 starts, each rank continues in z order */
  double v[7];
  msc_reduction r;
  memset(&r, 0, sizeof r);
  msc_lbm_sub_reduce_start(&r);
  v[0] = r.volume_liquid, v[1] = r.volume_fluid, v[2] = r.kinetic_energy, v[3] = r.max_speed;
  v[4] = r.phi_min, v[5] = r.phi_max, v[6] = 1.0;
  if (chain_begin(m, v, 7, err)) return -1;
  r.volume_liquid = v[0], r.volume_fluid = v[1], r.kinetic_energy = v[2], r.max_speed = v[3];
  r.phi_min = v[4], r.phi_max = v[5], r.finite = v[6] > 0.5;
  msc_lbm_sub_reduce_cells(m->local, m->own_lo, m->own_hi, &r);
  v[0] = r.volume_liquid, v[1] = r.volume_fluid, v[2] = r.kinetic_energy, v[3] = r.max_speed;
  v[4] = r.phi_min, v[5] = r.phi_max, v[6] = r.finite ? 1.0 : 0.0;
  if (chain_end(m, v, 7, err)) return -1;
  out->volume_liquid = m->plan.phase_field ? v[0] : v[1];
  out->volume_fluid = v[1];
  out->kinetic_energy = v[2];
  out->max_speed = v[3];
  out->phi_min = v[4];
  out->phi_max = v[5];
  out->finite = v[6] > 0.5 && isfinite(v[0]) && isfinite(v[2]);
  /* forces: each rank's owned links (msc_lbm_sub_keep_links), summed over ranks in rank order */
  const int ns = m->ns_global;
  if (!out->force || ns == 0) return 0;
  msc_reduction fr;
  memset(&fr, 0, sizeof fr);
  fr.force = out->force;
  fr.force_pressure = out->force_pressure;
  fr.force_viscous = out->force_viscous;
  fr.torque = out->torque;
  fr.force_coupling = out->force_coupling;
  fr.torque_coupling = out->torque_coupling;
  msc_lbm_sub_forces(m->local, &fr);
  return msc_mpi_reduce_record(&fr, ns, m->comm, err);
}

static int mpi_fetch_field(msc_backend *bb, msc_field_bits which, double *host, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.fetch_field(m->local, which, host, err);
  if (exchange(m, err)) return -1;
  const int rc = msc_backend_cpu.fetch_field(m->local, which, m->field, err);
  if (agree(m, rc, err)) return -1;
  const int ncomp = which == MSC_FIELD_VELOCITY ? 3 : 1;
  const size_t per_plane = m->plane * (size_t)ncomp;
  for (int r = 0; r < m->size; r++) {
    const int base = m->nz_global / m->size, extra = m->nz_global % m->size;
    const int lo = r * base + (r < extra ? r : extra), own = base + (r < extra ? 1 : 0);
    if ((double)lo * (double)per_plane > 2147483647.0 || (double)own * (double)per_plane > 2147483647.0)
      return msc_error_set(err, "", "fetch_field: a field of %zu values is too large to gather in one call",
                           per_plane * (size_t)m->nz_global);
    m->displs[r] = (int)((size_t)lo * per_plane);
    m->counts[r] = (int)((size_t)own * per_plane);
  }
  const int grc = MPI_Allgatherv(m->field + (size_t)m->own_lo * per_plane, m->counts[m->rank], MPI_DOUBLE,
                                 host, m->counts, m->displs, MPI_DOUBLE, m->comm);
  return grc == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Allgatherv", grc);
}

static int mpi_save_state(msc_backend *bb, void **blob, size_t *size, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.save_state(m->local, blob, size, err);
  return msc_error_set(err, "", "checkpoints of a run over %d ranks are not built yet (docs/scale-out.md 7)",
                       m->size);
}

static int mpi_load_state(msc_backend *bb, const void *blob, size_t size, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.load_state(m->local, blob, size, err);
  return msc_error_set(err, "", "checkpoints of a run over %d ranks are not built yet (docs/scale-out.md 7)",
                       m->size);
}

const msc_backend_ops msc_backend_mpi_cpu = {
    .name = "cpu",
    .create = mpi_create,
    .set_solids = mpi_set_solids,
    .init_fields = mpi_init_fields,
    .step = mpi_step,
    .change_volume = mpi_change_volume,
    .reduce = mpi_reduce,
    .fetch_field = mpi_fetch_field,
    .save_state = mpi_save_state,
    .load_state = mpi_load_state,
    .destroy = mpi_destroy,
};
