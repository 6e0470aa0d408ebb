/* msc_backend: one table of function pointers with two implementations, "cpu" (the reference, OpenMP,
 * engine/lbm) and "cuda" (engine/cuda). Both see the same lattice parameters, plan and solids, and must give
 * the same results. Everything here is in lattice units; engine/protocol converts to SI. */
#ifndef MENISCUS_BACKEND_H
#define MENISCUS_BACKEND_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "meniscus/observe.h"
#include "meniscus/plan.h"
#include "meniscus/units.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Solid bodies seen by the lattice, in lattice units (lengths in cells, measured from the lattice origin, so
 * cell i has its centre at i + 0.5; velocities in cells/step). */
typedef struct msc_solid_sphere {
  double center[3];
  double radius;
  double velocity[3];
  double angular_velocity[3];
  double contact_angle_deg;
} msc_solid_sphere;

typedef struct msc_solid_plane {
  double normal[3]; /* unit, into the fluid region */
  double offset;    /* n.x = offset, x in cells */
  double velocity[3];
  double contact_angle_deg;
} msc_solid_plane;

typedef struct msc_solids {
  const msc_solid_sphere *spheres;
  int n_spheres;
  const msc_solid_plane *planes; /* user walls (the domain faces of "wall" axes are handled by the backend) */
  int n_planes;
  double face_contact_angle_deg[3][2]; /* domain faces of "wall" axes: [axis][low, high] */
} msc_solids;

/* Per-record reductions; arrays are caller-owned and sized 3 * n_spheres (may be NULL when no spheres). */
typedef struct msc_reduction {
  double volume_liquid; /* sum of phi over fluid cells (cells) */
  double volume_fluid;  /* number of fluid (non-solid) cells */
  /* The sample region of S_r and theta_w (docs/observables.md), set by the caller: the box [region_lo[a],
   * region_hi[a]) along each axis a, in cells of the whole lattice (cell i spans [i, i + 1)). A cell counts
   * with the fraction of it inside the box (msc_reduction_region_weight), so the box's volume is exact rather
   * than rounded to whole cells; an empty box (as memset leaves it) counts nothing. volume_fluid_region
   * receives the fluid volume inside it (cells); collective backends sum it over ranks. */
  double region_lo[3], region_hi[3];
  double volume_fluid_region;
  double max_speed;             /* max |u| over fluid cells */
  double kinetic_energy;        /* sum 1/2 rho u^2 */
  double kinetic_energy_liquid; /* sum 1/2 rho u^2 phi, phi clamped to [0, 1]: the liquid's share */
  double phi_min, phi_max;
  bool finite;            /* false if any NaN/Inf was met */
  double *force;          /* total fluid force on each sphere */
  double *force_pressure; /* pressure (suction) part: sum -p n dA */
  double *force_viscous;  /* viscous part */
  double *torque;         /* about the sphere centre */
  /* The force and torque for the two-way coupling (dem engineer): the momentum the fluid actually hands to
   * each sphere, i.e. the momentum exchange at the fluid node without the extrapolation to the wall point
   * (which the reported force uses for accuracy but which is not what the fluid loses, so a free grain
   * driven by it gains momentum from nothing), plus the capillary part as in `force`. May be NULL; a backend
   * that does not fill it leaves it untouched. */
  double *force_coupling;
  double *torque_coupling;
  /* Set by a caller that reads only the per-sphere arrays (the coupled step's DEM forces): a backend may then
   * skip the lattice-wide sums above, which stay as the caller initialised them, and, when force_coupling is
   * given, fill only force_coupling and torque_coupling. Every rank of a run sets the same value (collective
   * backends skip their sums' messages together). */
  bool forces_only;
} msc_reduction;

/* The share of cell i, [i, i + 1), inside [lo, hi) along one axis: 1 inside, 0 outside, the overlap at a
 * face. Written out in engine/cuda/reduce.cu (device code) as well: keep the two the same. */
static inline double msc_region_axis_weight(double lo, double hi, int i) {
  const double w = (hi < i + 1.0 ? hi : i + 1.0) - (lo > i ? lo : (double)i);
  return w > 0.0 ? w : 0.0;
}
/* The share of cell (x, y, z) of the whole lattice inside the reduction's region. */
static inline double msc_reduction_region_weight(const msc_reduction *r, int x, int y, int z) {
  return msc_region_axis_weight(r->region_lo[0], r->region_hi[0], x) *
         msc_region_axis_weight(r->region_lo[1], r->region_hi[1], y) *
         msc_region_axis_weight(r->region_lo[2], r->region_hi[2], z);
}

typedef struct msc_backend msc_backend; /* opaque, owned by the implementation */
struct msc_dem;                         /* meniscus/dem.h (attach_dem) */

/* The pressure sums of one phase's clusters from which the suction is evaluated on the host
 * (engine/observe/fluid_observables.h, msc_fluid_cluster_sums): for cluster l and tier t = 0 (bulk phi and
 * clear of solids), 1 (bulk phi), 2 (every cell of the cluster), pressure[MSC_PRESSURE_TIERS * l + t] is the
 * sum of the lattice pressure over the tier's cells and cells[...] their number. Arrays malloc'ed, count
 * entries of MSC_PRESSURE_TIERS; free with msc_cluster_sums_free. */
#define MSC_PRESSURE_TIERS 3
typedef struct msc_cluster_sums {
  int count; /* clusters */
  double *pressure;
  long *cells;
} msc_cluster_sums;
void msc_cluster_sums_free(msc_cluster_sums *s);

/* Passes of change_volume: the shift's first estimate is linear in it, each pass corrects what the profile's
 * curvature left (docs/model.md section 8). */
#define MSC_VOLUME_PASSES 8
/* The most one change_volume call moves the interface, in cells along its normal: a larger increment is
 * applied in pieces with relaxation between them (engine/protocol/stages.c; docs/stability.md item 21). */
#define MSC_VOLUME_SHIFT_MAX 1.0

/* The shift of the next pass of change_volume: a, unless the shifts so far plus a would move the interface
 * by more than MSC_VOLUME_SHIFT_MAX cells (shifts compose, so their sum is the net move). 0: stop. */
static inline double msc_volume_pass_shift(double shift_so_far, double a) {
  const double total = shift_so_far + a;
  if (total > MSC_VOLUME_SHIFT_MAX) return MSC_VOLUME_SHIFT_MAX - shift_so_far;
  if (total < -MSC_VOLUME_SHIFT_MAX) return -MSC_VOLUME_SHIFT_MAX - shift_so_far;
  return a;
}

typedef struct msc_backend_ops {
  const char *name; /* "cpu" or "cuda" */
  /* Allocates what the plan turns on. device_index is ignored by cpu. */
  int (*create)(const msc_lattice_params *lat, const msc_plan *plan, int device_index, msc_backend **out,
                msc_error *err);
  /* Builds the solid map (and wetting geometry) from solids. Called once, and again whenever solids move. */
  int (*set_solids)(msc_backend *b, const msc_solids *solids, msc_error *err);
  /* Initial phase field (one value per cell, [z][y][x] order, NULL for one fluid) at rest, p = 0 (or the
   * given pressure field when not NULL). Distributions are set to equilibrium. */
  int (*init_fields)(msc_backend *b, const double *phi, const double *pressure, msc_error *err);
  /* Advances n time steps. */
  int (*step)(msc_backend *b, long n, msc_error *err);
  /* Condensation (dvolume > 0) or evaporation (< 0) in cells: the interface profile shifted along its normal,
   * the shift refined over at most MSC_VOLUME_PASSES passes and at most MSC_VOLUME_SHIFT_MAX cells in all
   * (docs/model.md section 8). *applied receives the volume actually added: less than asked when the shift
   * reached its limit (call again after the field relaxed) or no interface is left to move. */
  int (*change_volume)(msc_backend *b, double dvolume, double *applied, msc_error *err);
  int (*reduce)(msc_backend *b, msc_reduction *out, msc_error *err);
  /* Copies one field to host memory, [z][y][x] order: PHI, PRESSURE (lattice pressure p), SOLID (0/1 as
   * double) take n cells, VELOCITY takes 3 n (x, y, z interleaved). */
  int (*fetch_field)(msc_backend *b, msc_field_bits which, double *host, msc_error *err);
  /* Complete lattice state as an opaque byte blob (restore must continue bit-identically). */
  int (*save_state)(msc_backend *b, void **blob, size_t *size, msc_error *err);
  int (*load_state)(msc_backend *b, const void *blob, size_t size, msc_error *err);
  void (*destroy)(msc_backend *b);
  /* Optional; NULL: the caller fetches phi and pressure and labels on the host (the CPU backends). The
   * record's cluster analysis of one phase (liquid: phi > 0.5, else the gas) on the backend's own fields and
   * solid map: *out receives the table of msc_clusters_find (same numbering, spans, faces, touched grains =
   * spheres of index < n_grains; volumes to summation order; label = NULL), *sums the clusters' pressure sums
   * (msc_cluster_sums). Only per-cluster values cross to the host. Free with msc_clusters_free and
   * msc_cluster_sums_free, also after an error. */
  int (*cluster_sums)(msc_backend *b, bool liquid, int n_grains, msc_clusters *out, msc_cluster_sums *sums,
                      msc_error *err);
  /* Optional; NULL: the DEM runs whole in this process. A backend over ranks hands the run's DEM the owner of
   * each grain and the gathers between ranks (msc_dem_set_ranks, docs/scale-out.md section 4); its reduce
   * then gives the coupling forces of a grain to its owner only. */
  int (*attach_dem)(msc_backend *b, struct msc_dem *dem, msc_error *err);
  /* Optional; NULL: every process holds the record's values. A backend over ranks whose reduce hands the
   * record's per-sphere forces to rank 0 only (the writer) gives every rank rank 0's v[0..n) (values derived
   * from those forces: the equilibrium residual), so all take the same decisions. Collective. */
  int (*share_root)(msc_backend *b, double *v, int n, msc_error *err);
} msc_backend_ops;

extern const msc_backend_ops msc_backend_cpu;
/* NULL when built without CUDA. */
const msc_backend_ops *msc_backend_cuda(void);
/* Number of usable CUDA devices (0 without CUDA or without a GPU); names and free memory for /v1/devices. */
typedef struct msc_device_info {
  char name[128];
  size_t memory_total, memory_free;
  int index;
} msc_device_info;
int msc_cuda_devices(msc_device_info *out, int max);

#ifdef __cplusplus
}
#endif
#endif
