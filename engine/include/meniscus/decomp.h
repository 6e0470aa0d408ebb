/* Domain decomposition of the lattice over MPI ranks (docs/scale-out.md). Pure arithmetic, no MPI: the
 * planner chooses slabs or 2-D pencils, and tells each rank its box, its neighbours, the halo bytes it
 * receives per step and its memory, so `meniscus validate` can report them before anything runs.
 *
 * Ranks form a Cartesian grid parts[0] x parts[1] x parts[2]; rank = cx + px (cy + py cz). An axis of n cells
 * split into p parts gives the first n mod p parts one cell more: part i starts at i (n / p) + min(i, n mod
 * p). Every subdomain is stored padded by `pad` ghost layers on all six sides (msc_padded below). */
#ifndef MENISCUS_DECOMP_H
#define MENISCUS_DECOMP_H

#include <stddef.h>
#include <stdint.h>

#include "meniscus/error.h"
#include "meniscus/plan.h"
#include "meniscus/scene.h"
#include "meniscus/units.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Layers each field needs from its neighbours per step (docs/scale-out.md section 2):
 * distributions: pull streaming reads x - e_a with |e_a|_inf = 1;
 * phi: 1 layer for the gradient and Laplacian stencils, plus 1 because the wetting ghosts of solid cells in
 * that layer are computed on every rank that holds them, from a probe (depth + 1/4 cells along the wall
 * normal, trilinear) that reaches one layer further. */
#define MSC_DECOMP_HALO_DIST 1
#define MSC_DECOMP_HALO_PHI 2
/* The CPU backend over ranks (engine/mpi/backend_mpi.c, z slabs) stores this many planes beyond each slab
 * face that has a neighbour (the record's force sums read 2, phi comes as deep as the wetting ghosts need, 3
 * at most for spheres of 1.5 cells and more), and no padding along x and y. */
#define MSC_DECOMP_WINDOW_PLANES 4
/* slabs thinner than this (cells) switch to pencils */
#define MSC_DECOMP_MIN_THICKNESS 8
#define MSC_DECOMP_MAX_RANKS 4096

typedef enum msc_decomp_kind {
  MSC_DECOMP_SINGLE = 0, /* one rank: the whole domain */
  MSC_DECOMP_SLAB = 1,   /* one axis split */
  MSC_DECOMP_PENCIL = 2  /* two axes split */
} msc_decomp_kind;

typedef struct msc_decomp_request {
  int n[3];                 /* lattice cells per axis */
  msc_boundary boundary[3]; /* periodic or wall, per axis */
  int ranks;                /* >= 1 */
  int q_hydro;              /* hydrodynamic velocity set: 19 or 27 (0: no lattice distributions) */
  int q_phase;              /* phase-field velocity set: 7 or 15 (0: one fluid, no h and no phi) */
  int halo_dist;            /* layers of distributions exchanged per step */
  int halo_phi;             /* layers of phi exchanged per step (ignored when q_phase = 0) */
  size_t bytes_per_cell;    /* msc_plan.bytes_per_cell: every lattice buffer of the backend */
  int min_thickness;        /* slabs thinner than this switch to pencils */
  int parts[3];             /* forced ranks per axis (product = ranks); all 0: the planner chooses */
  /* storage: 0 = the design's subdomain padded by `pad` layers on all six sides; > 0 = the CPU backend over
   * ranks: this many planes beyond each face of a split axis that has a neighbour, none elsewhere, and its
   * staging buffers (msc_decomp_request_cpu_ranks) */
  int window_planes;
  size_t replicated_bytes; /* bytes every rank holds whatever its box (the protocol's whole-lattice fields) */
} msc_decomp_request;

typedef struct msc_decomp {
  msc_decomp_request req; /* as given, defaults resolved */
  msc_decomp_kind kind;
  int parts[3]; /* ranks per axis */
  int pad;      /* ghost layers stored around each subdomain: max of the halo depths in use */
} msc_decomp;

typedef struct msc_subdomain {
  int rank;
  int coord[3];        /* position in the rank grid */
  int lo[3], hi[3];    /* owned cells [lo, hi), global indices */
  int size[3];         /* hi - lo */
  size_t cells;        /* owned cells */
  size_t padded_cells; /* (size + 2 pad) per axis, multiplied */
  /* face neighbours [axis][low, high]: a rank, -1 beyond a wall (no exchange), or this rank itself (periodic
   * axis not split: the halo is a local copy) */
  int neighbor[3][2];
  int n_peers;            /* distinct other ranks this rank exchanges with (faces, edges, corners) */
  size_t halo_bytes_dist; /* bytes received from other ranks per step: the populations that cross */
  size_t halo_bytes_phi;  /* bytes of phi received from other ranks per step */
  size_t halo_bytes;      /* sum of the two (what is sent is the same by symmetry) */
  size_t memory_bytes;    /* stored cells * bytes_per_cell + staging buffers + replicated_bytes */
} msc_subdomain;

/* Defaults: one rank, periodic, D3Q19 + D3Q7, halo depths above, min_thickness 8, nothing forced. */
void msc_decomp_request_init(msc_decomp_request *req);
/* Request for a scene's lattice and plan (velocity sets, bytes per cell, which fields exist; phi 1 layer deep
 * without solids, whose wetting ghosts need the second). */
void msc_decomp_request_from_plan(const msc_lattice_params *lat, const msc_plan *plan, int ranks,
                                  msc_decomp_request *req);
/* The request of what `meniscus-mpi` runs (the CPU backend over ranks): z slabs, the window storage
 * (MSC_DECOMP_WINDOW_PLANES), and the whole-lattice fields the protocol holds on every rank (pressure, solid
 * map, owner, solid distance, phi and the velocity when it is a snapshot field). */
void msc_decomp_request_cpu_ranks(const msc_plan *plan, msc_decomp_request *req);

/* Chooses the decomposition (or checks the forced one). Rule: one rank is the whole domain; else slabs
 * across the longest axis (ties: z, then y, then x, whose planes are contiguous in memory) when they are
 * at least min_thickness cells thick; else the 2-D pencil grid of least halo traffic among those at least
 * min_thickness thick; else the slab or pencil grid with the thickest subdomains. Fails (with the numbers)
 * when a split axis would give a subdomain thinner than the halo. */
int msc_decomp_make(const msc_decomp_request *req, msc_decomp *out, msc_error *err);

/* Rank r's box, neighbours, halo and memory; returns -1 when r is out of range. */
int msc_decomp_subdomain(const msc_decomp *d, int rank, msc_subdomain *out);
/* Rank at grid position coord (each within [0, parts)), or -1. */
int msc_decomp_rank_of(const msc_decomp *d, const int coord[3]);
/* The rank holding global cell (x, y, z), wrapped on periodic axes; -1 outside a wall axis. Grains are owned
 * by the rank holding the cell of their centre. */
int msc_decomp_owner(const msc_decomp *d, const int cell[3]);
/* Neighbour of `rank` in direction dir (components -1, 0, 1, not all 0): a rank, possibly `rank` itself on a
 * periodic axis that is not split, or -1 when the step crosses a wall. */
int msc_decomp_neighbor(const msc_decomp *d, int rank, const int dir[3]);

/* The plan in words: kind, grid, halo depths, one line per rank (the first 16, then the extremes). Always
 * terminated. */
void msc_decomp_describe(const msc_decomp *d, char *buf, size_t n);

/* ---- directions and halo masks (shared with engine/mpi) ---- */

/* Index of a direction (components -1, 0, 1): (dx + 1) + 3 (dy + 1) + 9 (dz + 1); 13 is (0, 0, 0). */
static inline int msc_dir_index(const int dir[3]) {
  return (dir[0] + 1) + 3 * (dir[1] + 1) + 9 * (dir[2] + 1);
}
static inline void msc_dir_of_index(int index, int dir[3]) {
  dir[0] = index % 3 - 1;
  dir[1] = (index / 3) % 3 - 1;
  dir[2] = index / 9 - 1;
}
/* A field's halo mask: bit msc_dir_index(dir) set when the field is sent to the neighbour in direction dir.
 */
#define MSC_HALO_ALL_DIRS (((uint32_t)1 << 27) - 1u - ((uint32_t)1 << 13))
/* The mask of a population with lattice velocity e under pull streaming: the neighbour in direction dir pulls
 * it from us iff e matches dir on every axis where dir is non-zero (so a rest population is never sent,
 * e = (1, 0, 0) goes to the +x face only, e = (1, 1, 0) to the +x and +y faces and the (+x, +y) edge). */
uint32_t msc_halo_mask_of_velocity(const int e[3]);
/* Populations of the velocity set D3Q<q> (7, 15, 19, 27) that cross toward dir; 0 for an unknown q. */
int msc_decomp_crossing(int q, const int dir[3]);

/* ---- padded subdomain storage ---- */

typedef struct msc_padded {
  int size[3];      /* owned cells per axis */
  int pad;          /* ghost layers on every side */
  size_t sx, sy, n; /* strides of y and z, total cells */
} msc_padded;

void msc_padded_init(msc_padded *p, const int size[3], int pad);
/* Local coordinates: owned cells 0 .. size-1, ghosts -pad .. -1 and size .. size+pad-1. */
static inline size_t msc_padded_idx(const msc_padded *p, int x, int y, int z) {
  return (size_t)(x + p->pad) + p->sx * (size_t)(y + p->pad) + p->sy * (size_t)(z + p->pad);
}

#ifdef __cplusplus
}
#endif
#endif
