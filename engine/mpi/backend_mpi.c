/* The CPU backend over MPI ranks, one z slab per rank (meniscus/backend_mpi.h, docs/scale-out.md section 3).
 *
 * Rank k owns global planes [lo, hi) and holds a CPU lattice of planes [lo - G, hi + G) (G stored ghost
 * planes on each side that has a neighbour; none beyond a wall). Only the owned planes are computed. Per step
 * two messages go to each neighbour (the minimal exchange, section 2):
 *   1. the populations of g and h that cross the face, from the one plane next to it (pull streaming reads
 *      x - e_a; |e_z| <= 1): 5 of D3Q19, 1 of D3Q7 (9 of D3Q27, 5 of D3Q15);
 *   2. phi, gathered from the streamed h, depth_phi planes deep: 1 for the gradient and Laplacian stencils
 *      (and the link density jumps), plus however far the interpolation corners of the wetting ghosts of
 *      the solid cells in that plane reach (counted from the ghost list at every set_solids; 1 more for
 *      spheres >= 3 cells in radius, measured in docs/scale-out.md section 2). Every rank fills the ghosts
 *      it holds from that phi, so no third message is needed.
 * Message 1 travels while the interior planes gather phi; message 2 while the interior planes whose ghosts
 * read only owned phi collide and stream (polled with MPI_Testall between chunks of planes); then the rim
 * planes follow. The local z axis is a wall axis; its faces lie at the far ends of the ghost zone, which the
 * owned planes never read. The record's force sums (moments at x_f - e_a, one plane further) and the refill
 * of uncovered cells (all populations of the neighbours) get a fuller exchange when they need it; the
 * booking of covered cells runs in a chain over the ranks (book_chained). */
#include "meniscus/backend_mpi.h"

#include <math.h>
#include <mpi.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lbm/subdomain.h"
#include "lbm/volume_mask.h"
#include "meniscus/dem.h"
#include "meniscus/mpi_collect.h"
#include "observe/dilate.h"

/* planes of the interior updated between two polls of the messages in flight */
#define MSC_MPI_CHUNK_PLANES 4

typedef struct mpi_backend {
  MPI_Comm comm;
  int rank, size;
  msc_lattice_params glat; /* the whole lattice */
  msc_plan plan;
  msc_backend *local; /* the window */
  bool two_phase;
  int nz_global;
  int lo, hi;         /* owned global planes */
  int z0;             /* global plane of local plane 0 (may be < 0 on a periodic axis) */
  int own_lo, own_hi; /* owned local planes */
  int nz_local;       /* planes of the window */
  int lower, upper;   /* neighbour ranks, -1 beyond a wall */
  int ghost_planes;   /* planes stored beyond each face that has a neighbour */
  int depth_phi;      /* planes of phi exchanged per step (msc_lbm_sub_ghost_reach, agreed by all ranks) */
  int f_lo, f_hi;     /* owned planes whose wetting ghosts read owned phi only */
  int nx, ny;
  size_t plane, plane_pad, nlocal; /* cells of a plane, of a padded phi plane, of the window */
  int pops[2][2][27];              /* [g, h][ez = -1, +1]: the populations that cross a z face */
  int npops[2][2];
  bool dist_ok; /* the ghost plane next to each face holds the crossing populations of the current buffers */
  bool phi_ok;  /* phi gathered on the owned planes and received depth_phi planes beyond each face */
  double *send[2], *recv[2]; /* [0]: to / from lower, [1]: to / from upper */
  size_t buf_len;
  double *field; /* window-sized buffer for fetch_field (3 components) */
  int *counts, *displs;
  int ns_global;     /* spheres of the last set_solids */
  uint8_t *old_kind; /* the window's solid map before a move, for the chained booking (two fluids, solids) */
  msc_dem *dem;      /* the run's DEM, whose grains the ranks divide (mpi_attach_dem), or NULL */
  msc_mpi_halo_stats stats;
  size_t bytes_this_step;
  double wait_this_step;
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
  free(m->old_kind);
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
  m->two_phase = plan->phase_field;
  m->nz_global = lat->n[2];
  const int P = m->size, nz = lat->n[2];
  const bool periodic = lat->boundary[2] == MSC_BOUNDARY_PERIODIC;
  const int G = P > 1 ? MSC_MPI_GHOST_PLANES : 0;
  m->ghost_planes = G;
  m->depth_phi = m->two_phase && P > 1 ? 1 : 0;
  /* the slab rule of meniscus/decomp.h: the first nz mod P slabs get one plane more */
  const int base = nz / P, extra = nz % P, k = m->rank;
  m->lo = k * base + (k < extra ? k : extra);
  m->hi = m->lo + base + (k < extra ? 1 : 0);
  if (P > 1 && base < G) {
    mpi_destroy((msc_backend *)m);
    return msc_error_set(err, "",
                         "mpi backend: %d ranks give slabs of %d planes along z (%d cells), fewer than "
                         "the %d planes a slab must be able to send; use at most %d ranks",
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
  m->f_lo = m->own_lo;
  m->f_hi = m->own_hi;
  msc_lattice_params local = *lat;
  local.n[2] = m->nz_local;
  if (P > 1) local.boundary[2] = MSC_BOUNDARY_WALL;
  int crc = msc_backend_cpu.create(&local, plan, device_index, &m->local, err);
  if (agree(m, crc, err)) {
    mpi_destroy((msc_backend *)m);
    return -1;
  }
  if (P > 1) msc_lbm_sub_set_window(m->local, m->z0, periodic ? nz : 0);
  m->nx = lat->n[0];
  m->ny = lat->n[1];
  m->plane = (size_t)lat->n[0] * (size_t)lat->n[1];
  m->plane_pad = ((size_t)lat->n[0] + 2) * ((size_t)lat->n[1] + 2);
  m->nlocal = m->plane * (size_t)m->nz_local;
  int q = 0, qp = 0;
  size_t cells = 0;
  msc_lbm_sub_dist(m->local, 0, &q, &cells);
  msc_lbm_sub_dist(m->local, 1, &qp, &cells);
  for (int which = 0; which < 2; which++)
    for (int s = 0; s < 2; s++)
      m->npops[which][s] = msc_lbm_sub_pops_ez(m->local, which, s ? 1 : -1, m->pops[which][s]);
  /* the largest message: every population of 2 planes (the record's force sums, the refill of uncovered
   * cells) and G padded planes of phi */
  m->buf_len = 2 * (size_t)(q + qp) * m->plane + (size_t)G * m->plane_pad;
  bool fail = false;
  if (P > 1)
    for (int i = 0; i < 2; i++) {
      m->send[i] = malloc(m->buf_len * sizeof(double));
      m->recv[i] = malloc(m->buf_len * sizeof(double));
      fail |= !m->send[i] || !m->recv[i];
    }
  m->field = malloc(3 * m->nlocal * sizeof(double));
  /* the covered cells are booked in a chain over the ranks (book_chained), not by the window alone */
  if (P > 1 && m->two_phase && plan->solids) {
    m->old_kind = malloc(m->nlocal);
    fail |= !m->old_kind;
    if (m->old_kind) msc_lbm_sub_defer_booking(m->local, m->old_kind);
  }
  m->counts = malloc((size_t)P * sizeof(int));
  m->displs = malloc((size_t)P * sizeof(int));
  fail |= !m->field || !m->counts || !m->displs;
  if (agree(m, fail ? msc_error_set(err, "", "out of memory for the mpi backend's buffers") : 0, err)) {
    mpi_destroy((msc_backend *)m);
    return -1;
  }
  m->stats.ghost_planes = G;
  m->stats.depth_phi = m->depth_phi;
  *out = (msc_backend *)m;
  return 0;
}

/* ---- the exchange of planes between the two neighbours ---- */

/* What one exchange carries, the same on both sides of every face. */
typedef struct xspec {
  int dist_depth;  /* planes of g (and h) next to the face */
  bool with_h;     /* h too */
  bool all_pops;   /* every population, else only those that cross toward the receiver */
  int phi_depth;   /* planes of phi */
  bool phi_padded; /* whole padded planes (with their x and y halo), else the nx ny cells */
} xspec;

/* the first of the d planes a face sends from (ghost false) or receives into (ghost true); side 0 is the
 * lower face, 1 the upper one */
static int face_planes(const mpi_backend *m, int side, bool ghost, int d) {
  if (side == 0) return ghost ? m->own_lo - d : m->own_lo;
  return ghost ? m->own_hi : m->own_hi - d;
}

/* Copies the planes of one face between the window and buf (to_buf packs, else unpacks; buf NULL only
 * counts). Returns the doubles moved. Populations sent up (and received from below) have e_z = +1. */
static size_t face_copy(mpi_backend *m, const xspec *s, int side, bool ghost, double *buf, bool to_buf) {
  size_t at = 0;
  const int up = (side == 1) != ghost;
  for (int which = 0; which < (s->with_h ? 2 : 1) && s->dist_depth > 0; which++) {
    int q = 0;
    size_t n = 0;
    double *f = msc_lbm_sub_dist(m->local, which, &q, &n);
    if (!f) continue;
    const int z = face_planes(m, side, ghost, s->dist_depth);
    const size_t len = (size_t)s->dist_depth * m->plane;
    const int np = s->all_pops ? q : m->npops[which][up];
    for (int k = 0; k < np; k++) {
      const int a = s->all_pops ? k : m->pops[which][up][k];
      double *p = f + (size_t)a * n + (size_t)z * m->plane;
      if (buf) {
        if (to_buf)
          memcpy(buf + at, p, len * sizeof(double));
        else
          memcpy(p, buf + at, len * sizeof(double));
      }
      at += len;
    }
  }
  if (s->phi_depth > 0 && m->two_phase) {
    double *phi = msc_lbm_sub_phi(m->local);
    const int z = face_planes(m, side, ghost, s->phi_depth);
    if (s->phi_padded) {
      const size_t len = (size_t)s->phi_depth * m->plane_pad;
      double *p = phi + (size_t)(z + 1) * m->plane_pad;
      if (buf) {
        if (to_buf)
          memcpy(buf + at, p, len * sizeof(double));
        else
          memcpy(p, buf + at, len * sizeof(double));
      }
      at += len;
    } else {
      const size_t row = (size_t)m->nx + 2;
      for (int zz = z; zz < z + s->phi_depth; zz++)
        for (int y = 0; y < m->ny; y++) {
          double *p = phi + (size_t)(zz + 1) * m->plane_pad + (size_t)(y + 1) * row + 1;
          if (buf) {
            if (to_buf)
              memcpy(buf + at, p, (size_t)m->nx * sizeof(double));
            else
              memcpy(p, buf + at, (size_t)m->nx * sizeof(double));
          }
          at += (size_t)m->nx;
        }
    }
  }
  return at;
}

enum {
  TAG_UP = 71,
  TAG_DOWN = 72,
  TAG_BOOK_UP = 74,
  TAG_BOOK_DOWN = 75,
  TAG_BOOK_WRAP = 76,
  TAG_BOOK_WRAP_DOWN = 77
};

/* An exchange in flight. */
typedef struct xfer {
  xspec spec;
  MPI_Request req[4];
  int n;
} xfer;

/* Posts the receives, packs and posts the sends (one message per face). */
static int xfer_begin(mpi_backend *m, const xspec *s, xfer *x, msc_error *err) {
  x->spec = *s;
  x->n = 0;
  int rc = MPI_SUCCESS;
  const size_t len = face_copy(m, s, 0, false, NULL, true);
  if (len > m->buf_len || len > (size_t)INT32_MAX)
    return msc_error_set(err, "", "mpi backend: a halo message of %zu values does not fit its buffer", len);
  if (m->lower >= 0)
    rc |= MPI_Irecv(m->recv[0], (int)len, MPI_DOUBLE, m->lower, TAG_UP, m->comm, &x->req[x->n++]);
  if (m->upper >= 0)
    rc |= MPI_Irecv(m->recv[1], (int)len, MPI_DOUBLE, m->upper, TAG_DOWN, m->comm, &x->req[x->n++]);
  if (m->lower >= 0) {
    face_copy(m, s, 0, false, m->send[0], true);
    rc |= MPI_Isend(m->send[0], (int)len, MPI_DOUBLE, m->lower, TAG_DOWN, m->comm, &x->req[x->n++]);
    m->bytes_this_step += len * sizeof(double);
  }
  if (m->upper >= 0) {
    face_copy(m, s, 1, false, m->send[1], true);
    rc |= MPI_Isend(m->send[1], (int)len, MPI_DOUBLE, m->upper, TAG_UP, m->comm, &x->req[x->n++]);
    m->bytes_this_step += len * sizeof(double);
  }
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Isend/Irecv", rc);
  return 0;
}

/* Lets Open MPI move the messages while the caller computes (large messages move only inside MPI calls). */
static void xfer_poll(xfer *x) {
  if (!x || x->n == 0) return;
  int done = 0;
  MPI_Testall(x->n, x->req, &done, MPI_STATUSES_IGNORE);
}

static int xfer_end(mpi_backend *m, xfer *x, msc_error *err) {
  const double t0 = MPI_Wtime();
  const int rc = MPI_Waitall(x->n, x->req, MPI_STATUSES_IGNORE);
  m->wait_this_step += MPI_Wtime() - t0;
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Waitall", rc);
  if (m->lower >= 0) face_copy(m, &x->spec, 0, true, m->recv[0], false);
  if (m->upper >= 0) face_copy(m, &x->spec, 1, true, m->recv[1], false);
  x->n = 0;
  return 0;
}

static int exchange(mpi_backend *m, const xspec *s, msc_error *err) {
  xfer x;
  if (xfer_begin(m, s, &x, err)) return -1;
  return xfer_end(m, &x, err);
}

/* the exchanges of the step: the crossing populations of g and h next to each face, and phi */
static const xspec X_DIST = {1, true, false, 0, false};
static xspec x_phi(const mpi_backend *m) {
  const xspec s = {0, false, false, m->depth_phi, false};
  return s;
}

/* Gathers (gather true) or sweeps planes [z_lo, z_hi) in chunks, polling the exchange in flight. */
static void planes_chunked(mpi_backend *m, int z_lo, int z_hi, bool gather, xfer *x) {
  for (int z = z_lo; z < z_hi; z += MSC_MPI_CHUNK_PLANES) {
    const int e = z + MSC_MPI_CHUNK_PLANES < z_hi ? z + MSC_MPI_CHUNK_PLANES : z_hi;
    if (gather)
      msc_lbm_sub_gather(m->local, z, e);
    else
      msc_lbm_sub_sweep(m->local, z, e);
    xfer_poll(x);
  }
}

/* The owned planes that read no neighbour's data of the exchange in flight: one plane in from each face
 * that has a neighbour (the pull and phi stencils reach one plane). */
static void interior(const mpi_backend *m, int f_lo, int f_hi, int *a, int *b) {
  *a = f_lo + (m->lower >= 0 || f_lo > m->own_lo ? 1 : 0);
  *b = f_hi - (m->upper >= 0 || f_hi < m->own_hi ? 1 : 0);
  if (*b <= *a) *a = *b = m->own_lo;
}

/* Phase 1 of the step: the crossing populations travel while the interior gathers phi; the rim follows.
 * Then phase 2 starts: phi travels (x returns it in flight). One fluid: only the populations. */
static int begin_phases(mpi_backend *m, xfer *x, msc_error *err) {
  xfer xd = {.n = 0};
  const bool send_dist = !m->dist_ok;
  if (send_dist && xfer_begin(m, &X_DIST, &xd, err)) return -1;
  if (!m->two_phase) {
    *x = xd; /* one fluid: the interior sweep overlaps the populations */
    return 0;
  }
  int a, b;
  interior(m, m->own_lo, m->own_hi, &a, &b);
  planes_chunked(m, a, b, true, send_dist ? &xd : NULL);
  if (send_dist && xfer_end(m, &xd, err)) return -1;
  m->dist_ok = true;
  msc_lbm_sub_gather(m->local, m->own_lo, a);
  msc_lbm_sub_gather(m->local, b, m->own_hi);
  const xspec sp = x_phi(m);
  return xfer_begin(m, &sp, x, err);
}

/* phi current on the owned planes and depth_phi beyond, with the wetting ghosts of the current solids */
static int ensure_phi(mpi_backend *m, msc_error *err) {
  if (!m->two_phase) {
    if (!m->dist_ok && exchange(m, &X_DIST, err)) return -1;
    m->dist_ok = true;
    return 0;
  }
  if (!m->phi_ok) {
    xfer x;
    if (begin_phases(m, &x, err) || xfer_end(m, &x, err)) return -1;
    m->phi_ok = true;
  } else if (!m->dist_ok) {
    if (exchange(m, &X_DIST, err)) return -1;
    m->dist_ok = true;
  }
  msc_lbm_sub_fill_ghosts(m->local);
  msc_lbm_sub_set_phi_fresh(m->local);
  return 0;
}

static int step_once(mpi_backend *m, msc_error *err) {
  const double t0 = MPI_Wtime();
  m->bytes_this_step = 0;
  m->wait_this_step = 0;
  if (m->phi_ok || (!m->two_phase && m->dist_ok)) {
    /* a reduce or fetch came first: everything the step reads is here */
    if (ensure_phi(m, err)) return -1;
    msc_lbm_sub_sweep(m->local, m->own_lo, m->own_hi);
  } else {
    xfer x;
    if (begin_phases(m, &x, err)) return -1;
    int a, b;
    if (m->two_phase) {
      /* the ghosts of the planes whose probes read owned phi are final now; the rest are filled again */
      msc_lbm_sub_fill_ghosts(m->local);
      interior(m, m->f_lo, m->f_hi, &a, &b);
    } else {
      interior(m, m->own_lo, m->own_hi, &a, &b);
    }
    planes_chunked(m, a, b, false, &x);
    if (x.n && xfer_end(m, &x, err)) return -1;
    m->dist_ok = true;
    if (m->two_phase) {
      m->phi_ok = true;
      msc_lbm_sub_fill_ghosts(m->local);
      msc_lbm_sub_set_phi_fresh(m->local);
    }
    msc_lbm_sub_sweep(m->local, m->own_lo, a);
    msc_lbm_sub_sweep(m->local, b, m->own_hi);
  }
  msc_lbm_sub_flip(m->local);
  m->dist_ok = m->phi_ok = false;
  m->stats.bytes_sent_step = m->bytes_this_step;
  m->stats.bytes_sent_total += m->bytes_this_step;
  m->stats.wait_seconds += m->wait_this_step;
  m->stats.step_seconds += MPI_Wtime() - t0;
  m->stats.steps++;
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

/* After set_solids: how deep phi must come from the neighbours (the largest reach of any rank, so both sides
 * of a face agree), and which owned planes read owned phi only. */
static int plan_phi_depth(mpi_backend *m, msc_error *err) {
  if (!m->two_phase) return 0;
  int below = 0, above = 0;
  msc_lbm_sub_ghost_reach(m->local, m->own_lo, m->own_hi, 1, &below, &above);
  int need = 1; /* the gradient, Laplacian and link stencils read one plane */
  if (m->lower >= 0 && below > need) need = below;
  if (m->upper >= 0 && above > need) need = above;
  int all = need;
  const int rc = MPI_Allreduce(&need, &all, 1, MPI_INT, MPI_MAX, m->comm);
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Allreduce", rc);
  if (all > m->ghost_planes)
    return msc_error_set(err, "",
                         "mpi backend: the wetting ghosts next to a slab face read phi %d planes beyond it, "
                         "more than the %d ghost planes a window stores (spheres below ~3 cells radius)",
                         all, m->ghost_planes);
  if (all != m->depth_phi) m->phi_ok = false;
  m->depth_phi = all;
  m->stats.depth_phi = all;
  msc_lbm_sub_local_planes(m->local, m->own_lo, m->own_hi, &m->f_lo, &m->f_hi);
  return 0;
}

/* copies every population of h on local planes [z, z + d) into buf (to_buf) or back; returns the doubles */
static size_t h_planes(mpi_backend *m, int z, int d, double *buf, bool to_buf) {
  int qp = 0;
  size_t n = 0, at = 0;
  double *h = msc_lbm_sub_dist(m->local, 1, &qp, &n);
  const size_t len = (size_t)d * m->plane;
  for (int a = 0; a < qp; a++) {
    double *p = h + (size_t)a * n + (size_t)z * m->plane;
    if (to_buf)
      memcpy(buf + at, p, len * sizeof(double));
    else
      memcpy(p, buf + at, len * sizeof(double));
    at += len;
  }
  return at;
}

/* The booking of the cells a moved solid covered, as one rank does it (docs/stability.md item 19): a covered
 * cell's gifts depend on the room its fluid neighbours have left after the cells booked before it in z
 * order, and the leftover goes over the whole lattice's interfaces. So the ranks book in turn, in z order:
 * rank r takes from rank r - 1 the two planes its booking changed that r reads (r - 1's last plane and r's
 * first) and the leftover so far, books its owned covered cells (reading and writing one plane beyond each
 * face), hands its own two face planes and the leftover on to r + 1 and sends back the plane of r - 1 it
 * changed. On a periodic axis rank 0 books first on one rank too, so its planes next to the lower face
 * (global nz - 1 and 0) go to the last rank before that books, and come back after. Slabs are at least
 * MSC_MPI_GHOST_PLANES thick, so no booking reaches two faces. Then the leftover is spread with the sums
 * chained as the record's are. The window's refill of uncovered cells before it is exact on its owned
 * planes and one plane beyond (the full exchange of 2 planes in mpi_set_solids). */
static int book_chained(mpi_backend *m, msc_error *err) {
  int pending = msc_lbm_sub_booking_pending(m->local), any = 0;
  int rc = MPI_Allreduce(&pending, &any, 1, MPI_INT, MPI_LOR, m->comm);
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Allreduce", rc);
  if (!any) return 0;
  const int P = m->size, r = m->rank;
  const bool periodic = m->glat.boundary[2] == MSC_BOUNDARY_PERIODIC;
  int qp = 0;
  size_t cells = 0;
  msc_lbm_sub_dist(m->local, 1, &qp, &cells);
  const size_t len2 = 2 * (size_t)qp * m->plane, len1 = (size_t)qp * m->plane;
  if (len2 + 1 > m->buf_len || len2 + 1 > (size_t)INT32_MAX)
    return msc_error_set(err, "", "mpi backend: a booking message of %zu values does not fit its buffer",
                         len2 + 1);
  MPI_Request req[2];
  int nreq = 0;
  double stranded = 0;
  /* the bookings before this rank's */
  if (r > 0) {
    rc = MPI_Recv(m->recv[0], (int)len2 + 1, MPI_DOUBLE, r - 1, TAG_BOOK_UP, m->comm, MPI_STATUS_IGNORE);
    if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Recv (booking)", rc);
    h_planes(m, m->own_lo - 1, 2, m->recv[0], false);
    stranded = m->recv[0][len2];
  }
  if (periodic && r == P - 1) {
    rc = MPI_Recv(m->recv[1], (int)len2, MPI_DOUBLE, 0, TAG_BOOK_WRAP, m->comm, MPI_STATUS_IGNORE);
    if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Recv (booking)", rc);
    h_planes(m, m->own_hi - 1, 2, m->recv[1], false);
  }
  msc_lbm_sub_book(m->local, m->own_lo, m->own_hi, &stranded);
  rc = MPI_SUCCESS;
  if (r < P - 1) {
    h_planes(m, m->own_hi - 1, 2, m->send[1], true);
    m->send[1][len2] = stranded;
    rc |= MPI_Isend(m->send[1], (int)len2 + 1, MPI_DOUBLE, r + 1, TAG_BOOK_UP, m->comm, &req[nreq++]);
  }
  if (periodic && r == 0) {
    h_planes(m, m->own_lo - 1, 2, m->send[0], true);
    rc |= MPI_Isend(m->send[0], (int)len2, MPI_DOUBLE, P - 1, TAG_BOOK_WRAP, m->comm, &req[nreq++]);
  }
  if (r > 0) {
    h_planes(m, m->own_lo - 1, 1, m->send[0], true);
    rc |= MPI_Isend(m->send[0], (int)len1, MPI_DOUBLE, r - 1, TAG_BOOK_DOWN, m->comm, &req[nreq++]);
  }
  if (periodic && r == P - 1) {
    h_planes(m, m->own_hi, 1, m->send[1], true);
    rc |= MPI_Isend(m->send[1], (int)len1, MPI_DOUBLE, 0, TAG_BOOK_WRAP_DOWN, m->comm, &req[nreq++]);
  }
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Isend (booking)", rc);
  /* the bookings after this rank's that changed its owned planes */
  if (r < P - 1) {
    rc = MPI_Recv(m->recv[1], (int)len1, MPI_DOUBLE, r + 1, TAG_BOOK_DOWN, m->comm, MPI_STATUS_IGNORE);
    if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Recv (booking)", rc);
    h_planes(m, m->own_hi - 1, 1, m->recv[1], false);
  }
  if (periodic && r == 0) {
    rc = MPI_Recv(m->recv[0], (int)len1, MPI_DOUBLE, P - 1, TAG_BOOK_WRAP_DOWN, m->comm, MPI_STATUS_IGNORE);
    if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Recv (booking)", rc);
    h_planes(m, m->own_lo, 1, m->recv[0], false);
  }
  rc = MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE);
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Waitall (booking)", rc);
  msc_lbm_sub_book_done(m->local);
  /* the leftover of the whole lattice, as the last rank has it; spread with chained sums */
  rc = MPI_Bcast(&stranded, 1, MPI_DOUBLE, P - 1, m->comm);
  if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Bcast (booking)", rc);
  if (stranded == 0.0) return 0;
  double v[2] = {0, 0};
  if (chain_begin(m, v, 2, err)) return -1;
  msc_lbm_sub_spread_sums(m->local, m->own_lo, m->own_hi, &v[0], &v[1]);
  if (chain_end(m, v, 2, err)) return -1;
  msc_lbm_sub_spread_apply(m->local, m->own_lo, m->own_hi, stranded, v[0], v[1]);
  return 0;
}

static int mpi_set_solids(msc_backend *bb, const msc_solids *solids, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.set_solids(m->local, solids, err);
  /* the refill of uncovered cells and the booking of covered ones read (and write) every population of the
   * cells next to them, and the booking reads the room left in their neighbours: the 2 planes beyond each
   * face must hold the owners' current values. The window refills; the booking follows in a chain over the
   * ranks (book_chained: it depends on every cell booked before in z order and on whole-lattice sums). */
  const xspec full = {2, true, true, 0, false};
  if (exchange(m, &full, err)) return -1;
  /* the window knows where it sits (msc_lbm_sub_set_window): the solids go in as the scene has them */
  const int rc = msc_backend_cpu.set_solids(m->local, solids, err);
  if (rc == 0) msc_lbm_sub_keep_links(m->local, m->own_lo, m->own_hi);
  m->ns_global = solids ? solids->n_spheres : 0;
  if (agree(m, rc, err)) return -1;
  if (m->two_phase && book_chained(m, err)) return -1;
  /* a moved solid that covered or uncovered a cell anywhere makes phi stale on one rank (boundary.c): so it
   * is stale everywhere, as on one rank; the ghost-plane cells the window refilled from planes it does not
   * hold are sent again by their owners before the next step */
  int fresh = msc_lbm_sub_phi_fresh(m->local) || !m->two_phase, all_fresh = 0;
  const int mrc = MPI_Allreduce(&fresh, &all_fresh, 1, MPI_INT, MPI_LAND, m->comm);
  if (mrc != MPI_SUCCESS) return mpi_fail(err, "MPI_Allreduce", mrc);
  if (!all_fresh) {
    msc_lbm_sub_touch(m->local);
    m->phi_ok = m->dist_ok = false;
  }
  /* (a single-phase window never marks phi: refilled cells are found again by a full dist exchange) */
  if (!m->two_phase) m->dist_ok = false;
  return plan_phi_depth(m, err);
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
  /* the window's planes near its far ends took equilibria from a phi gradient the window cannot compute
   * exactly (wetting ghosts beyond it): the owners send theirs before the first step */
  m->dist_ok = m->phi_ok = false;
  return 0;
}

static int mpi_step(msc_backend *bb, long n, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.step(m->local, n, err);
  if (n < 0) return msc_error_set(err, "", "step: negative step count %ld", n);
  for (long i = 0; i < n; i++)
    if (step_once(m, err)) return -1;
  return 0;
}

/* The slab rule of mpi_create: rank k's owned planes [lo, hi). */
static void slab_of(const mpi_backend *m, int k, int *lo, int *hi) {
  const int base = m->nz_global / m->size, extra = m->nz_global % m->size;
  *lo = k * base + (k < extra ? k : extra);
  *hi = *lo + base + (k < extra ? 1 : 0);
}

/* The planes rank k dilates its mask from: its owned planes and r = msc_volume_mask_radius planes beyond
 * each face, clipped at a wall (window plane j is global plane (first + j) mod nz). When they would cover
 * the ring of a periodic z (own + 2 r >= nz) the window is the whole lattice and wraps (ring true). */
static void mask_window(const mpi_backend *m, int k, int r, int *first, int *len, bool *ring) {
  int lo, hi;
  slab_of(m, k, &lo, &hi);
  const int nz = m->nz_global;
  *ring = false;
  if (m->glat.boundary[2] == MSC_BOUNDARY_PERIODIC) {
    if (hi - lo + 2 * r >= nz) {
      *first = 0;
      *len = nz;
      *ring = true;
    } else {
      *first = lo - r;
      *len = hi - lo + 2 * r;
    }
  } else {
    *first = lo - r > 0 ? lo - r : 0;
    *len = (hi + r < nz ? hi + r : nz) - *first;
  }
}

static int plane_owner(const mpi_backend *m, int z) {
  const int nz = m->nz_global, P = m->size, base = nz / P, extra = nz % P, big = extra * (base + 1);
  return z < big ? z / (base + 1) : extra + (z - big) / base;
}

/* The cells the operator may change (lbm/volume_mask.h) over ranks: each rank flags the interface cells of
 * its owned planes (phi one plane beyond each face is current) and dilates the flags of its mask window
 * (mask_window: its planes and r = ceil(2 W) beyond each face) for its own planes, so the mask is the one
 * lattice's. Only the planes of another rank's window are sent to it, one message per rank whose window
 * holds owned planes (the face neighbours while slabs are at least r planes thick): 2 r planes of one byte a
 * cell in all per rank, instead of the whole lattice's flags gathered on every rank (session 6). */
static int mpi_volume_mask(mpi_backend *m, uint8_t **mask_out, msc_error *err) {
  *mask_out = NULL;
  const int r = msc_volume_mask_radius(m->glat.width_lat), P = m->size, nz = m->nz_global;
  int first, len;
  bool ring;
  mask_window(m, m->rank, r, &first, &len, &ring);
  const size_t n_win = m->plane * (size_t)len, own = m->plane * (size_t)(m->hi - m->lo);
  uint8_t *win = calloc(n_win ? n_win : 1, 1), *tmp = malloc(n_win ? n_win : 1),
          *mask = malloc(own ? own : 1);
  uint8_t *sendbuf = NULL, *recvbuf = malloc(n_win ? n_win : 1);
  MPI_Request *req = malloc(2 * (size_t)P * sizeof *req);
  int *recv_at = malloc((size_t)P * 2 * sizeof(int));
  int rc = 0;
  if (!win || !tmp || !mask || !req || !recvbuf || !recv_at)
    rc = msc_error_set(err, "", "change_volume: out of memory for the interface mask (%zu cells)", n_win);
  else if (m->plane > 2147483647u / (size_t)(nz > 0 ? nz : 1))
    rc = msc_error_set(err, "", "change_volume: planes of %zu cells are too large to send", m->plane);
  /* the bytes this rank sends: its owned planes in each other rank's window */
  size_t n_send = 0;
  for (int k = 0; k < P && rc == 0; k++) {
    if (k == m->rank) continue;
    int f, l;
    bool rg;
    mask_window(m, k, r, &f, &l, &rg);
    for (int j = 0; j < l; j++) n_send += plane_owner(m, ((f + j) % nz + nz) % nz) == m->rank;
  }
  if (rc == 0 && !(sendbuf = malloc(n_send * m->plane + 1)))
    rc = msc_error_set(err, "", "change_volume: out of memory for %zu planes of the interface mask", n_send);
  if (agree(m, rc, err)) {
    free(win);
    free(tmp);
    free(mask);
    free(sendbuf);
    free(recvbuf);
    free(recv_at);
    free(req);
    return -1;
  }
  const int j_own = m->lo - first >= 0 ? m->lo - first : m->lo - first + nz;
  msc_lbm_interface_flags(m->local, m->own_lo, m->own_hi, win + (size_t)j_own * m->plane);
  /* receives: the planes of the window owned by rank k, in window order, into their places after the wait
   * (a run of window planes of one owner is contiguous unless the window wraps past it) */
  int nreq = 0, mrc = MPI_SUCCESS;
  size_t at = 0;
  for (int k = 0; k < P; k++) {
    recv_at[2 * k] = (int)at;
    recv_at[2 * k + 1] = 0;
    if (k == m->rank) continue;
    int planes = 0;
    for (int j = 0; j < len; j++) planes += plane_owner(m, ((first + j) % nz + nz) % nz) == k;
    if (planes == 0) continue;
    recv_at[2 * k + 1] = planes;
    mrc |= MPI_Irecv(recvbuf + at * m->plane, (int)((size_t)planes * m->plane), MPI_BYTE, k, 78, m->comm,
                     &req[nreq++]);
    at += (size_t)planes;
  }
  size_t sent = 0;
  for (int k = 0; k < P; k++) {
    if (k == m->rank) continue;
    int f, l;
    bool rg;
    mask_window(m, k, r, &f, &l, &rg);
    const size_t start = sent;
    for (int j = 0; j < l; j++) {
      const int g = ((f + j) % nz + nz) % nz;
      if (plane_owner(m, g) != m->rank) continue;
      memcpy(sendbuf + sent * m->plane, win + (size_t)(((g - first) % nz + nz) % nz) * m->plane, m->plane);
      sent++;
    }
    if (sent > start)
      mrc |= MPI_Isend(sendbuf + start * m->plane, (int)((sent - start) * m->plane), MPI_BYTE, k, 78, m->comm,
                       &req[nreq++]);
  }
  if (mrc == MPI_SUCCESS) mrc = MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE);
  m->stats.mask_bytes_sent = sent * m->plane;
  if (mrc == MPI_SUCCESS) {
    for (int k = 0; k < P; k++) {
      if (k == m->rank || recv_at[2 * k + 1] == 0) continue;
      size_t q = (size_t)recv_at[2 * k];
      for (int j = 0; j < len; j++)
        if (plane_owner(m, ((first + j) % nz + nz) % nz) == k)
          memcpy(win + (size_t)j * m->plane, recvbuf + (q++) * m->plane, m->plane);
    }
    const int dims[3] = {m->nx, m->ny, len};
    const bool periodic[3] = {m->glat.boundary[0] == MSC_BOUNDARY_PERIODIC,
                              m->glat.boundary[1] == MSC_BOUNDARY_PERIODIC, ring};
    msc_dilate_chebyshev(win, tmp, dims, periodic, r, j_own, j_own + (m->hi - m->lo), mask);
  }
  free(recv_at);
  free(recvbuf);
  free(win);
  free(tmp);
  free(sendbuf);
  free(req);
  if (mrc != MPI_SUCCESS) {
    free(mask);
    return mpi_fail(err, "MPI_Isend/Irecv (interface mask)", mrc);
  }
  *mask_out = mask;
  return 0;
}

static int mpi_change_volume(msc_backend *bb, double dvolume, double *applied, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.change_volume(m->local, dvolume, applied, err);
  if (!m->plan.phase_field)
    return msc_error_set(err, "", "change_volume needs two fluids (the plan has no phase field)");
  if (!isfinite(dvolume)) return msc_error_set(err, "", "change_volume: volume %g is not finite", dvolume);
  if (ensure_phi(m, err)) return -1;
  uint8_t *mask;
  if (mpi_volume_mask(m, &mask, err)) return -1;
  /* volume.c, with each sum chained over the ranks */
  double done = 0, shift = 0;
  for (int pass = 0; pass < MSC_VOLUME_PASSES; pass++) {
    const double left = dvolume - done;
    if (fabs(left) <= 1e-12 * fmax(fabs(dvolume), 1e-300)) break;
    double band = 0;
    int rc = chain_begin(m, &band, 1, err);
    if (!rc) {
      msc_lbm_sub_band(m->local, m->own_lo, m->own_hi, mask, &band);
      rc = chain_end(m, &band, 1, err);
    }
    if (rc) {
      free(mask);
      return -1;
    }
    if (band <= 1e-14) break;
    const double A = msc_volume_pass_shift(shift, left / band);
    if (A == 0.0) break;
    double added = 0;
    rc = chain_begin(m, &added, 1, err);
    if (!rc) {
      msc_lbm_sub_apply_volume(m->local, m->own_lo, m->own_hi, mask, A, &added);
      rc = chain_end(m, &added, 1, err);
    }
    if (rc) {
      free(mask);
      return -1;
    }
    shift += A;
    done += added;
  }
  free(mask);
  double v[2] = {0, 0};
  if (chain_begin(m, v, 2, err)) return -1;
  msc_lbm_sub_phi_sum(m->local, m->own_lo, m->own_hi, &v[0], &v[1]);
  if (chain_end(m, v, 2, err)) return -1;
  if (v[1] > 0) msc_lbm_sub_set_rho_ref(m->local, v[0], v[1]);
  msc_lbm_sub_touch(m->local);
  /* h changed on owned cells next to the faces too */
  m->dist_ok = m->phi_ok = false;
  if (applied) *applied = done;
  return 0;
}

/* ---- grains over ranks (docs/scale-out.md section 4) ---- */

/* The rank holding the cell of a grain's centre (cell centres at origin + (i + 1/2) dx; a centre beyond a
 * wall face belongs to the slab next to it). */
static int grain_owner(void *user, const double x_si[3]) {
  const mpi_backend *m = user;
  const int nz = m->nz_global;
  const double zc = floor((x_si[2] - m->glat.origin[2]) / m->glat.dx_si);
  int z;
  if (!isfinite(zc)) {
    z = 0;
  } else if (m->glat.boundary[2] == MSC_BOUNDARY_PERIODIC) {
    const double w = fmod(zc, (double)nz);
    z = (int)(w < 0 ? w + nz : w);
  } else {
    z = zc < 0 ? 0 : (zc >= nz ? nz - 1 : (int)zc);
  }
  /* the slab rule of mpi_create: the first nz mod P slabs have one plane more */
  const int P = m->size, base = nz / P, extra = nz % P;
  const int big = extra * (base + 1);
  return z < big ? z / (base + 1) : extra + (z - big) / base;
}

static int grain_allgatherv(void *user, const void *mine, int n_mine, void *all, const int *counts,
                            const int *displs, msc_error *err) {
  mpi_backend *m = user;
  const int rc = MPI_Allgatherv(mine, n_mine, MPI_BYTE, all, counts, displs, MPI_BYTE, m->comm);
  return rc == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Allgatherv (grains)", rc);
}

/* The distance, m, from z_si to rank r's slab of cells (periodic along z: the shorter way round). */
static double slab_distance(const mpi_backend *m, double z_si, int r) {
  const int nz = m->nz_global, P = m->size, base = nz / P, extra = nz % P;
  const int lo = r * base + (r < extra ? r : extra), hi = lo + base + (r < extra ? 1 : 0);
  const double dx = m->glat.dx_si, z0 = m->glat.origin[2], zlo = z0 + lo * dx, zhi = z0 + hi * dx;
  if (m->glat.boundary[2] != MSC_BOUNDARY_PERIODIC)
    return z_si < zlo ? zlo - z_si : (z_si > zhi ? z_si - zhi : 0.0);
  const double L = nz * dx;
  double z = fmod(z_si - z0, L);
  if (z < 0) z += L;
  z += z0; /* in [z0, z0 + L) */
  if (z >= zlo && z <= zhi) return 0.0;
  const double below = z < zlo ? zlo - z : zlo + L - z, above = z > zhi ? z - zhi : z + L - zhi;
  return below < above ? below : above;
}

static int grain_reaches(void *user, const double x_si[3], double reach_si, int rank) {
  const mpi_backend *m = user;
  return isfinite(x_si[2]) ? slab_distance(m, x_si[2], rank) < reach_si : 1;
}

/* the ranks whose slabs lie within reach_si of this one's (either way round on a periodic axis). The gap
 * is counted in planes, so both sides of a pair find the same number and agree to exchange. */
static int grain_peers(void *user, double reach_si, int *out, int max) {
  const mpi_backend *m = user;
  const int nz = m->nz_global;
  const bool periodic = m->glat.boundary[2] == MSC_BOUNDARY_PERIODIC;
  int n = 0;
  for (int r = 0; r < m->size; r++) {
    if (r == m->rank) continue;
    int lo, hi;
    slab_of(m, r, &lo, &hi);
    /* planes strictly between the two slabs, going up from the lower one (and round the seam) */
    const int a = r < m->rank ? m->lo - hi : lo - m->hi;
    const int wrap = r < m->rank ? lo + nz - m->hi : m->lo + nz - hi;
    const int gap = periodic && wrap < a ? wrap : a;
    if (gap * m->glat.dx_si < reach_si) {
      if (n >= max) return -1;
      out[n++] = r;
    }
  }
  return n;
}

static int grain_exchange(void *user, int n_peers, const int *peers, const void *const *send,
                          const int *n_send, void **recv, int *n_recv, msc_error *err) {
  mpi_backend *m = user;
  enum { TAG_GHOST_N = 81, TAG_GHOST = 82 };
  MPI_Request *req = malloc(2 * (size_t)(n_peers > 0 ? n_peers : 1) * sizeof *req);
  if (!req) return msc_error_set(err, "", "out of memory for the ghost messages");
  int rc = MPI_SUCCESS, nr = 0;
  for (int k = 0; k < n_peers; k++) {
    recv[k] = NULL;
    rc |= MPI_Irecv(&n_recv[k], 1, MPI_INT, peers[k], TAG_GHOST_N, m->comm, &req[nr++]);
  }
  for (int k = 0; k < n_peers; k++)
    rc |= MPI_Isend(&n_send[k], 1, MPI_INT, peers[k], TAG_GHOST_N, m->comm, &req[nr++]);
  if (rc == MPI_SUCCESS) rc = MPI_Waitall(nr, req, MPI_STATUSES_IGNORE);
  nr = 0;
  for (int k = 0; rc == MPI_SUCCESS && k < n_peers; k++) {
    recv[k] = malloc(n_recv[k] > 0 ? (size_t)n_recv[k] : 1);
    if (!recv[k]) {
      free(req);
      return msc_error_set(err, "", "out of memory for a ghost message of %d bytes", n_recv[k]);
    }
    rc |= MPI_Irecv(recv[k], n_recv[k], MPI_BYTE, peers[k], TAG_GHOST, m->comm, &req[nr++]);
  }
  for (int k = 0; rc == MPI_SUCCESS && k < n_peers; k++)
    rc |= MPI_Isend(send[k], n_send[k], MPI_BYTE, peers[k], TAG_GHOST, m->comm, &req[nr++]);
  if (rc == MPI_SUCCESS) rc = MPI_Waitall(nr, req, MPI_STATUSES_IGNORE);
  free(req);
  return rc == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Isend/Irecv (ghost grains)", rc);
}

static int grain_allreduce_max(void *user, double *v, int n, msc_error *err) {
  mpi_backend *m = user;
  const int rc = MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_DOUBLE, MPI_MAX, m->comm);
  return rc == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Allreduce (grains)", rc);
}

static int mpi_attach_dem(msc_backend *bb, msc_dem *dem, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1 || !dem) return 0; /* one rank: the DEM as without MPI */
  const msc_dem_ranks rg = {.rank = m->rank,
                            .size = m->size,
                            .user = m,
                            .owner = grain_owner,
                            .allgatherv = grain_allgatherv,
                            .reaches = grain_reaches,
                            .peers = grain_peers,
                            .exchange = grain_exchange,
                            .allreduce_max = grain_allreduce_max};
  /* MSC_MPI_DEM_GATHER_ONLY set (a debugging aid, to compare): the whole state gathered every sub-step */
  msc_dem_ranks r = rg;
  if (getenv("MSC_MPI_DEM_GATHER_ONLY"))
    r.reaches = NULL, r.peers = NULL, r.exchange = NULL, r.allreduce_max = NULL;
  const int rc = msc_dem_set_ranks(dem, &r, err);
  if (rc == 0) m->dem = dem;
  return agree(m, rc, err);
}

/* The coupling step's force partials of each grain summed on its owner only, in rank order (the owner is the
 * one rank whose DEM reads them); the other ranks' entries are 0. A rank sends an owner only the grains it
 * has boundary links of (a partial that is not +0.0 bit for bit: a rank without links of a grain adds
 * exactly +0.0), as (index, values) records; the owner adds, rank by rank in order, each rank's values or
 * +0.0 where it sent none: the additions of the dense sum, so the same bits. Counts first (MPI_Alltoall of
 * one int per rank), then the records (MPI_Alltoallv). */
static int reduce_to_owners(mpi_backend *m, msc_reduction *fr, int ns, msc_error *err) {
  const int *owner = msc_dem_owners(m->dem);
  if (!owner || msc_dem_n_grains(m->dem) != ns)
    return msc_error_set(err, "", "mpi backend: %d spheres but the DEM divides %d grains", ns,
                         msc_dem_n_grains(m->dem));
  double *arrays[6] = {fr->force,  fr->force_pressure, fr->force_viscous,
                       fr->torque, fr->force_coupling, fr->torque_coupling};
  int k_present[6], np = 0;
  for (int k = 0; k < 6; k++)
    if (arrays[k]) k_present[np++] = k;
  const int P = m->size, me = m->rank, per = 3 * np, rec = per + 1; /* a record: the index, then the values */
  int *cnt = calloc(5 * (size_t)P, sizeof(int));
  unsigned char *touched = malloc(ns > 0 ? (size_t)ns : 1);
  if (!cnt || !touched) {
    free(cnt);
    free(touched);
    return msc_error_set(err, "", "out of memory for the grain owners' counts");
  }
  int *sc = cnt, *sd = cnt + P, *rcnt = cnt + 2 * P, *rd = cnt + 3 * P, *fill = cnt + 4 * P;
  size_t dense = 0;
  for (int g = 0; g < ns; g++) {
    bool any = false;
    for (int k = 0; k < np && !any; k++)
      for (int a = 0; a < 3; a++) {
        const double v = arrays[k_present[k]][3 * g + a];
        any |= v != 0.0 || signbit(v);
      }
    touched[g] = any;
    if (owner[g] != me) dense += (size_t)per * sizeof(double);
    if (any && owner[g] != me) sc[owner[g]] += rec;
  }
  int rc = MPI_Alltoall(sc, 1, MPI_INT, rcnt, 1, MPI_INT, m->comm);
  if (rc != MPI_SUCCESS) {
    free(cnt);
    free(touched);
    return mpi_fail(err, "MPI_Alltoall (grain force counts)", rc);
  }
  size_t n_send = 0, n_recv = 0;
  for (int r = 0; r < P; r++) {
    sd[r] = (int)n_send;
    rd[r] = (int)n_recv;
    n_send += (size_t)sc[r];
    n_recv += (size_t)rcnt[r];
  }
  double *send = malloc((n_send + n_recv + 1) * sizeof(double));
  /* the owner's sums, per owned grain in rank order: start from this rank's own values */
  if (!send || n_send + n_recv > (size_t)INT32_MAX) {
    free(send);
    free(cnt);
    free(touched);
    return msc_error_set(err, "", "out of memory for %d grains' force partials", ns);
  }
  double *recv = send + n_send;
  memcpy(fill, sd, (size_t)P * sizeof(int));
  for (int g = 0; g < ns; g++) {
    if (!touched[g] || owner[g] == me) continue;
    double *p = send + fill[owner[g]];
    p[0] = (double)g;
    for (int k = 0; k < np; k++)
      for (int a = 0; a < 3; a++) p[1 + 3 * k + a] = arrays[k_present[k]][3 * g + a];
    fill[owner[g]] += rec;
  }
  rc = MPI_Alltoallv(send, sc, sd, MPI_DOUBLE, recv, rcnt, rd, MPI_DOUBLE, m->comm);
  free(touched);
  if (rc != MPI_SUCCESS) {
    free(send);
    free(cnt);
    return mpi_fail(err, "MPI_Alltoallv (grain forces)", rc);
  }
  m->stats.coupling_bytes_sent = n_send * sizeof(double);
  m->stats.coupling_bytes_dense = dense;
  /* each rank's records arrive in ascending grain order: walk them alongside the owned grains */
  memcpy(fill, rd, (size_t)P * sizeof(int));
  int bad = 0;
  for (int g = 0; g < ns; g++) {
    const bool mine = owner[g] == me;
    for (int k = 0; k < np; k++)
      for (int a = 0; a < 3; a++) {
        double v = 0.0;
        if (mine)
          for (int r = 0; r < P; r++) {
            double x = 0.0;
            if (r == me)
              x = arrays[k_present[k]][3 * g + a];
            else if (fill[r] < rd[r] + rcnt[r] && recv[fill[r]] == (double)g)
              x = recv[fill[r] + 1 + 3 * k + a];
            v = r == 0 ? x : v + x;
          }
        arrays[k_present[k]][3 * g + a] = v;
      }
    if (mine)
      for (int r = 0; r < P; r++)
        if (r != me && fill[r] < rd[r] + rcnt[r] && recv[fill[r]] == (double)g) fill[r] += rec;
  }
  for (int r = 0; r < P; r++) bad |= fill[r] != rd[r] + rcnt[r];
  free(send);
  free(cnt);
  if (bad)
    return msc_error_set(err, "", "mpi backend: force partials arrived for grains this rank does not own");
  return 0;
}

/* Debugging aid (MSC_MPI_MESSAGE_BYTES set): at each record, one line on stderr per rank with what it has
 * sent: the steps' halo bytes, the last coupling step's grain force partials (and the dense all-grain
 * exchange they replace), the last interface mask, the DEM's gathers and neighbour messages, and the bytes
 * of this record's force arrays (reduced to rank 0, no longer broadcast back). */
static void message_bytes_line(const mpi_backend *m, int ns, const msc_reduction *fr) {
  long long gather = 0, neighbour = 0;
  long ghost_steps = 0;
  if (m->dem) msc_dem_message_bytes(m->dem, &gather, &neighbour, &ghost_steps);
  int arrays = 0;
  arrays += !!fr->force + !!fr->force_pressure + !!fr->force_viscous + !!fr->torque;
  fprintf(
      stderr,
      "meniscus-mpi bytes: rank %d of %d, step %ld: halo %zu per step (%zu total over %ld steps); coupling "
      "partials %zu (all grains: %zu); interface mask %zu; DEM gathers %lld, neighbour messages %lld "
      "(%ld sub-steps); record forces %zu to rank 0 (broadcast back before: %zu)\n",
      m->rank, m->size, msc_lbm_sub_step(m->local), m->stats.bytes_sent_step, m->stats.bytes_sent_total,
      m->stats.steps, m->stats.coupling_bytes_sent, m->stats.coupling_bytes_dense, m->stats.mask_bytes_sent,
      gather, neighbour, ghost_steps, (size_t)ns * 3 * (size_t)arrays * sizeof(double),
      m->rank == 0 ? (size_t)(m->size - 1) * (size_t)ns * 3 * (size_t)arrays * sizeof(double) : 0);
}

static int mpi_reduce_cells(mpi_backend *m, msc_reduction *out, msc_error *err);
static int mpi_reduce_forces(mpi_backend *m, msc_reduction *out, msc_error *err);

static int mpi_reduce(msc_backend *bb, msc_reduction *out, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.reduce(m->local, out, err);
  if (ensure_phi(m, err)) return -1;
  if (!out->forces_only && mpi_reduce_cells(m, out, err)) return -1;
  return mpi_reduce_forces(m, out, err);
}

/* the cell sums, chained: rank 0 starts, each rank continues in z order */
static int mpi_reduce_cells(mpi_backend *m, msc_reduction *out, msc_error *err) {
  double v[9];
  msc_reduction r;
  memset(&r, 0, sizeof r);
  msc_lbm_sub_reduce_start(&r);
  memcpy(r.region_lo, out->region_lo, sizeof r.region_lo); /* the sample region, whole-lattice cells */
  memcpy(r.region_hi, out->region_hi, sizeof r.region_hi);
  v[0] = r.volume_liquid, v[1] = r.volume_fluid, v[2] = r.kinetic_energy, v[3] = r.max_speed;
  v[4] = r.phi_min, v[5] = r.phi_max, v[6] = 1.0, v[7] = r.kinetic_energy_liquid;
  v[8] = r.volume_fluid_region;
  if (chain_begin(m, v, 9, err)) return -1;
  r.volume_liquid = v[0], r.volume_fluid = v[1], r.kinetic_energy = v[2], r.max_speed = v[3];
  r.phi_min = v[4], r.phi_max = v[5], r.finite = v[6] > 0.5, r.kinetic_energy_liquid = v[7];
  r.volume_fluid_region = v[8];
  msc_lbm_sub_reduce_cells(m->local, m->own_lo, m->own_hi, &r);
  v[0] = r.volume_liquid, v[1] = r.volume_fluid, v[2] = r.kinetic_energy, v[3] = r.max_speed;
  v[4] = r.phi_min, v[5] = r.phi_max, v[6] = r.finite ? 1.0 : 0.0, v[7] = r.kinetic_energy_liquid;
  v[8] = r.volume_fluid_region;
  if (chain_end(m, v, 9, err)) return -1;
  out->volume_liquid = m->plan.phase_field ? v[0] : v[1];
  out->volume_fluid = v[1];
  out->volume_fluid_region = v[8];
  out->kinetic_energy = v[2];
  out->kinetic_energy_liquid = v[7];
  out->max_speed = v[3];
  out->phi_min = v[4];
  out->phi_max = v[5];
  out->finite = v[6] > 0.5 && isfinite(v[0]) && isfinite(v[2]);
  return 0;
}

/* forces: each rank's owned links (msc_lbm_sub_keep_links), summed over ranks in rank order */
static int mpi_reduce_forces(mpi_backend *m, msc_reduction *out, msc_error *err) {
  const int ns = m->ns_global;
  if (!out->force || ns == 0) return 0;
  /* the link terms are extrapolated from x_f - e_a, one plane beyond the face: its moments pull g from
   * 2 planes out, its phi stencil reads phi (wetting ghosts included) 2 planes out, as their owners have them
   */
  const xspec links = {2, false, true, 2, true};
  if (exchange(m, &links, err)) return -1;
  msc_reduction fr;
  memset(&fr, 0, sizeof fr);
  fr.force = out->force;
  fr.force_pressure = out->force_pressure;
  fr.force_viscous = out->force_viscous;
  fr.torque = out->torque;
  fr.force_coupling = out->force_coupling;
  fr.torque_coupling = out->torque_coupling;
  msc_lbm_sub_forces(m->local, &fr);
  /* a coupling step (the DEM's forces): each grain's to its owner */
  if (m->dem && fr.force_coupling) return reduce_to_owners(m, &fr, ns, err);
  /* a record's: to rank 0, the writer, only; decisions taken from them come from rank 0 (share_root) */
  if (getenv("MSC_MPI_MESSAGE_BYTES")) message_bytes_line(m, ns, &fr);
  return msc_mpi_reduce_record_root(&fr, ns, m->comm, err);
}

static int mpi_share_root(msc_backend *bb, double *v, int n, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1 || n <= 0) return 0;
  const int rc = MPI_Bcast(v, n, MPI_DOUBLE, 0, m->comm);
  return rc == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Bcast (record decision)", rc);
}

static int mpi_fetch_field(msc_backend *bb, msc_field_bits which, double *host, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.fetch_field(m->local, which, host, err);
  if (ensure_phi(m, err)) return -1;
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

/* Checkpoint blob of one rank: which slab of which decomposition, then the window's own blob (its
 * populations, padded phi, step and rho_ref over every plane it holds). Restart needs the same rank count. */
typedef struct mpi_blob_header {
  char magic[8];
  int64_t ranks, rank, nz, lo, hi, ghost_planes;
  int64_t window_size;
} mpi_blob_header;

static int mpi_save_state(msc_backend *bb, void **blob, size_t *size, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.save_state(m->local, blob, size, err);
  void *w = NULL;
  size_t wsize = 0;
  char *p = NULL;
  int rc = msc_backend_cpu.save_state(m->local, &w, &wsize, err);
  if (rc == 0 && !(p = malloc(sizeof(mpi_blob_header) + wsize)))
    rc = msc_error_set(err, "", "save_state: out of memory for %zu bytes", wsize);
  if (rc == 0) {
    const mpi_blob_header h = {{'M', 'S', 'C', 'M', 'P', 'I', '1', 0},
                               m->size,
                               m->rank,
                               m->nz_global,
                               m->lo,
                               m->hi,
                               m->ghost_planes,
                               (int64_t)wsize};
    memcpy(p, &h, sizeof h);
    memcpy(p + sizeof h, w, wsize);
    *blob = p;
    *size = sizeof h + wsize;
  }
  free(w);
  if (agree(m, rc, err)) {
    free(rc == 0 ? p : NULL);
    if (rc == 0) *blob = NULL;
    return -1;
  }
  return 0;
}

static int mpi_load_state(msc_backend *bb, const void *blob, size_t size, msc_error *err) {
  mpi_backend *m = as_mpi(bb);
  if (m->size == 1) return msc_backend_cpu.load_state(m->local, blob, size, err);
  mpi_blob_header h;
  int rc = 0;
  if (size < sizeof h || memcmp(blob, "MSCMPI1", 8) != 0) {
    rc = msc_error_set(err, "", "load_state: rank %d's checkpoint was not written by a run over ranks",
                       m->rank);
  } else {
    memcpy(&h, blob, sizeof h);
    if (h.ranks != m->size || h.rank != m->rank || h.nz != m->nz_global || h.lo != m->lo || h.hi != m->hi ||
        h.ghost_planes != m->ghost_planes || (size_t)h.window_size != size - sizeof h)
      rc = msc_error_set(
          err, "",
          "load_state: the checkpoint of rank %d was written by rank %lld of %lld ranks (planes "
          "%lld..%lld of %lld); this run has %d ranks (planes %d..%d of %d): restart on the same "
          "rank count",
          m->rank, (long long)h.rank, (long long)h.ranks, (long long)h.lo, (long long)h.hi, (long long)h.nz,
          m->size, m->lo, m->hi, m->nz_global);
    else
      rc = msc_backend_cpu.load_state(m->local, (const char *)blob + sizeof h, size - sizeof h, err);
  }
  if (agree(m, rc, err)) return -1;
  /* every rank's file must be of the same step: a set torn by a crash between the ranks' writes is refused */
  long long step = msc_lbm_sub_step(m->local), lo = step, hi = step;
  int mrc = MPI_Allreduce(&step, &lo, 1, MPI_LONG_LONG, MPI_MIN, m->comm);
  if (mrc == MPI_SUCCESS) mrc = MPI_Allreduce(&step, &hi, 1, MPI_LONG_LONG, MPI_MAX, m->comm);
  if (mrc != MPI_SUCCESS) return mpi_fail(err, "MPI_Allreduce", mrc);
  if (lo != hi)
    return msc_error_set(
        err, "",
        "load_state: the ranks' checkpoints are of different steps (%lld .. %lld): the set was "
        "torn by a crash while it was written",
        lo, hi);
  m->dist_ok = m->phi_ok = false;
  return 0;
}

int msc_backend_mpi_halo_stats(const msc_backend *b, msc_mpi_halo_stats *out) {
  memset(out, 0, sizeof *out);
  if (!b) return -1;
  *out = ((const mpi_backend *)b)->stats;
  return 0;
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
    .attach_dem = mpi_attach_dem,
    .share_root = mpi_share_root,
};
