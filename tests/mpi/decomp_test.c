/* Decomposition planning (engine/decomp, no MPI): exact boxes, neighbours, halo bytes and memory for a few
 * cases worked out by hand (uneven splits, periodic vs wall neighbours, one rank = whole domain, pencils). */
#include <string.h>
#include <time.h>

#include "check.h"
#include "meniscus/decomp.h"

static msc_decomp_request req_of(int nx, int ny, int nz, int ranks) {
  msc_decomp_request r;
  msc_decomp_request_init(&r);
  r.n[0] = nx, r.n[1] = ny, r.n[2] = nz;
  r.ranks = ranks;
  r.bytes_per_cell = 100;
  return r;
}

#define CHECK_BOX(s, x0, x1, y0, y1, z0, z1)                                                                 \
  CHECK((s).lo[0] == (x0) && (s).hi[0] == (x1) && (s).lo[1] == (y0) && (s).hi[1] == (y1) &&                  \
            (s).lo[2] == (z0) && (s).hi[2] == (z1),                                                          \
        "rank %d box x [%d,%d) y [%d,%d) z [%d,%d), expected x [%d,%d) y [%d,%d) z [%d,%d)", (s).rank,       \
        (s).lo[0], (s).hi[0], (s).lo[1], (s).hi[1], (s).lo[2], (s).hi[2], x0, x1, y0, y1, z0, z1)

static void one_rank(void) {
  msc_decomp_request r = req_of(64, 32, 16, 1);
  r.boundary[1] = MSC_BOUNDARY_WALL;
  msc_decomp d;
  msc_error err;
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "one rank: %s", err.message);
  CHECK(d.kind == MSC_DECOMP_SINGLE && d.parts[0] == 1 && d.parts[1] == 1 && d.parts[2] == 1,
        "one rank grid");
  CHECK(d.pad == 2, "pad %d", d.pad);
  msc_subdomain s;
  CHECK(msc_decomp_subdomain(&d, 0, &s) == 0, "subdomain 0");
  CHECK_BOX(s, 0, 64, 0, 32, 0, 16);
  CHECK(s.cells == 64 * 32 * 16, "cells %zu", s.cells);
  CHECK(s.neighbor[0][0] == 0 && s.neighbor[0][1] == 0, "periodic x: self");
  CHECK(s.neighbor[1][0] == -1 && s.neighbor[1][1] == -1, "wall y: none");
  CHECK(s.neighbor[2][0] == 0 && s.neighbor[2][1] == 0, "periodic z: self");
  CHECK(s.n_peers == 0 && s.halo_bytes == 0, "no traffic (%d peers, %zu B)", s.n_peers, s.halo_bytes);
  CHECK(s.padded_cells == (size_t)68 * 36 * 20, "padded %zu", s.padded_cells);
  CHECK(s.memory_bytes == (size_t)68 * 36 * 20 * 100, "memory %zu", s.memory_bytes);
  CHECK(msc_decomp_subdomain(&d, 1, &s) == -1, "rank 1 does not exist");
}

static void uneven_slabs(void) {
  /* 34 cells over 4 ranks: 9, 9, 8, 8 (34 / 4 = 8 >= 8: slabs on the longest axis z) */
  msc_decomp_request r = req_of(10, 10, 34, 4);
  msc_decomp d;
  msc_error err;
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "slab: %s", err.message);
  CHECK(d.kind == MSC_DECOMP_SLAB && d.parts[0] == 1 && d.parts[1] == 1 && d.parts[2] == 4,
        "slab grid %d %d %d", d.parts[0], d.parts[1], d.parts[2]);
  const int z[5] = {0, 9, 18, 26, 34};
  for (int k = 0; k < 4; k++) {
    msc_subdomain s;
    msc_decomp_subdomain(&d, k, &s);
    CHECK_BOX(s, 0, 10, 0, 10, z[k], z[k + 1]);
    CHECK(s.neighbor[2][0] == (k + 3) % 4 && s.neighbor[2][1] == (k + 1) % 4,
          "periodic z neighbours of %d: %d %d", k, s.neighbor[2][0], s.neighbor[2][1]);
    CHECK(s.neighbor[0][0] == k && s.neighbor[1][1] == k, "unsplit periodic x, y: self");
  }
  /* rank 1 (10 x 10 x 9), D3Q19 + D3Q7, distributions 1 layer, phi 2:
   * per side: face 100 cells x (5 + 1) + 4 edges x 10 cells x 1 = 640 doubles of populations;
   * phi: face 10x10x2 = 200, 4 edges 2x10x2 = 160, 4 corners 2x2x2 = 32: 392 doubles. Two sides. */
  msc_subdomain s;
  msc_decomp_subdomain(&d, 1, &s);
  CHECK(s.halo_bytes_dist == 2 * 640 * 8, "halo dist %zu", s.halo_bytes_dist);
  CHECK(s.halo_bytes_phi == 2 * 392 * 8, "halo phi %zu", s.halo_bytes_phi);
  CHECK(s.n_peers == 2, "peers %d", s.n_peers);
  CHECK(s.memory_bytes == (size_t)14 * 14 * 13 * 100 + 2 * (2 * 640 + 2 * 392) * 8, "memory %zu",
        s.memory_bytes);
  int cell[3] = {3, 3, 8};
  CHECK(msc_decomp_owner(&d, cell) == 0, "z 8 on rank 0");
  cell[2] = 9;
  CHECK(msc_decomp_owner(&d, cell) == 1, "z 9 on rank 1");
  cell[2] = 26;
  CHECK(msc_decomp_owner(&d, cell) == 3, "z 26 on rank 3");
  cell[2] = -1;
  CHECK(msc_decomp_owner(&d, cell) == 3, "z -1 wraps to rank 3");
  cell[2] = 34;
  CHECK(msc_decomp_owner(&d, cell) == 0, "z 34 wraps to rank 0");

  /* the same with walls on z: no neighbour beyond them, half the traffic at the ends */
  r.boundary[2] = MSC_BOUNDARY_WALL;
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "slab walls: %s", err.message);
  msc_decomp_subdomain(&d, 0, &s);
  CHECK(s.neighbor[2][0] == -1 && s.neighbor[2][1] == 1, "rank 0 z: wall, 1 (%d %d)", s.neighbor[2][0],
        s.neighbor[2][1]);
  CHECK(s.halo_bytes == (640 + 392) * 8 && s.n_peers == 1, "rank 0 one side: %zu B", s.halo_bytes);
  msc_decomp_subdomain(&d, 3, &s);
  CHECK(s.neighbor[2][0] == 2 && s.neighbor[2][1] == -1, "rank 3 z: 2, wall");
  const int up[3] = {0, 0, 1}, diag[3] = {1, 0, -1};
  CHECK(msc_decomp_neighbor(&d, 3, up) == -1, "beyond the top wall");
  CHECK(msc_decomp_neighbor(&d, 3, diag) == 2, "x wraps, z goes down: rank 2");
  cell[2] = -1;
  CHECK(msc_decomp_owner(&d, cell) == -1, "outside a wall");

  /* two ranks, periodic: both neighbours are the same rank, two regions, one peer */
  r = req_of(4, 4, 16, 2);
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "2 slabs: %s", err.message);
  msc_decomp_subdomain(&d, 0, &s);
  CHECK(s.neighbor[2][0] == 1 && s.neighbor[2][1] == 1 && s.n_peers == 1, "2 ranks periodic");
  /* per side: face 16 x 6 + 4 edges x 4 x 1 = 112; phi 32 + 4 x 16 + 4 x 8 = 128 */
  CHECK(s.halo_bytes == 2 * (112 + 128) * 8, "2 ranks halo %zu", s.halo_bytes);
}

static void pencils(void) {
  /* 24 / 6 = 4 < 8: pencils. Thick enough: 1 x 2 x 3 (10 x 8) and 2 x 1 x 3 (8 x 8); the y cut is smaller */
  msc_decomp_request r = req_of(16, 20, 24, 6);
  msc_decomp d;
  msc_error err;
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "pencil: %s", err.message);
  CHECK(d.kind == MSC_DECOMP_PENCIL && d.parts[0] == 1 && d.parts[1] == 2 && d.parts[2] == 3,
        "pencil grid %d %d %d", d.parts[0], d.parts[1], d.parts[2]);
  msc_subdomain s;
  msc_decomp_subdomain(&d, 3, &s);
  CHECK(s.coord[0] == 0 && s.coord[1] == 1 && s.coord[2] == 1, "rank 3 coord");
  CHECK_BOX(s, 0, 16, 10, 20, 8, 16);
  CHECK(s.neighbor[1][0] == 2 && s.neighbor[1][1] == 2, "y neighbours of 3: %d %d", s.neighbor[1][0],
        s.neighbor[1][1]);
  CHECK(s.neighbor[2][0] == 1 && s.neighbor[2][1] == 5, "z neighbours of 3: %d %d", s.neighbor[2][0],
        s.neighbor[2][1]);
  CHECK(s.n_peers == 5, "rank 3 peers %d (2, 1, 5 and the edges 0, 4)", s.n_peers);
  const int e1[3] = {0, 1, -1}, e2[3] = {0, -1, 1};
  CHECK(msc_decomp_neighbor(&d, 3, e1) == 0 && msc_decomp_neighbor(&d, 3, e2) == 4, "edge neighbours");
  msc_decomp_subdomain(&d, 5, &s);
  CHECK_BOX(s, 0, 16, 10, 20, 16, 24);

  /* a cube too small for slabs of 2 layers: 2 x 2 pencils of 2 cells (thickest), z then y */
  r = req_of(4, 4, 4, 4);
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "small cube: %s", err.message);
  CHECK(d.parts[0] == 1 && d.parts[1] == 2 && d.parts[2] == 2, "small cube grid %d %d %d", d.parts[0],
        d.parts[1], d.parts[2]);
  /* nothing fits */
  r = req_of(2, 2, 2, 4);
  err.message[0] = '\0';
  CHECK(msc_decomp_make(&r, &d, &err) != 0 && strstr(err.message, "halo"), "2^3 on 4 ranks refused: %s",
        err.message);
  /* forced grids */
  r = req_of(9, 7, 10, 4);
  r.parts[0] = 4;
  CHECK(msc_decomp_make(&r, &d, &err) == 0 && d.kind == MSC_DECOMP_SLAB, "forced x slab: %s", err.message);
  msc_decomp_subdomain(&d, 0, &s);
  CHECK_BOX(s, 0, 3, 0, 7, 0, 10);
  msc_decomp_subdomain(&d, 3, &s);
  CHECK_BOX(s, 7, 9, 0, 7, 0, 10);
  r.parts[0] = 3;
  CHECK(msc_decomp_make(&r, &d, &err) != 0, "3 x 1 x 1 is not 4 ranks");
  r.parts[0] = 2, r.parts[1] = 2, r.parts[2] = 1;
  CHECK(msc_decomp_make(&r, &d, &err) == 0 && d.kind == MSC_DECOMP_PENCIL, "forced pencil");
  r.ranks = 8;
  r.parts[0] = 2, r.parts[1] = 2, r.parts[2] = 2;
  CHECK(msc_decomp_make(&r, &d, &err) != 0, "blocks are not built yet");
  r = req_of(10, 10, 10, 0);
  CHECK(msc_decomp_make(&r, &d, &err) != 0, "0 ranks refused");
}

static void masks(void) {
  const int e100[3] = {1, 0, 0}, e110[3] = {1, 1, 0}, e000[3] = {0, 0, 0};
  const int fx[3] = {1, 0, 0}, fy[3] = {0, 1, 0}, exy[3] = {1, 1, 0}, fmx[3] = {-1, 0, 0};
  const uint32_t m100 = msc_halo_mask_of_velocity(e100), m110 = msc_halo_mask_of_velocity(e110);
  CHECK(m100 == (uint32_t)1 << msc_dir_index(fx), "e (1,0,0) goes to +x only: %x", m100);
  CHECK(m110 == ((uint32_t)1 << msc_dir_index(fx) | (uint32_t)1 << msc_dir_index(fy) |
                 (uint32_t)1 << msc_dir_index(exy)),
        "e (1,1,0) goes to +x, +y and the edge: %x", m110);
  CHECK(msc_halo_mask_of_velocity(e000) == 0, "rest population never sent");
  const int corner[3] = {1, 1, 1};
  CHECK(msc_decomp_crossing(19, fx) == 5 && msc_decomp_crossing(19, exy) == 1 &&
            msc_decomp_crossing(19, corner) == 0,
        "D3Q19 crossings");
  CHECK(msc_decomp_crossing(27, fmx) == 9 && msc_decomp_crossing(27, exy) == 3 &&
            msc_decomp_crossing(27, corner) == 1,
        "D3Q27 crossings");
  CHECK(msc_decomp_crossing(7, fx) == 1 && msc_decomp_crossing(7, exy) == 0, "D3Q7 crossings");
  CHECK(msc_decomp_crossing(15, fx) == 5 && msc_decomp_crossing(15, exy) == 2 &&
            msc_decomp_crossing(15, corner) == 1,
        "D3Q15 crossings");
  CHECK(msc_decomp_crossing(9, fx) == 0, "unknown set");
  /* the closed form against brute force over the masks, every set and direction */
  const int qs[4] = {7, 15, 19, 27};
  for (int qi = 0; qi < 4; qi++)
    for (int di = 0; di < 27; di++) {
      int dv[3], brute = 0;
      msc_dir_of_index(di, dv);
      for (int ei = 0; ei < 27; ei++) {
        int e[3];
        msc_dir_of_index(ei, e);
        const int m = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
        const int in = qs[qi] == 7 ? m <= 1 : qs[qi] == 15 ? (m <= 1 || m == 3) : qs[qi] == 19 ? m <= 2 : 1;
        if (in && di != 13 && (msc_halo_mask_of_velocity(e) >> di & 1u)) brute++;
      }
      CHECK(msc_decomp_crossing(qs[qi], dv) == brute, "D3Q%d toward %d: %d, brute force %d", qs[qi], di,
            msc_decomp_crossing(qs[qi], dv), brute);
    }
  int dir[3];
  msc_dir_of_index(msc_dir_index(exy), dir);
  CHECK(dir[0] == 1 && dir[1] == 1 && dir[2] == 0, "direction index round trip");
}

static void from_plan_and_describe(void) {
  msc_lattice_params lat;
  memset(&lat, 0, sizeof lat);
  lat.n[0] = 32, lat.n[1] = 32, lat.n[2] = 64;
  lat.boundary[0] = MSC_BOUNDARY_PERIODIC, lat.boundary[1] = MSC_BOUNDARY_WALL,
  lat.boundary[2] = MSC_BOUNDARY_PERIODIC;
  msc_plan plan;
  memset(&plan, 0, sizeof plan);
  plan.lattice = true;
  plan.q_hydro = 19;
  plan.phase_field = false; /* one fluid: no h, no phi */
  plan.bytes_per_cell = 2 * 19 * 8;
  msc_decomp_request r;
  msc_decomp_request_from_plan(&lat, &plan, 4, &r);
  CHECK(r.q_phase == 0 && r.q_hydro == 19 && r.bytes_per_cell == 304 && r.n[2] == 64 &&
            r.boundary[1] == MSC_BOUNDARY_WALL,
        "request from plan");
  msc_decomp d;
  msc_error err;
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "from plan: %s", err.message);
  CHECK(d.pad == 1 && d.parts[2] == 4, "single fluid: pad %d (no phi), slabs in z", d.pad);
  msc_subdomain s;
  msc_decomp_subdomain(&d, 1, &s);
  /* 32 x 32 x 16; y walls: the (.,+-1,+-1) edges and corners cross a wall. Per side: face 1024 x 5, 2 x-edges
   * 32 x 1 (y edges blocked), corners 0 */
  CHECK(s.halo_bytes_phi == 0 && s.halo_bytes_dist == 2 * (1024 * 5 + 2 * 32) * 8, "one fluid halo %zu",
        s.halo_bytes_dist);
  char buf[4096];
  msc_decomp_describe(&d, buf, sizeof buf);
  printf("%s", buf);
  CHECK(strstr(buf, "slab") && strstr(buf, "rank 3") && strstr(buf, "-y wall") && strstr(buf, "+z 0"),
        "description");
  char small[10];
  msc_decomp_describe(&d, small, sizeof small);
  CHECK(strlen(small) == 9, "truncated and terminated");
  /* many ranks: the first 16 and the last */
  msc_decomp_request big = req_of(64, 64, 2048, 100);
  CHECK(msc_decomp_make(&big, &d, &err) == 0, "100 slabs: %s", err.message);
  char *lbuf = malloc(1 << 16);
  if (lbuf) {
    msc_decomp_describe(&d, lbuf, 1 << 16);
    CHECK(strstr(lbuf, "rank 15 ") && !strstr(lbuf, "rank 16 ") && strstr(lbuf, "rank 99 ") &&
              strstr(lbuf, "83 more ranks"),
          "long description:\n%s", lbuf);
    printf("%s", lbuf);
    free(lbuf);
  }
  /* the largest plan is quick: 4096 pencils of 512^3 (8 x 8 cells thick) */
  msc_decomp hd;
  msc_decomp_request huge = req_of(512, 512, 512, MSC_DECOMP_MAX_RANKS);
  const clock_t t0 = clock();
  CHECK(msc_decomp_make(&huge, &hd, &err) == 0 && hd.kind == MSC_DECOMP_PENCIL && hd.parts[0] == 1 &&
            hd.parts[1] == 64 && hd.parts[2] == 64,
        "4096 pencils: %s (grid %d %d %d)", err.message, hd.parts[0], hd.parts[1], hd.parts[2]);
  const double secs = (double)(clock() - t0) / CLOCKS_PER_SEC;
  printf("planning 4096 ranks took %.3f s\n", secs);
  CHECK(secs < 5.0, "planning 4096 ranks took %.2f s", secs);
  huge.ranks = MSC_DECOMP_MAX_RANKS + 1;
  CHECK(msc_decomp_make(&huge, &hd, &err) != 0, "too many ranks refused");
}

/* what meniscus-mpi runs (msc_decomp_request_cpu_ranks): z slabs, the window storage of
 * engine/mpi/backend_mpi.c; the halo equals the bytes tests/mpi/backend_test.c measures the backend sending
 * (moving-sphere, 32 x 24) */
static void cpu_ranks_request(void) {
  msc_lattice_params lat;
  memset(&lat, 0, sizeof lat);
  lat.n[0] = 32, lat.n[1] = 24, lat.n[2] = 24;
  for (int a = 0; a < 3; a++) lat.boundary[a] = MSC_BOUNDARY_PERIODIC;
  msc_plan plan;
  memset(&plan, 0, sizeof plan);
  plan.lattice = plan.phase_field = plan.solids = true;
  plan.q_hydro = 19, plan.q_phase = 7;
  plan.bytes_per_cell = 426;
  plan.snapshot_fields = MSC_FIELD_PHI | MSC_FIELD_VELOCITY;
  msc_decomp_request r;
  msc_decomp_request_from_plan(&lat, &plan, 4, &r);
  msc_decomp_request_cpu_ranks(&plan, &r);
  msc_decomp d;
  msc_error err;
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "cpu ranks: %s", err.message);
  CHECK(d.parts[2] == 4 && d.pad == MSC_DECOMP_WINDOW_PLANES && r.halo_phi == 2, "z slabs, pad %d, phi %d",
        d.pad, r.halo_phi);
  msc_subdomain s;
  msc_decomp_subdomain(&d, 1, &s);
  const size_t plane = 32 * 24, window = plane * (6 + 2 * MSC_DECOMP_WINDOW_PLANES);
  CHECK(s.halo_bytes == 2 * plane * 8 * (5 + 1 + 2), "halo %zu B/step", s.halo_bytes);
  const size_t staging = 4 * 8 * (2 * 26 * plane + MSC_DECOMP_WINDOW_PLANES * 34 * 26);
  const size_t replicated = (8 + 8 + 4 + 1 + 8 + 24) * plane * 24;
  CHECK(s.memory_bytes == window * 426 + staging + 24 * window + replicated, "memory %zu", s.memory_bytes);
  /* without solids phi travels 1 plane deep; 7 ranks give slabs of 3 planes, fewer than the window's 4 */
  plan.solids = false;
  msc_decomp_request_from_plan(&lat, &plan, 7, &r);
  msc_decomp_request_cpu_ranks(&plan, &r);
  CHECK(r.halo_phi == 1, "phi depth without solids %d", r.halo_phi);
  CHECK(msc_decomp_make(&r, &d, &err) != 0, "3-plane slabs refused");
  char buf[4096];
  msc_decomp_request_from_plan(&lat, &plan, 2, &r);
  msc_decomp_request_cpu_ranks(&plan, &r);
  CHECK(msc_decomp_make(&r, &d, &err) == 0, "2 ranks: %s", err.message);
  msc_decomp_describe(&d, buf, sizeof buf);
  printf("%s", buf);
  CHECK(strstr(buf, "CPU backend over ranks") != NULL, "storage described");
}

int main(void) {
  cpu_ranks_request();
  one_rank();
  uneven_slabs();
  pencils();
  masks();
  from_plan_and_describe();
  return msc_check_summary();
}
