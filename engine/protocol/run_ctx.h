/* Private state of one run (engine/protocol). Everything a run needs lives here, so many runs can share a
 * process. The stage machine's cursor is plain data so that a checkpoint can save it and a restore continue
 * from the same point bit-identically. */
#ifndef MSC_PROTOCOL_RUN_CTX_H
#define MSC_PROTOCOL_RUN_CTX_H

#include <stdbool.h>
#include <stdint.h>

#include "meniscus/backend.h"
#include "meniscus/dem.h"
#include "meniscus/h5io.h"
#include "meniscus/observe.h"
#include "meniscus/plan.h"
#include "meniscus/run.h"
#include "meniscus/scene.h"
#include "meniscus/units.h"

/* What one observation measured, in SI; kept to compute the stage residual between windows. */
typedef struct msc_obs {
  double volume_liquid, volume_void, volume_total;
  double saturation, water_content, suction, p_cap, chi;
  double max_velocity;
  double kinetic_energy;        /* J (DEM) or lattice kinetic energy (fluid), for the dry residual */
  double kinetic_energy_liquid; /* lattice units: the liquid's share (phi-weighted), for the flow gate */
  double grain_speed_max;       /* m/s, the fastest grain of the DEM (0 without one), for the flow gate */
  bool finite;
  double phi_min, phi_max;
  int n_liquid_clusters, n_gas_clusters;
  msc_regime regime;
  double stress_total[9], stress_contact[9], stress_capillary[9];
} msc_obs;

/* The stage machine's cursor (saved in checkpoints as raw bytes: keep it plain data). */
#define MSC_RESIDUAL_BODIES 16

typedef struct msc_cursor {
  uint32_t magic;     /* MSC_CURSOR_MAGIC, checks a checkpoint belongs to this layout */
  int stage;          /* index into scene.stages */
  int segment;        /* volume increment / path point within the stage */
  int phase;          /* 0: the segment's action is still to do, 1: relaxing */
  long step;          /* global step (lattice steps, or DEM steps for dry scenes) */
  long segment_steps; /* steps spent relaxing in the current segment */
  long seq;           /* next record sequence number */
  int stages_written; /* stage results in the file */
  int snapshots_written;
  int calm_windows;        /* consecutive windows with residual below tolerance */
  double volume_start_lat; /* liquid volume at the start of the current stage (cells) */
  double volume_target_lat;
  double residual;
  double prev_suction;
  /* the last window's liquid bodies for the equilibrium residual (docs/protocol.md): how many clusters of at
   * least W^3 cells (-1: none observed), and the volumes (cells) of the MSC_RESIDUAL_BODIES largest */
  int prev_n_bodies;
  double prev_body_volume[MSC_RESIDUAL_BODIES];
  bool have_prev;
  double time_si; /* physical time */
  /* a volume increment larger than one change_volume call may move the interface is applied in pieces
   * (stages.c): what is still to add (cells), what was asked and added so far, and the steps since the last
   * piece */
  double volume_pending_lat, volume_asked_lat, volume_added_lat;
  long volume_piece_steps;
  int volume_pieces;
} msc_cursor;

#define MSC_CURSOR_MAGIC 0x4d534333u /* "MSC3": with the volume increment applied in pieces */

typedef struct msc_run_ctx {
  const msc_run_options *opt;
  msc_scene scene; /* working copy: packing and seeding fill it in */
  msc_lattice_params lat;
  msc_stability stability;
  msc_plan plan;
  const msc_backend_ops *ops;
  msc_backend *backend;
  msc_dem *dem;
  msc_h5_writer *h5;
  char device_name[64];

  /* solids in lattice units */
  msc_solid_sphere *spheres;
  msc_solid_plane *planes;
  msc_solids solids;

  /* host buffers for observation (lattice) */
  size_t cells;
  double *phi, *pressure, *velocity, *solid_d;
  uint8_t *solid;
  int32_t *owner;

  /* per-grain buffers: lattice forces from reduce, SI copies for records */
  int n_grains;
  double *force_lat, *force_p_lat, *force_v_lat, *torque_lat;
  double *radius_si, *position_si, *velocity_si;
  double *force_si, *force_suction_si, *force_tension_si, *torque_si;
  double *prev_force_si;

  msc_cursor cur;
  msc_obs obs;
  /* added (io_stab, issue 6): the last observation's clusters, kept for the record's /clusters rows */
  msc_clusters liquid_clusters, gas_clusters;
  bool have_clusters;
  int dem_substeps; /* DEM steps per lattice step */
  double dt_si;     /* seconds per step of the main loop */
  long window;      /* steps between observations */

  /* timing */
  double wall_start, wall_last_record, wall_last_checkpoint;
  long step_last_record;
  double mlups;
  bool *wall_removed; /* per scene wall: taken away by a remove_walls stage (saved in checkpoints) */
} msc_run_ctx;

/* observe.c */
/* A reduction request that fills the context's lattice-unit force, pressure, viscous and torque arrays. */
void msc_run_reduction_init(msc_run_ctx *c, msc_reduction *red);
/* The sample region of S_r and theta_w in lattice cells (docs/observables.md): the scene's region box
 * (msc_scene_saturation_box) as [lo, hi) per axis in cells of the lattice (cell i spans [i, i + 1)), clipped
 * to it (the domain is every cell, 0 to n). False while the box is not known (a packing not generated yet);
 * lo = hi = 0 then. The box's volume in cells: msc_run_sample_volume_cells. */
bool msc_run_sample_cells(const msc_scene *s, const msc_lattice_params *lat, msc_region_rule *rule,
                          double lo[3], double hi[3]);
double msc_run_sample_volume_cells(const double lo[3], const double hi[3]);
int msc_run_observe(msc_run_ctx *c, msc_error *err);
int msc_run_emit_record(msc_run_ctx *c, msc_error *err);
int msc_run_emit_stage(msc_run_ctx *c, const char *name, msc_error *err);
int msc_run_emit_snapshot(msc_run_ctx *c, msc_error *err);

/* solids.c */
int msc_run_build_solids(msc_run_ctx *c, msc_error *err);
void msc_run_owner_map(msc_run_ctx *c);
int msc_run_refresh_solid(msc_run_ctx *c, msc_error *err); /* run.c */

/* stages.c */
int msc_run_stages(msc_run_ctx *c, msc_run_status *status, msc_error *err);

/* Largest DEM sub-cycle count per lattice step before the spec is refused (stiff grains, docs/stability.md).
 */
#define MSC_MAX_DEM_SUBSTEPS 20000

/* grains.c: DEM driving (dry and coupled), wall removal, compaction */
int msc_run_plan_dem_clock(msc_run_ctx *c, msc_error *err);
int msc_dem_advance_dry(msc_run_ctx *c, long n, msc_error *err);
int msc_run_couple_step(msc_run_ctx *c, msc_error *err);
int msc_run_remove_walls(msc_run_ctx *c, const msc_stage *st, msc_error *err);
int msc_run_start_compaction(msc_run_ctx *c, const msc_stage *st, msc_error *err);

/* checkpoint_state.c */
int msc_run_checkpoint(msc_run_ctx *c, msc_error *err);
int msc_run_restore(msc_run_ctx *c, msc_error *err);

double msc_wall_seconds(void);
void msc_run_log(msc_run_ctx *c, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

#endif
