/* Observables of a run (docs/model.md, "Observables"): what one record and one stage end hold, in SI, and the
 * flood-fill cluster analysis. */
#ifndef MENISCUS_OBSERVE_H
#define MENISCUS_OBSERVE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "meniscus/error.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum msc_regime {
  MSC_REGIME_DRY = 0,
  MSC_REGIME_PENDULAR,
  MSC_REGIME_FUNICULAR,
  MSC_REGIME_CAPILLARY,
  MSC_REGIME_SATURATED
} msc_regime;
const char *msc_regime_name(msc_regime r);

enum { MSC_RECORD_NONFINITE = 1u << 0 };

typedef struct msc_record {
  long seq;    /* 0, 1, 2 ... in order, never repeated */
  long step;   /* lattice (or DEM) step */
  double time; /* s */
  int stage_index;
  char stage_name[64];
  double volume_liquid; /* m^3 */
  double saturation;    /* S_r = V_w / V_void */
  double water_content; /* theta_w = V_w / V_total */
  double suction;       /* Pa, p_gas - p_liquid, volume-weighted over liquid clusters */
  double p_cap;         /* Pa, tr(sigma_cap)/3 */
  double chi;           /* p_cap / suction */
  double residual;      /* convergence residual of the current stage (relative change per 200 steps) */
  double max_velocity;  /* m/s */
  double mlups;         /* lattice updates per second (millions) since the last record */
  int n_grains;
  const double *radius;        /* n, m */
  const double *position;      /* n*3, m */
  const double *velocity;      /* n*3, m/s */
  const double *force;         /* n*3, N: total fluid force on each grain */
  const double *force_suction; /* n*3, N: pressure part */
  const double *force_tension; /* n*3, N: total - pressure - viscous */
  const double *torque;        /* n*3, N m */
  double stress_total[9], stress_contact[9], stress_capillary[9]; /* Pa, row-major */
  int n_liquid_clusters, n_gas_clusters;
  msc_regime regime;
  unsigned flags; /* MSC_RECORD_* */
  /* added (io_stab, issue 6): this record's cluster tables for /clusters (docs/results.md), NULL when it has
   * none (dry, one fluid, non-finite fields); their volumes are in cells: times cluster_cell_volume (m^3) */
  const struct msc_clusters *liquid_clusters, *gas_clusters;
  double cluster_cell_volume;
} msc_record;

typedef struct msc_stage_result {
  int index;
  char name[64];
  long step;
  double time;
  double volume_liquid, saturation, suction;
  msc_regime regime;
  int n_grains;
  const double *force, *force_suction, *force_tension; /* n*3, N */
  const double *torque;                                /* n*3, N m, about each grain's centre */
} msc_stage_result;

/* ---- flood fill (engine/observe/clusters.c) ---- */
typedef struct msc_cluster_grid {
  int n[3];
  bool periodic[3];
  const uint8_t *solid;       /* per cell, non-zero = solid; NULL = none */
  const int32_t *solid_owner; /* per cell: grain index >= 0, or -1 (wall/other); NULL = none */
  int n_grains;
} msc_cluster_grid;

typedef struct msc_clusters {
  int count;
  int32_t *label;         /* per cell, -1 outside the phase; owned */
  double *volume;         /* per cluster, cells (sum of the phase fraction) */
  int *n_grains_touched;  /* per cluster */
  int *grains;            /* concatenated touched-grain lists */
  int *grains_offset;     /* count + 1 offsets into grains */
  bool *touches_boundary; /* per cluster: reaches a non-periodic domain face */
  /* added (bridges/clusters work): per cluster, bit a (1 << a, a = 0 x, 1 y, 2 z) set when the cluster spans
   * axis a: on a periodic axis it wraps onto its own periodic image (a path with non-zero winding), on a wall
   * axis it touches both faces. docs/observables.md. */
  uint8_t *spans;
  double total_volume; /* sum of volume over all clusters (cells) */
  int largest;         /* index of the cluster with the largest volume, -1 when count = 0 */
} msc_clusters;

/* Labels the connected components of {fluid cells with phi > 0.5} (liquid = true) or {phi <= 0.5} (gas),
 * 6-connected, across periodic faces. */
int msc_clusters_find(const msc_cluster_grid *grid, const double *phi, bool liquid, msc_clusters *out,
                      msc_error *err);
void msc_clusters_free(msc_clusters *c);
/* pendular: every liquid cluster touches <= 2 grains; funicular: some touch >= 3 and the gas is one connected
 * phase; capillary: gas only in isolated bubbles; saturated: no gas; dry: no liquid.
 * "The gas is one connected phase" (gas continuous) is made precise as: the largest gas cluster holds at
 * least MSC_GAS_CONTINUOUS_FRACTION of the gas volume and spans at least one axis (msc_clusters.spans != 0).
 * A gas that is not continuous is "in isolated bubbles": capillary, whatever the grain counts
 * (docs/observables.md). */
#define MSC_GAS_CONTINUOUS_FRACTION 0.9
bool msc_gas_continuous(const msc_clusters *gas);
msc_regime msc_regime_classify(const msc_clusters *liquid, const msc_clusters *gas);

#ifdef __cplusplus
}
#endif
#endif
