/* Running a scene: the one entry point that both `meniscus run` and meniscusd's workers call.
 * The engine writes the results file itself (engine/io), so offline and daemon runs give the same file;
 * callbacks let the caller stream records and poll for cancellation. No global state: many runs may share a
 * process, each in its own thread. */
#ifndef MENISCUS_RUN_H
#define MENISCUS_RUN_H

#include <stdbool.h>
#include <stddef.h>

#include "meniscus/backend.h"
#include "meniscus/observe.h"
#include "meniscus/plan.h"
#include "meniscus/scene.h"
#include "meniscus/units.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct msc_progress {
  int stage_index, n_stages;
  char stage_name[64];
  long step;
  double fraction; /* 0..1 of the whole protocol (estimated) */
  double eta_s;    /* seconds left, NAN when unknown */
  double mlups;
  double residual;
} msc_progress;

typedef enum msc_control {
  MSC_CONTROL_CONTINUE = 0,
  MSC_CONTROL_CANCEL,             /* stop now, keep what was recorded, status CANCELLED */
  MSC_CONTROL_CHECKPOINT,         /* write a checkpoint and continue */
  MSC_CONTROL_CHECKPOINT_AND_STOP /* write a checkpoint and stop, status SUSPENDED (resumable) */
} msc_control;

typedef struct msc_run_callbacks {
  void *user;
  void (*on_record)(void *user, const msc_record *rec);      /* after the record is in the file */
  void (*on_stage)(void *user, const msc_stage_result *res); /* end of each stage */
  void (*on_progress)(void *user, const msc_progress *p);
  msc_control (*control)(void *user);           /* polled between steps (cheap) */
  void (*on_log)(void *user, const char *line); /* one line per event, no newline */
} msc_run_callbacks;

typedef struct msc_run_options {
  const char *result_path;     /* HDF5 results file (required) */
  const char *checkpoint_path; /* NULL: no checkpoints */
  double checkpoint_every_s;   /* wall-clock seconds between checkpoints, 0 = only on request */
  bool resume;                 /* continue from checkpoint_path, truncating series past its cursor */
  int device_index;            /* for cuda; -1 = from the scene */
  int threads;                 /* OpenMP threads for cpu, 0 = default */
  msc_run_callbacks cb;
  /* added (mpi, issue 10): the backend to use instead of the one the scene's device picks, e.g. the CPU
   * backend over MPI ranks (engine/mpi/run_mpi.c); NULL: chosen from the scene */
  const msc_backend_ops *backend;
} msc_run_options;

typedef enum msc_run_status {
  MSC_RUN_SUCCEEDED = 0,
  MSC_RUN_FAILED,   /* err says why (out of memory, I/O, a stage that did not converge ...) */
  MSC_RUN_DIVERGED, /* NaN/Inf, runaway velocity or phi out of bounds; err names the step and quantity */
  MSC_RUN_REFUSED,  /* outside the stable region; err lists the quantities */
  MSC_RUN_CANCELLED,
  MSC_RUN_SUSPENDED /* checkpointed and stopped on request; resumable */
} msc_run_status;
const char *msc_run_status_name(msc_run_status s);

/* What `validate` prints and GET /v1/jobs/{id} reports. */
typedef struct msc_run_report {
  msc_lattice_params lattice;
  msc_stability stability;
  msc_plan plan;
  char backend[16]; /* "cpu" or "cuda" as device "auto" would place it here */
  long steps_estimate;
  /* The sample region of S_r and theta_w (docs/observables.md): the rule it resolved to, and when known (a
   * packing's box is known once the packing is generated, when the run starts) its box in m and the same
   * box in lattice cells [cells_lo, cells_hi) (a face cell counts with its share; zero for a dry scene). */
  msc_region_rule saturation_rule;
  bool saturation_known;
  double saturation_lo[3], saturation_hi[3];
  double saturation_cells_lo[3], saturation_cells_hi[3];
} msc_run_report;

/* Validates, derives units, stability and plan; never runs. 0 if the scene could run. */
int msc_run_prepare(const msc_scene *scene, msc_run_report *report, msc_error *err);
/* Runs the whole protocol. Returns 0 when the call itself worked (see *status for how the run ended). */
int msc_run_execute(const msc_scene *scene, const msc_run_options *opt, msc_run_status *status,
                    msc_error *err);
/* Whether this version can resume from the checkpoint at path: 1 yes; 0 no, with why (damaged, or the
 * cursor layout of another version), so a caller can start over instead of failing the run. Whether it
 * belongs to the spec is checked by the resume itself. */
int msc_run_checkpoint_usable(const char *path, msc_error *why);

#ifdef __cplusplus
}
#endif
#endif
