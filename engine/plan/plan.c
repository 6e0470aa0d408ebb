/* The plan: which modules, kernels and buffers a scene needs (DESIGN section 3 table, docs/model.md section
 * 10). bytes_per_cell counts exactly the buffers engine/lbm/backend_cpu.c allocates for these switches. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "meniscus/plan.h"

static int q_of(msc_lattice_kind k) {
  switch (k) {
  case MSC_LATTICE_D3Q19:
    return 19;
  case MSC_LATTICE_D3Q27:
    return 27;
  case MSC_LATTICE_D3Q7:
    return 7;
  case MSC_LATTICE_D3Q15:
    return 15;
  }
  return 0;
}

/* per grain on the host: the scene's grain, a lattice sphere, force/torque records (4 x 3 doubles) */
#define MSC_PLAN_GRAIN_BYTES 512

int msc_plan_make(const msc_scene *scene, const msc_lattice_params *lat, msc_plan *plan, msc_error *err) {
  if (!scene || !lat || !plan) return msc_error_set(err, "", "msc_plan_make: NULL argument");
  memset(plan, 0, sizeof *plan);
  const bool grains = scene->n_grains > 0 || (scene->packing.enabled && scene->packing.count > 0);
  bool free_grains = scene->packing.enabled && scene->packing.count > 0;
  for (int i = 0; i < scene->n_grains; i++) free_grains |= !scene->grains[i].fixed;
  bool wall_axes = false;
  for (int d = 0; d < 3; d++) wall_axes |= scene->boundary[d] == MSC_BOUNDARY_WALL;

  plan->lattice = scene->n_fluids >= 1;
  plan->phase_field = scene->n_fluids == 2;
  plan->solids = plan->lattice && (grains || scene->n_walls > 0);
  plan->wetting = plan->phase_field && (plan->solids || wall_axes);
  plan->moving_solids = plan->lattice && free_grains;
  plan->grain_forces = plan->lattice && grains;
  plan->dem = free_grains;
  plan->coupling = plan->dem && plan->lattice;
  for (int i = 0; i < scene->n_stages; i++) {
    const msc_stage_kind k = scene->stages[i].kind;
    if (k == MSC_STAGE_CONDENSE || k == MSC_STAGE_EVAPORATE || k == MSC_STAGE_WETTING_PATH ||
        k == MSC_STAGE_DRYING_PATH)
      plan->volume_change = plan->phase_field;
  }
  plan->body_force =
      plan->lattice && (scene->gravity[0] != 0 || scene->gravity[1] != 0 || scene->gravity[2] != 0);
  plan->clusters = plan->phase_field && scene->record.clusters;
  plan->stress = grains && scene->record.stress;
  if (scene->record.snapshot_mode != MSC_SNAPSHOT_NONE && plan->lattice) {
    plan->snapshot_fields = scene->record.snapshot_fields;
    if (!plan->phase_field) plan->snapshot_fields &= ~(unsigned)MSC_FIELD_PHI;
  }
  plan->q_hydro = plan->lattice ? q_of(lat->lattice) : 0;
  plan->q_phase = plan->phase_field ? q_of(lat->phase_lattice) : 0;
  if (plan->lattice && plan->q_hydro != 19 && plan->q_hydro != 27)
    return msc_error_set(err, "/numerics/lattice", "the hydrodynamic lattice must be D3Q19 or D3Q27");
  if (plan->phase_field && plan->q_phase != 7 && plan->q_phase != 15)
    return msc_error_set(err, "/numerics/phase_lattice", "the phase-field lattice must be D3Q7 or D3Q15");
  if (plan->lattice) {
    plan->cells = (size_t)lat->n[0] * (size_t)lat->n[1] * (size_t)lat->n[2];
    /* two copies (A/B) of every distribution, the padded phi grid (one double per cell plus the halo),
     * the cell kind (1 byte) and solid owner (int32) maps */
    double per_cell = 2.0 * plan->q_hydro * sizeof(double);
    if (plan->phase_field) {
      per_cell += 2.0 * plan->q_phase * sizeof(double);
      const double padded = (double)(lat->n[0] + 2) * (lat->n[1] + 2) * (lat->n[2] + 2);
      per_cell += sizeof(double) * padded / (double)plan->cells;
    }
    if (plan->solids) per_cell += 1 + sizeof(int32_t);
    plan->bytes_per_cell = (size_t)ceil(per_cell);
    /* the CUDA backend (engine/cuda, docs/cuda.md): one copy of each set (in-place streaming; two with
     * moving solids, which keep A/B), the same phi; solid map, owner and the 32-bit link mask */
    double cuda_cell = per_cell;
    if (!plan->moving_solids) cuda_cell -= (double)(plan->q_hydro + plan->q_phase) * sizeof(double);
    if (plan->solids) cuda_cell += sizeof(uint32_t);
    plan->bytes_per_cell_cuda = (size_t)ceil(cuda_cell);
  }
  const int n_grains = scene->n_grains + (scene->packing.enabled ? scene->packing.count : 0);
  plan->dem_bytes = plan->dem ? (size_t)n_grains * MSC_PLAN_GRAIN_BYTES : 0;
  plan->bytes_total = plan->cells * plan->bytes_per_cell + (size_t)n_grains * MSC_PLAN_GRAIN_BYTES;
  return 0;
}

static const char *onoff(bool b) {
  return b ? "on " : "off";
}

void msc_plan_describe(const msc_plan *p, char *buf, size_t n) {
  if (!buf || n == 0) return;
  buf[0] = '\0';
  if (!p) return;
  size_t len = 0;
#define OUT(...)                                                                                             \
  do {                                                                                                       \
    if (len < n) len += (size_t)snprintf(buf + len, n - len, __VA_ARGS__);                                   \
  } while (0)
  OUT("lattice        %s  %s\n", onoff(p->lattice),
      p->lattice ? "at least one fluid" : "dry scene: DEM alone");
  OUT("phase_field    %s  %s\n", onoff(p->phase_field),
      p->phase_field ? "two fluids: h distributions, phi, surface tension"
                     : "one fluid or none: no phi buffers");
  OUT("solids         %s  %s\n", onoff(p->solids),
      p->solids ? "grains or walls: solid map, bounce-back" : "no grains or walls: no solid map");
  OUT("wetting        %s  %s\n", onoff(p->wetting),
      p->wetting ? "contact angle through ghost phi" : "no phase field or no surfaces");
  OUT("moving_solids  %s  %s\n", onoff(p->moving_solids),
      p->moving_solids ? "free grains: solid map every step, refill" : "grains fixed or absent");
  OUT("grain_forces   %s\n", onoff(p->grain_forces));
  OUT("dem            %s  %s\n", onoff(p->dem), p->dem ? "free grains" : "no free grains");
  OUT("coupling       %s\n", onoff(p->coupling));
  OUT("volume_change  %s  %s\n", onoff(p->volume_change),
      p->volume_change ? "condense/evaporate stage" : "no volume ramp stage");
  OUT("body_force     %s  %s\n", onoff(p->body_force), p->body_force ? "gravity" : "gravity is zero");
  OUT("clusters       %s\n", onoff(p->clusters));
  OUT("stress         %s\n", onoff(p->stress));
  OUT("snapshots      %s  fields 0x%x\n", onoff(p->snapshot_fields != 0), p->snapshot_fields);
  if (p->lattice)
    OUT("velocity sets  D3Q%d%s%s\n", p->q_hydro, p->phase_field ? " + D3Q" : "",
        p->phase_field ? (p->q_phase == 7 ? "7" : "15") : "");
  OUT("cells          %zu\n", p->cells);
  OUT("bytes/cell     %zu\n", p->bytes_per_cell);
  if (p->lattice)
    OUT("bytes/cell gpu %zu  (cuda: %s)\n", p->bytes_per_cell_cuda,
        p->moving_solids ? "A/B streaming with moving solids" : "in-place streaming, one copy of each set");
  OUT("bytes total    %zu (%.1f MiB)\n", p->bytes_total, p->bytes_total / 1048576.0);
#undef OUT
}
