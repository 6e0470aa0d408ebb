/* Fluid observables of one record (private to the engine): liquid volume, degree of saturation, water content
 * and suction from the phase field, the lattice pressure, the solid map and the cluster labels
 * (docs/observables.md). */
#ifndef MSC_OBSERVE_FLUID_OBSERVABLES_H
#define MSC_OBSERVE_FLUID_OBSERVABLES_H

#include "meniscus/backend.h"
#include "meniscus/error.h"
#include "meniscus/observe.h"
#include "meniscus/units.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Bulk thresholds: pressures are averaged over cells with phi > MSC_BULK_LIQUID_PHI (liquid) or
 * phi < MSC_BULK_GAS_PHI (gas) that lie at least MSC_BULK_SOLID_CLEARANCE cells (Chebyshev distance) from any
 * solid cell, so neither the diffuse interface nor the wetting layer biases them. */
#define MSC_BULK_LIQUID_PHI 0.95
#define MSC_BULK_GAS_PHI 0.05
#define MSC_BULK_SOLID_CLEARANCE 2

/* The per-cell rules of the cluster pressures, shared by the host sums (msc_fluid_cluster_sums) and the
 * CUDA backend's (engine/cuda/clusters.cu), so both classify every cell alike. */
#ifdef __CUDACC__
#define MSC_HOST_DEVICE __host__ __device__ static inline
#else
#define MSC_HOST_DEVICE static inline
#endif

/* a bulk cell of the phase (the tiers 0 and 1) */
MSC_HOST_DEVICE bool msc_bulk_phi(double phi, bool liquid) {
  return liquid ? phi > MSC_BULK_LIQUID_PHI : phi < MSC_BULK_GAS_PHI;
}

/* 1 when a cell with map value solid_code lies within MSC_BULK_SOLID_CLEARANCE cells (Chebyshev distance) of
 * cell (x, y, z) of an n[0] x n[1] x n[2] map, periodic where periodic[a]: the cube of side 2 r + 1 scanned
 * from the cell: the host's separable dilation of the solid map (near_solid_map), seen from the cell. */
MSC_HOST_DEVICE bool msc_near_solid_cell(const uint8_t *map, uint8_t solid_code, const int n[3],
                                         const int periodic[3], int x, int y, int z) {
  const int r = MSC_BULK_SOLID_CLEARANCE;
  for (int dz = -r; dz <= r; dz++) {
    int k = z + dz;
    if (k < 0 || k >= n[2]) {
      if (!periodic[2]) continue;
      k = (k % n[2] + n[2]) % n[2];
    }
    for (int dy = -r; dy <= r; dy++) {
      int j = y + dy;
      if (j < 0 || j >= n[1]) {
        if (!periodic[1]) continue;
        j = (j % n[1] + n[1]) % n[1];
      }
      const size_t row = ((size_t)k * (size_t)n[1] + (size_t)j) * (size_t)n[0];
      for (int dx = -r; dx <= r; dx++) {
        int i = x + dx;
        if (i < 0 || i >= n[0]) {
          if (!periodic[0]) continue;
          i = (i % n[0] + n[0]) % n[0];
        }
        if (map[row + (size_t)i] == solid_code) return true;
      }
    }
  }
  return false;
}

/* Which cells a cluster's mean pressure came from: the strict bulk rule above, the bulk phi rule alone (every
 * bulk cell of the cluster is within the clearance of a solid), or every cell of the cluster (no bulk cell:
 * clusters thinner than the interface). */
typedef enum msc_bulk_rule {
  MSC_BULK_NONE = 0,
  MSC_BULK_STRICT,
  MSC_BULK_NEAR_SOLID,
  MSC_BULK_ALL_CELLS
} msc_bulk_rule;

typedef struct msc_cluster_pressure {
  double pressure;    /* mean lattice pressure of the cluster's bulk (NAN when the cluster has no cell) */
  long cells;         /* cells averaged */
  msc_bulk_rule rule; /* which rule gave them */
} msc_cluster_pressure;

/* Mean bulk pressure of every cluster of one phase (out has clusters->count entries). */
int msc_fluid_cluster_pressures(const msc_cluster_grid *grid, const double *phi, const double *pressure,
                                const msc_clusters *clusters, bool liquid, msc_cluster_pressure *out,
                                msc_error *err);

/* The sums behind msc_fluid_cluster_pressures (tiers of msc_cluster_sums; out->count = clusters->count):
 * msc_fluid_cluster_pressures is this followed by msc_fluid_pressures_from_sums. */
int msc_fluid_cluster_sums(const msc_cluster_grid *grid, const double *phi, const double *pressure,
                           const msc_clusters *clusters, bool liquid, msc_cluster_sums *out, msc_error *err);

/* Each cluster's mean over the first non-empty tier (out has sums->count entries). */
void msc_fluid_pressures_from_sums(const msc_cluster_sums *sums, msc_cluster_pressure *out);

/* Suction in lattice pressure units: the volume-weighted average over liquid clusters of
 * (p_gas - p_cluster), p_gas the bulk mean of the largest gas cluster (the continuous air phase, or the
 * largest bubble). NAN without liquid or without gas. */
int msc_fluid_suction(const msc_cluster_grid *grid, const double *phi, const double *pressure,
                      const msc_clusters *liquid, const msc_clusters *gas, double *suction_lat,
                      msc_error *err);

/* The same suction from the clusters' pressure sums (the host's, or a backend's cluster_sums op): the one
 * place of the formula. */
int msc_fluid_suction_from_sums(const msc_clusters *liquid, const msc_clusters *gas,
                                const msc_cluster_sums *liquid_sums, const msc_cluster_sums *gas_sums,
                                double *suction_lat, msc_error *err);

/* Volume of the liquid body bounded by the phi = 1/2 surface (lattice cells^3): every fluid cell counts the
 * sharp fraction clamp(1/2 - d, 0, 1) of its signed distance d = (W/2) artanh(1 - 2 phi) to that surface,
 * read off the equilibrium profile phi = (1 - tanh(2 d / W)) / 2 (docs/observables.md, "Sharp volume").
 * Unlike sum(phi) it does not count the diffuse interface's excess where the interface is curved or meets a
 * solid at theta != 90 deg (there sum(phi) exceeds the sharp volume by pi^2 W^2 cot(theta) / 96 per unit
 * length of contact line). */
int msc_fluid_sharp_volume(const msc_cluster_grid *grid, const double *phi, double width_lat,
                           double *volume_cells, msc_error *err);

typedef struct msc_fluid_obs {
  double volume_liquid; /* m^3: sum of phi over fluid cells, times dx^3 */
  double volume_void;   /* m^3: fluid (non-solid) cells times dx^3 */
  double volume_total;  /* m^3: all cells times dx^3 */
  double saturation;    /* S_r = V_w / V_void */
  double water_content; /* theta_w = V_w / V_total */
  double suction;       /* Pa (lat->pressure_scale_si times the lattice suction); NAN when undefined */
  double suction_lat;
  int n_liquid_clusters, n_gas_clusters;
  msc_regime regime;
} msc_fluid_obs;

/* Everything above in SI from host fields (phi, pressure: one value per cell; solid/owner in grid). Runs the
 * flood fill itself. */
int msc_fluid_observe(const msc_cluster_grid *grid, const double *phi, const double *pressure,
                      const msc_lattice_params *lat, msc_fluid_obs *out, msc_error *err);

#ifdef __cplusplus
}
#endif
#endif
