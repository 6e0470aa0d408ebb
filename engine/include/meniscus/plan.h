/* "Leave out what a scene does not need": the plan decides which modules, kernels and buffers exist
 * (DESIGN section 3 table). Memory is allocated only for what is on. */
#ifndef MENISCUS_PLAN_H
#define MENISCUS_PLAN_H

#include <stdbool.h>
#include <stddef.h>

#include "meniscus/scene.h"
#include "meniscus/units.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct msc_plan {
  bool lattice;             /* any fluid: the lattice exists */
  bool phase_field;         /* two fluids: h distributions, phi, chemical potential, surface tension */
  bool solids;              /* grains or walls touch the fluid: solid map and bounce-back */
  bool wetting;             /* phase field and solids: ghost phi on solid nodes */
  bool moving_solids;       /* free grains in a fluid: solid map every step, refill, momentum booking */
  bool grain_forces;        /* fluid force reduction per grain */
  bool dem;                 /* free grains: contacts, walls, integration */
  bool coupling;            /* fluid forces fed to DEM */
  bool volume_change;       /* condense/evaporate/wetting_path/drying_path stage present */
  bool body_force;          /* gravity != 0 with a fluid */
  bool clusters;            /* flood-fill cluster statistics recorded */
  bool stress;              /* stress tensors recorded */
  unsigned snapshot_fields; /* msc_field_bits */
  int q_hydro, q_phase;     /* velocity sets in use (0 when off) */
  size_t cells;
  size_t bytes_per_cell; /* all lattice buffers of the chosen backend layout */
  size_t bytes_total;    /* lattice + grains + records in flight */
  size_t dem_bytes;
  /* added (cuda, issue 8): lattice buffers per cell of the CUDA backend: one copy of each population set
   * (in-place streaming, docs/cuda.md; two with moving solids), the padded phi, solid map + owner + link mask
   * (9 bytes); the CPU's bytes_per_cell keeps two copies (A/B) */
  size_t bytes_per_cell_cuda;
} msc_plan;

int msc_plan_make(const msc_scene *scene, const msc_lattice_params *lat, msc_plan *plan, msc_error *err);
/* One line per module, "on"/"off" and why, then buffers and bytes; written into buf (always terminated). */
void msc_plan_describe(const msc_plan *plan, char *buf, size_t n);

#ifdef __cplusplus
}
#endif
#endif
