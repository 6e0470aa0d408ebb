/* The CUDA backend's state (private to engine/cuda). Same layout as the CPU reference
 * (engine/lbm/cpu_state.h): structure of arrays, cell c = x + nx (y + ny z), population a of cell c at buf[a
 * n + c], phi on a grid padded by one halo cell per side, A/B buffers for g and h (pull streaming). Each
 * backend instance owns its device, stream and buffers; nothing here is global. */
#ifndef MSC_CUDA_STATE_CUH
#define MSC_CUDA_STATE_CUH

#include <cuda_runtime.h>
#include <stddef.h>
#include <stdint.h>

#include "meniscus/backend.h"
#include "meniscus/error.h"

enum { MSC_CELL_FLUID = 0, MSC_CELL_FLUID_NEAR_SOLID = 1, MSC_CELL_SOLID = 2 };

/* The solid cells next to fluid whose phi is a wetting ghost (docs/model.md section 6), as in engine/lbm, as
 * a structure of arrays (ghost i: pad[i], nc[i] corners, corner m at corner[m * cap + i] with weight[m * cap
 * + i], shift[i]): the fill kernel's loads are coalesced across a warp. */
typedef struct msc_cu_ghosts {
  int64_t *pad;
  int64_t *corner;
  double *weight;
  double *shift;
  uint8_t *nc;
  size_t cap;
} msc_cu_ghosts;

/* Constants of the kernels, gathered once from the lattice parameters (mirror of engine/lbm/kernel_params.h).
 */
typedef struct msc_cu_kparams {
  double rho_g, drho;
  double beta, kappa;
  double nu_g, nu_l;
  double mu_g, mu_l;         /* dynamic viscosities rho nu: the interpolated quantity */
  double inv_mu_g, inv_mu_l; /* for harmonic interpolation */
  int harmonic;
  int link_force; /* density weighting by the link force instead of F_p + F_mu (docs/model.md 3.1) */
  double omega_phase, tau_phase_m_half, four_over_w;
  double grav[3];
  double fext[3];
  double rho_ref;
} msc_cu_kparams;

/* What a kernel sees: passed by value, so the kernels hold no global mutable state. */
/* How the populations are stored between steps (docs/cuda.md, "In-place streaming"):
 * CANON  the CPU's layout (post-collision f*_a(x) at slot a of x) in g[cur], h[cur]; the A/B path always;
 * EVEN   in place, "at home, swapped": f*_a(x) at slot opp(a) of x (a step from here reads its neighbours);
 * ODD    in place, "streamed": the population arriving at x along a (bounce-back included, the moving-wall
 *        term not) at slot a of x (a step from here reads its own cell).
 * A step from EVEN leaves ODD and one from ODD leaves EVEN; each thread writes exactly the slots it read. */
enum { MSC_CU_LAYOUT_CANON = 0, MSC_CU_LAYOUT_EVEN = 1, MSC_CU_LAYOUT_ODD = 2 };

typedef struct msc_cu_view {
  int nx, ny, nz;
  int periodic[3];
  size_t n;
  size_t spx, spy; /* padded strides: pad(x,y,z) = (x+1) + spx (y+1) + spy (z+1) */
  const double *gs, *hs;
  double *gd, *hd;
  double *phi;
  const uint8_t *kind;
  const uint32_t
      *mask; /* with solids: bit i (D3Q27 index) set when the cell x - e_i is solid or beyond a wall */
  const int32_t *owner;
  const msc_solid_sphere *spheres;
  int ns;
  const msc_solid_plane *planes;
  int np;
  int moving; /* some body has a non-zero velocity: the bounce-back carries the moving-wall term */
  int mrt;
  int layout;        /* how g and h are stored (MSC_CU_LAYOUT_*, inplace.cu): what a pull reads */
  int mask_interior; /* in-place sweep with solids: warps inside every face use CU_PULL_MASK_IN (inplace.cu)
                      */
  msc_cu_kparams k;
} msc_cu_view;

struct msc_backend {
  msc_lattice_params lat;
  msc_plan plan;
  int device;
  cudaStream_t stream;
  int nx, ny, nz;
  size_t n;
  int q, qp;
  bool two_phase;
  double *g[2], *h[2]; /* in place: g[1], h[1] are NULL */
  int cur;
  bool inplace;  /* one copy of each population set (AA pattern, inplace.cu); false: A/B buffers */
  int layout;    /* MSC_CU_LAYOUT_* of the populations now */
  void *scratch; /* in place only: device scratch of scratch_bytes for set_solids / fetch_field / init */
  size_t scratch_bytes;
  double *phi;
  size_t spx, spy, npad;
  bool phi_fresh;
  uint8_t *kind;
  uint32_t *mask; /* solid / wall links per cell (cell.cuh cu_pull), only with solids */
  int32_t *owner;
  bool moving;               /* a body moves: the moving-wall term is evaluated */
  int block_y;               /* rows per block of the per-cell kernels (1 or 4, msc_cuda_set_block_rows) */
  bool sweep_mask_interior;  /* with solids: interior boundary warps index by offsets (inplace.cu;
                                on by default, MSC_CU_SWEEP_MASK_IN=0 off) */
  msc_solid_sphere *spheres; /* device copies */
  int n_spheres, cap_spheres;
  msc_solid_plane *planes;
  int n_planes, cap_planes;
  double *sphere_cos, *plane_cos; /* cos(theta) per body, computed on the host with the CPU's libm */
  double face_cos[3][2];
  void *ghost_buf; /* one allocation holding the arrays of ghosts */
  msc_cu_ghosts ghosts;
  size_t n_ghosts;
  int32_t *link_cell; /* boundary links into spheres, grouped by sphere: link_start[s] .. link_start[s+1] */
  int8_t *link_a;
  int64_t *link_start;
  size_t n_links;
  double *sphere_out; /* 12 per sphere: force, pressure part, viscous part, torque */
  double *partial;    /* per-block partial reductions */
  unsigned long long *counter;
  double rho_ref;
  long step;
};

typedef struct msc_backend msc_cu;

/* ---- error handling: every CUDA call is checked, errors go to msc_error, never exit or print ---- */
int msc_cu_fail(msc_error *err, cudaError_t e, const char *what, const char *file, int line);
#define MSC_CU(call)                                                                                         \
  do {                                                                                                       \
    cudaError_t msc_e_ = (call);                                                                             \
    if (msc_e_ != cudaSuccess) return msc_cu_fail(err, msc_e_, #call, __FILE__, __LINE__);                   \
  } while (0)
/* after a launch: configuration errors now, execution errors at the next synchronisation */
#define MSC_CU_LAUNCHED(name) MSC_CU(cudaPeekAtLastError())

/* ---- shared helpers (backend_cuda.cu) ---- */
msc_cu_view msc_cu_make_view(const msc_cu *b);
/* scratch of at least `need` bytes: the idle population buffer g[1 - cur] with A/B streaming (never read
 * before the next sweep overwrites it), in place a device buffer grown on demand (b->scratch) */
int msc_cu_scratch(msc_cu *b, size_t need, void **p, size_t *bytes, msc_error *err);

/* ---- kernels' hosts ---- */
int msc_cu_phi_update(msc_cu *b, msc_error *err);                                      /* phase.cu */
int msc_cu_gather_phi(msc_cu *b, msc_error *err);                                      /* phase.cu */
int msc_cu_sweep(msc_cu *b, msc_error *err);                                           /* collide_hydro.cu */
int msc_cu_fill_ghosts(msc_cu *b, msc_error *err);                                     /* wetting.cu */
int msc_cu_build_ghosts(msc_cu *b, msc_error *err);                                    /* wetting.cu */
int msc_cu_set_solids(msc_cu *b, const msc_solids *solids, msc_error *err);            /* solids.cu */
int msc_cu_build_mask(msc_cu *b, msc_error *err);                                      /* solids.cu */
int msc_cu_sphere_forces(msc_cu *b, msc_reduction *out, msc_error *err);               /* forces.cu */
int msc_cu_reduce(msc_cu *b, msc_reduction *out, msc_error *err);                      /* reduce.cu */
int msc_cu_fetch_field(msc_cu *b, msc_field_bits which, double *host, msc_error *err); /* fields.cu */
int msc_cu_change_volume(msc_cu *b, double dvolume, double *applied, msc_error *err);  /* volume.cu */
/* in place (inplace.cu): back to the CPU's layout before any operation between steps that reads or writes
 * populations (reductions, forces, fields, solids, volume change, checkpoints); into the AA layout before a
 * step; no-ops with A/B streaming */
int msc_cu_canonical(msc_cu *b, msc_error *err);
int msc_cu_enter_inplace(msc_cu *b, msc_error *err);
int msc_cu_sweep_inplace(msc_cu *b, msc_error *err);
/* sum of phi and count of the fluid cells, reduced on the device (reduce.cu) */
int msc_cu_sum_phi(msc_cu *b, double *sum, double *cells, msc_error *err);
/* a small deterministic block reduction: partial[blk * nv + v] -> out[v] (reduce.cu) */
#define MSC_CU_RED_BLOCKS 1024
#define MSC_CU_RED_THREADS 256

#endif
