/* Domain decomposition planning (meniscus/decomp.h, docs/scale-out.md): boxes, neighbours, halo bytes and
 * memory per rank, from arithmetic alone. */
#include "meniscus/decomp.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void msc_decomp_request_init(msc_decomp_request *req) {
  memset(req, 0, sizeof *req);
  for (int d = 0; d < 3; d++) {
    req->n[d] = 1;
    req->boundary[d] = MSC_BOUNDARY_PERIODIC;
  }
  req->ranks = 1;
  req->q_hydro = 19;
  req->q_phase = 7;
  req->halo_dist = MSC_DECOMP_HALO_DIST;
  req->halo_phi = MSC_DECOMP_HALO_PHI;
  req->min_thickness = MSC_DECOMP_MIN_THICKNESS;
}

void msc_decomp_request_from_plan(const msc_lattice_params *lat, const msc_plan *plan, int ranks,
                                  msc_decomp_request *req) {
  msc_decomp_request_init(req);
  for (int d = 0; d < 3; d++) {
    req->n[d] = lat->n[d];
    req->boundary[d] = lat->boundary[d];
  }
  req->ranks = ranks;
  req->q_hydro = plan->lattice ? plan->q_hydro : 0;
  req->q_phase = plan->phase_field ? plan->q_phase : 0;
  req->bytes_per_cell = plan->bytes_per_cell;
  if (!plan->solids) req->halo_phi = 1; /* the stencils alone: no wetting ghost next to a face */
}

void msc_decomp_request_cpu_ranks(const msc_plan *plan, msc_decomp_request *req) {
  req->parts[0] = req->parts[1] = 1;
  req->parts[2] = req->ranks;
  req->window_planes = req->ranks > 1 ? MSC_DECOMP_WINDOW_PLANES : 0;
  /* engine/protocol/run.c allocate_buffers: pressure, solid_d (8), owner (4), solid (1), phi, velocity */
  size_t per_cell = 8 + 8 + 4 + 1;
  if (plan->phase_field) per_cell += 8;
  if (plan->snapshot_fields & MSC_FIELD_VELOCITY) per_cell += 24;
  req->replicated_bytes = per_cell * (size_t)req->n[0] * (size_t)req->n[1] * (size_t)req->n[2];
}

/* ---- velocity sets ---- */

static int in_set(int q, const int e[3]) {
  const int m = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
  switch (q) {
  case 7:
    return m <= 1;
  case 15:
    return m <= 1 || m == 3;
  case 19:
    return m <= 2;
  case 27:
    return 1;
  default:
    return 0;
  }
}

uint32_t msc_halo_mask_of_velocity(const int e[3]) {
  uint32_t mask = 0;
  for (int i = 0; i < 27; i++) {
    if (i == 13) continue;
    int dir[3], ok = 1;
    msc_dir_of_index(i, dir);
    for (int d = 0; d < 3; d++)
      if (dir[d] != 0 && e[d] != dir[d]) ok = 0;
    if (ok) mask |= (uint32_t)1 << i;
  }
  return mask;
}

/* Closed form (the planner calls it for every direction of every rank of every candidate grid): with k axes
 * fixed by dir, a vector of the set matches when its other 3 - k components hold m non-zeros such that
 * |e|^2 = k + m is in the set; there are C(3 - k, m) 2^m such vectors. */
int msc_decomp_crossing(int q, const int dir[3]) {
  const int k = (dir[0] != 0) + (dir[1] != 0) + (dir[2] != 0);
  if (k == 0) return 0;
  int count = 0;
  for (int m = 0; m <= 3 - k; m++) {
    int e[3] = {0, 0, 0};
    for (int i = 0; i < k + m; i++) e[i] = 1; /* any vector with |e|^2 = k + m */
    if (!in_set(q, e)) continue;
    const int choose = m == 0 ? 1 : (m == 1 ? 3 - k : (m == 2 ? ((3 - k) == 2 ? 1 : 0) : 0));
    count += choose * (1 << m);
  }
  return count;
}

void msc_padded_init(msc_padded *p, const int size[3], int pad) {
  for (int d = 0; d < 3; d++) p->size[d] = size[d];
  p->pad = pad;
  p->sx = (size_t)(size[0] + 2 * pad);
  p->sy = p->sx * (size_t)(size[1] + 2 * pad);
  p->n = p->sy * (size_t)(size[2] + 2 * pad);
}

/* ---- boxes and neighbours ---- */

static int part_lo(int n, int p, int i) {
  const int q = n / p, r = n % p;
  return i * q + (i < r ? i : r);
}

static int part_of(int n, int p, int x) {
  const int q = n / p, r = n % p;
  /* the first r parts hold q + 1 cells */
  if (x < r * (q + 1)) return x / (q + 1);
  return r + (x - r * (q + 1)) / q;
}

int msc_decomp_rank_of(const msc_decomp *d, const int coord[3]) {
  for (int a = 0; a < 3; a++)
    if (coord[a] < 0 || coord[a] >= d->parts[a]) return -1;
  return coord[0] + d->parts[0] * (coord[1] + d->parts[1] * coord[2]);
}

static void coord_of(const msc_decomp *d, int rank, int coord[3]) {
  coord[0] = rank % d->parts[0];
  coord[1] = (rank / d->parts[0]) % d->parts[1];
  coord[2] = rank / (d->parts[0] * d->parts[1]);
}

int msc_decomp_owner(const msc_decomp *d, const int cell[3]) {
  int coord[3];
  for (int a = 0; a < 3; a++) {
    const int n = d->req.n[a];
    int x = cell[a];
    if (x < 0 || x >= n) {
      if (d->req.boundary[a] != MSC_BOUNDARY_PERIODIC) return -1;
      x %= n;
      if (x < 0) x += n;
    }
    coord[a] = part_of(n, d->parts[a], x);
  }
  return msc_decomp_rank_of(d, coord);
}

int msc_decomp_neighbor(const msc_decomp *d, int rank, const int dir[3]) {
  const int ranks = d->parts[0] * d->parts[1] * d->parts[2];
  if (rank < 0 || rank >= ranks) return -1;
  int c[3];
  coord_of(d, rank, c);
  for (int a = 0; a < 3; a++) {
    c[a] += dir[a];
    if (c[a] < 0 || c[a] >= d->parts[a]) {
      if (d->req.boundary[a] != MSC_BOUNDARY_PERIODIC) return -1;
      c[a] = (c[a] + d->parts[a]) % d->parts[a];
    }
  }
  return msc_decomp_rank_of(d, c);
}

/* cells of the halo region of direction dir at the given depth */
static size_t region_cells(const int size[3], const int dir[3], int depth) {
  size_t c = 1;
  for (int a = 0; a < 3; a++) c *= (size_t)(dir[a] == 0 ? size[a] : depth);
  return c;
}

int msc_decomp_subdomain(const msc_decomp *d, int rank, msc_subdomain *out) {
  const int ranks = d->parts[0] * d->parts[1] * d->parts[2];
  if (rank < 0 || rank >= ranks) return -1;
  memset(out, 0, sizeof *out);
  out->rank = rank;
  coord_of(d, rank, out->coord);
  out->cells = 1;
  out->padded_cells = 1;
  for (int a = 0; a < 3; a++) {
    out->lo[a] = part_lo(d->req.n[a], d->parts[a], out->coord[a]);
    out->hi[a] = part_lo(d->req.n[a], d->parts[a], out->coord[a] + 1);
    out->size[a] = out->hi[a] - out->lo[a];
    out->cells *= (size_t)out->size[a];
    out->padded_cells *= (size_t)(out->size[a] + 2 * d->pad);
    for (int s = 0; s < 2; s++) {
      int dir[3] = {0, 0, 0};
      dir[a] = s ? 1 : -1;
      out->neighbor[a][s] = msc_decomp_neighbor(d, rank, dir);
    }
  }
  /* every direction whose neighbour is another rank: one region per direction, one message per peer */
  int peers[26], n_peers = 0;
  size_t dist = 0, phi = 0;
  for (int i = 0; i < 27; i++) {
    if (i == 13) continue;
    int dir[3];
    msc_dir_of_index(i, dir);
    const int nb = msc_decomp_neighbor(d, rank, dir);
    if (nb < 0 || nb == rank) continue;
    /* the window storage pads split axes only: a direction along an unsplit axis is a local wrap there */
    bool local = false;
    for (int a = 0; a < 3; a++) local |= d->req.window_planes > 0 && dir[a] != 0 && d->parts[a] == 1;
    if (local) continue;
    int seen = 0;
    for (int k = 0; k < n_peers; k++)
      if (peers[k] == nb) seen = 1;
    if (!seen) peers[n_peers++] = nb;
    /* what we receive from dir is what crosses toward -dir; the velocity sets are symmetric */
    const int pops = msc_decomp_crossing(d->req.q_hydro, dir) + msc_decomp_crossing(d->req.q_phase, dir);
    dist += region_cells(out->size, dir, d->req.halo_dist) * (size_t)pops * sizeof(double);
    if (d->req.q_phase > 0) phi += region_cells(out->size, dir, d->req.halo_phi) * sizeof(double);
  }
  out->n_peers = n_peers;
  out->halo_bytes_dist = dist;
  out->halo_bytes_phi = phi;
  out->halo_bytes = dist + phi;
  out->memory_bytes =
      out->padded_cells * d->req.bytes_per_cell + 2 * out->halo_bytes + d->req.replicated_bytes;
  if (d->req.window_planes > 0) {
    /* the CPU backend over ranks (engine/mpi/backend_mpi.c): a window of the owned box plus window_planes
     * beyond each face with a neighbour; send and receive buffers of both faces for its largest message
     * (every g and h population of 2 planes and window_planes padded planes of phi); a window-sized buffer of
     * 3 doubles a cell for fetch_field */
    const int G = d->req.window_planes;
    size_t window = 1, face = 0;
    for (int a = 0; a < 3; a++) {
      int n = out->size[a];
      if (d->parts[a] > 1) {
        n += (out->neighbor[a][0] >= 0 ? G : 0) + (out->neighbor[a][1] >= 0 ? G : 0);
        face = out->cells / (size_t)out->size[a];
      }
      window *= (size_t)n;
    }
    const size_t pad_face = face ? face + 2 * (size_t)(out->size[0] + out->size[1]) + 4 : 0; /* z slabs */
    const size_t q = (size_t)d->req.q_hydro + (size_t)d->req.q_phase;
    const size_t staging = 4 * sizeof(double) * (2 * q * face + (size_t)G * pad_face);
    out->padded_cells = window;
    out->memory_bytes =
        window * d->req.bytes_per_cell + staging + 3 * sizeof(double) * window + d->req.replicated_bytes;
  }
  return 0;
}

/* ---- choosing the grid ---- */

static int axis_needs_halo(const msc_decomp *d, int a) {
  return d->parts[a] > 1 || d->req.boundary[a] == MSC_BOUNDARY_PERIODIC;
}

/* thinnest subdomain along split axes (INT_MAX-like when nothing is split) */
static int thinnest(const msc_decomp *d) {
  int t = 1 << 30;
  for (int a = 0; a < 3; a++)
    if (d->parts[a] > 1 && d->req.n[a] / d->parts[a] < t) t = d->req.n[a] / d->parts[a];
  return t;
}

static double total_halo(const msc_decomp *d) {
  const int ranks = d->parts[0] * d->parts[1] * d->parts[2];
  double sum = 0;
  for (int r = 0; r < ranks; r++) {
    msc_subdomain s;
    msc_decomp_subdomain(d, r, &s);
    sum += (double)s.halo_bytes;
  }
  return sum;
}

static int check_grid(const msc_decomp *d, msc_error *err) {
  static const char axis[3] = {'x', 'y', 'z'};
  if (d->parts[0] * d->parts[1] * d->parts[2] == 1) return 0;
  for (int a = 0; a < 3; a++) {
    if (d->parts[a] > d->req.n[a])
      return msc_error_set(err, "/ranks", "%d ranks along %c exceed its %d cells", d->parts[a], axis[a],
                           d->req.n[a]);
    /* a halo region must come from the immediate neighbour (or, unsplit and periodic, from ourselves) */
    if (axis_needs_halo(d, a) && d->req.n[a] / d->parts[a] < d->pad)
      return msc_error_set(err, "/ranks",
                           "%d ranks along %c give subdomains of %d cells, thinner than the %d-layer halo "
                           "(%d cells on that axis)",
                           d->parts[a], axis[a], d->req.n[a] / d->parts[a], d->pad, d->req.n[a]);
  }
  return 0;
}

int msc_decomp_make(const msc_decomp_request *req, msc_decomp *out, msc_error *err) {
  memset(out, 0, sizeof *out);
  out->req = *req;
  msc_decomp_request *r = &out->req;
  if (r->ranks < 1 || r->ranks > MSC_DECOMP_MAX_RANKS)
    return msc_error_set(err, "/ranks", "ranks must be 1 .. %d, got %d", MSC_DECOMP_MAX_RANKS, r->ranks);
  for (int a = 0; a < 3; a++) {
    if (r->n[a] < 1) return msc_error_set(err, "", "lattice axis %d has %d cells", a, r->n[a]);
    if (r->boundary[a] != MSC_BOUNDARY_PERIODIC && r->boundary[a] != MSC_BOUNDARY_WALL)
      return msc_error_set(err, "", "boundary of axis %d is neither periodic nor wall", a);
  }
  if (r->q_hydro != 0 && r->q_hydro != 19 && r->q_hydro != 27)
    return msc_error_set(err, "", "hydrodynamic velocity set D3Q%d is not one of D3Q19, D3Q27", r->q_hydro);
  if (r->q_phase != 0 && r->q_phase != 7 && r->q_phase != 15)
    return msc_error_set(err, "", "phase-field velocity set D3Q%d is not one of D3Q7, D3Q15", r->q_phase);
  if (r->halo_dist < 1 || r->halo_dist > 8 || (r->q_phase > 0 && (r->halo_phi < 1 || r->halo_phi > 8)))
    return msc_error_set(err, "", "halo depths must be 1 .. 8 layers (distributions %d, phi %d)",
                         r->halo_dist, r->halo_phi);
  if (r->min_thickness < 1) r->min_thickness = MSC_DECOMP_MIN_THICKNESS;
  out->pad = r->halo_dist;
  if (r->q_phase > 0 && r->halo_phi > out->pad) out->pad = r->halo_phi;
  if (r->window_planes > out->pad) out->pad = r->window_planes; /* a slab must be able to send them */

  if (r->parts[0] || r->parts[1] || r->parts[2]) {
    for (int a = 0; a < 3; a++) out->parts[a] = r->parts[a] > 0 ? r->parts[a] : 1;
    if (out->parts[0] * out->parts[1] * out->parts[2] != r->ranks)
      return msc_error_set(err, "/ranks", "forced grid %d x %d x %d does not make %d ranks", out->parts[0],
                           out->parts[1], out->parts[2], r->ranks);
  } else if (r->ranks == 1) {
    out->parts[0] = out->parts[1] = out->parts[2] = 1;
  } else {
    /* longest axis; ties to the slowest-varying index (z, then y) */
    int longest = 2;
    for (int a = 1; a >= 0; a--)
      if (r->n[a] > r->n[longest]) longest = a;
    int best[3] = {1, 1, 1}, found = 0;
    if (r->n[longest] / r->ranks >= r->min_thickness) {
      best[longest] = r->ranks;
      found = 1;
    }
    /* pencils, then everything, by (thick enough, least halo) and finally (thickest, least halo) */
    for (int pass = 0; pass < 2 && !found; pass++) {
      double best_halo = 0;
      int best_thin = 0;
      for (int a = 2; a >= 0; a--)
        for (int b = a; b >= 0; b--) {
          for (int pa = 1; pa <= r->ranks; pa++) {
            if (r->ranks % pa) continue;
            const int pb = r->ranks / pa;
            if (a == b && pb != 1) continue; /* a slab: b unused */
            if (a != b && (pa == 1 || pb == 1)) continue;
            if (pass == 0 && a == b) continue;
            msc_decomp c = *out;
            c.parts[0] = c.parts[1] = c.parts[2] = 1;
            c.parts[a] = pa;
            if (a != b) c.parts[b] = pb;
            if (check_grid(&c, NULL)) continue;
            const int thin = thinnest(&c);
            if (pass == 0 && thin < r->min_thickness) continue;
            const double halo = total_halo(&c);
            const int better =
                !found || (pass == 0 ? halo < best_halo || (halo == best_halo && thin > best_thin)
                                     : thin > best_thin || (thin == best_thin && halo < best_halo));
            if (better) {
              for (int k = 0; k < 3; k++) best[k] = c.parts[k];
              best_halo = halo;
              best_thin = thin;
              found = 1;
            }
          }
        }
    }
    if (!found)
      return msc_error_set(
          err, "/ranks",
          "no slab or pencil grid of %d ranks fits the %d x %d x %d lattice with a %d-layer halo", r->ranks,
          r->n[0], r->n[1], r->n[2], out->pad);
    for (int k = 0; k < 3; k++) out->parts[k] = best[k];
  }
  if (check_grid(out, err)) return -1;
  int split = 0;
  for (int a = 0; a < 3; a++) split += out->parts[a] > 1;
  if (split > 2)
    return msc_error_set(err, "/ranks",
                         "grid %d x %d x %d splits three axes: only slabs and pencils are built",
                         out->parts[0], out->parts[1], out->parts[2]);
  out->kind = split == 0 ? MSC_DECOMP_SINGLE : split == 1 ? MSC_DECOMP_SLAB : MSC_DECOMP_PENCIL;
  return 0;
}

/* ---- description ---- */

typedef struct out_buf {
  char *p;
  size_t n, used;
} out_buf;

static void outf(out_buf *o, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static void outf(out_buf *o, const char *fmt, ...) {
  if (o->used + 1 >= o->n) return;
  va_list ap;
  va_start(ap, fmt);
  const int k = vsnprintf(o->p + o->used, o->n - o->used, fmt, ap);
  va_end(ap);
  if (k > 0) o->used += (size_t)k < o->n - o->used ? (size_t)k : o->n - o->used - 1;
}

static void human(char *s, size_t n, size_t bytes) {
  if (bytes >= (size_t)1 << 30)
    snprintf(s, n, "%.2f GiB", (double)bytes / (double)((size_t)1 << 30));
  else if (bytes >= (size_t)1 << 20)
    snprintf(s, n, "%.2f MiB", (double)bytes / (double)((size_t)1 << 20));
  else if (bytes >= 1024)
    snprintf(s, n, "%.1f KiB", (double)bytes / 1024.0);
  else
    snprintf(s, n, "%zu B", bytes);
}

static void nbr_text(char *s, size_t n, int nb, int self) {
  if (nb < 0)
    snprintf(s, n, "wall");
  else if (nb == self)
    snprintf(s, n, "self");
  else
    snprintf(s, n, "%d", nb);
}

static void rank_line(out_buf *o, const msc_subdomain *s) {
  static const char axis[3] = {'x', 'y', 'z'};
  char h[32], m[32];
  human(h, sizeof h, s->halo_bytes);
  human(m, sizeof m, s->memory_bytes);
  outf(o, "rank %-4d x [%d,%d) y [%d,%d) z [%d,%d)  %zu cells  nbr", s->rank, s->lo[0], s->hi[0], s->lo[1],
       s->hi[1], s->lo[2], s->hi[2], s->cells);
  for (int a = 0; a < 3; a++) {
    char lo[16], hi[16];
    nbr_text(lo, sizeof lo, s->neighbor[a][0], s->rank);
    nbr_text(hi, sizeof hi, s->neighbor[a][1], s->rank);
    outf(o, " -%c %s +%c %s", axis[a], lo, axis[a], hi);
  }
  outf(o, "  halo %s/step  memory %s\n", h, m);
}

void msc_decomp_describe(const msc_decomp *d, char *buf, size_t n) {
  if (!buf || n == 0) return;
  buf[0] = '\0';
  out_buf o = {buf, n, 0};
  static const char *kinds[3] = {"single (whole domain)", "slab", "pencil"};
  static const char axis[3] = {'x', 'y', 'z'};
  const int ranks = d->parts[0] * d->parts[1] * d->parts[2];
  outf(&o, "decomposition  %s, %d x %d x %d = %d rank%s", kinds[d->kind], d->parts[0], d->parts[1],
       d->parts[2], ranks, ranks == 1 ? "" : "s");
  if (d->kind != MSC_DECOMP_SINGLE) {
    outf(&o, " (split");
    for (int a = 0; a < 3; a++)
      if (d->parts[a] > 1) outf(&o, " %c", axis[a]);
    outf(&o, ")");
  }
  outf(&o, " of %d x %d x %d cells\n", d->req.n[0], d->req.n[1], d->req.n[2]);
  const int face[3] = {1, 0, 0}, edge[3] = {1, 1, 0};
  outf(&o, "halo           distributions %d layer%s", d->req.halo_dist, d->req.halo_dist == 1 ? "" : "s");
  if (d->req.q_hydro)
    outf(&o, " (D3Q%d: %d per face, %d per edge", d->req.q_hydro, msc_decomp_crossing(d->req.q_hydro, face),
         msc_decomp_crossing(d->req.q_hydro, edge));
  if (d->req.q_phase)
    outf(&o, "; D3Q%d: %d per face, %d per edge", d->req.q_phase, msc_decomp_crossing(d->req.q_phase, face),
         msc_decomp_crossing(d->req.q_phase, edge));
  if (d->req.q_hydro) outf(&o, ")");
  if (d->req.q_phase) outf(&o, ", phi %d layers", d->req.halo_phi);
  outf(&o, "; %d ghost layer%s stored\n", d->pad, d->pad == 1 ? "" : "s");
  if (d->req.window_planes > 0) {
    char rb[32];
    human(rb, sizeof rb, d->req.replicated_bytes);
    outf(&o,
         "storage        the CPU backend over ranks: %d planes beyond each face with a neighbour, none along "
         "the other axes; %s of whole-lattice fields on every rank\n",
         d->req.window_planes, rb);
  }
  size_t cmin = (size_t)-1, cmax = 0, hmax = 0, mmax = 0, ctot = 0;
  for (int r = 0; r < ranks; r++) {
    msc_subdomain s;
    msc_decomp_subdomain(d, r, &s);
    if (s.cells < cmin) cmin = s.cells;
    if (s.cells > cmax) cmax = s.cells;
    if (s.halo_bytes > hmax) hmax = s.halo_bytes;
    if (s.memory_bytes > mmax) mmax = s.memory_bytes;
    ctot += s.cells;
  }
  char h[32], m[32];
  human(h, sizeof h, hmax);
  human(m, sizeof m, mmax);
  outf(&o, "per rank       cells %zu .. %zu (imbalance %.3f), halo up to %s/step, memory up to %s\n", cmin,
       cmax, (double)cmax * ranks / (double)ctot, h, m);
  const int shown = ranks <= 16 ? ranks : 16;
  for (int r = 0; r < shown; r++) {
    msc_subdomain s;
    msc_decomp_subdomain(d, r, &s);
    rank_line(&o, &s);
  }
  if (shown < ranks) {
    outf(&o, "... %d more rank%s\n", ranks - shown - 1, ranks - shown - 1 == 1 ? "" : "s");
    msc_subdomain s;
    msc_decomp_subdomain(d, ranks - 1, &s);
    rank_line(&o, &s);
  }
}
