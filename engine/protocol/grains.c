/* Driving the grains from the protocol: the clock of DEM-only runs, DEM sub-cycles inside a lattice step, the
 * two-way coupling (fluid forces to DEM, moved spheres back to the lattice), wall removal and compaction. */
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "protocol/run_ctx.h"

int msc_run_plan_dem_clock(msc_run_ctx *c, msc_error *err) {
  if (c->plan.lattice) {
    c->dt_si = c->lat.dt_si;
    /* the stability report already holds dem_substeps (msc_run_prepare): this only counts them */
    if (msc_dem_plan_substeps(c->dem, c->dt_si, MSC_MAX_DEM_SUBSTEPS, &c->dem_substeps, err)) return -1;
  } else {
    c->dt_si = MSC_DEM_SAFETY * msc_dem_critical_step(c->dem);
    c->dem_substeps = 1;
  }
  return 0;
}

static void copy_grain_state(msc_run_ctx *c) {
  memcpy(c->position_si, msc_dem_positions(c->dem), sizeof(double) * 3 * (size_t)c->n_grains);
  memcpy(c->velocity_si, msc_dem_velocities(c->dem), sizeof(double) * 3 * (size_t)c->n_grains);
}

/* DEM without fluid forces: dry scenes (one DEM step per main-loop step) or grains the lattice does not push.
 */
int msc_dem_advance_dry(msc_run_ctx *c, long n, msc_error *err) {
  for (long i = 0; i < n; i++) {
    if (c->plan.lattice) {
      if (msc_dem_advance(c->dem, c->dt_si, c->dem_substeps, NULL, NULL, err)) return -1;
    } else if (msc_dem_step(c->dem, c->dt_si, NULL, NULL, err)) {
      return -1;
    }
  }
  copy_grain_state(c);
  return 0;
}

/* Speed at which remove_walls withdraws a wall from moving grains in a fluid, cells per step (docs/dem.md
 * "Wet assemblies", docs/stability.md Owed 16). A packing made to a porosity keeps the overlaps of its
 * compaction at the real stiffness: 8 quartz grains at porosity 0.55 pressed the walls with ~0.8 N (overlaps
 * ~0.4 cells), and walls taken away at once launched the grains at 20 m/s (0.03 cells/step) within 15 steps;
 * the fluid around them diverged (phi 1.22, then NaN). Withdrawn at this speed the walls unload the grains
 * quasi-statically: no grain is pushed faster than the wall moves (Mach 0.003; at 0.005 cells/step the liquid
 * piled up ahead of the grains, phi 1.11 within 75 steps). A wall leaves the DEM as soon as no grain touches
 * it. */
#define MSC_WALL_WITHDRAW_LAT 0.002

/* The lowest value of n.x over the lattice box, m: a plane n.x = offset below it has left the box. */
static double lattice_min_projection(const msc_run_ctx *c, const double n[3]) {
  double m = 0.0;
  for (int a = 0; a < 3; a++) {
    const double lo = c->lat.origin[a], hi = c->lat.origin[a] + c->lat.n[a] * c->lat.dx_si;
    m += fmin(n[a] * lo, n[a] * hi);
  }
  return m;
}

/* A wall that remove_walls is withdrawing leaves the DEM once no grain touches it, or once it has left the
 * lattice box (a grain that follows it, e.g. under gravity, would otherwise hold the stage forever). */
static int finish_withdrawn_walls(msc_run_ctx *c, msc_error *err) {
  for (int w = 0; w < c->scene.n_walls; w++) {
    if (!c->wall_removed || !c->wall_removed[w]) continue;
    double n[3], offset, f[3];
    int active = 0;
    if (msc_dem_wall_state(c->dem, w, n, &offset, f, &active) || !active) continue;
    const bool free = f[0] == 0.0 && f[1] == 0.0 && f[2] == 0.0;
    if ((free || offset <= lattice_min_projection(c, n)) && msc_dem_remove_walls(c->dem, &w, 1, err))
      return -1;
  }
  return 0;
}

/* One coupled step after a lattice step: fluid force and torque on every grain (momentum exchange, SI) drive
 * the DEM sub-cycles; the moved spheres are handed back to the lattice, which refills uncovered cells and
 * books covered ones (docs/model.md, "Moving solids"). */
int msc_run_couple_step(msc_run_ctx *c, msc_error *err) {
  msc_reduction red;
  msc_run_reduction_init(c, &red);
  /* the DEM takes the momentum the fluid hands over (backend.h, force_coupling: exact action-reaction, so a
   * settling grain reaches the Stokes velocity); a backend that does not fill it leaves the NAN marks and the
   * reported force is used instead */
  const int n3 = 3 * c->n_grains;
  for (int i = 0; i < n3; i++) c->force_si[i] = c->torque_si[i] = NAN;
  red.force_coupling = c->force_si;
  red.torque_coupling = c->torque_si;
  red.forces_only = true; /* the record's observables come from their own reduce (observe.c) */
  if (c->ops->reduce(c->backend, &red, err)) return -1;
  const bool coupled = n3 > 0 && !isnan(c->force_si[0]);
  for (int i = 0; i < n3; i++) {
    const double f = coupled ? c->force_si[i] : c->force_lat[i];
    const double m = coupled ? c->torque_si[i] : c->torque_lat[i];
    c->force_si[i] = f * c->lat.force_scale_si;
    c->torque_si[i] = m * c->lat.force_scale_si * c->lat.dx_si;
  }
  if (msc_dem_advance(c->dem, c->dt_si, c->dem_substeps, c->force_si, c->torque_si, err)) return -1;
  copy_grain_state(c);
  if (finish_withdrawn_walls(c, err)) return -1;
  if (msc_run_build_solids(c, err)) return -1;
  return c->ops->set_solids(c->backend, &c->solids, err);
}

/* A removed wall leaves the DEM and the lattice (msc_run_build_solids moves it to infinity), so its solid
 * layer and wetting disappear. With moving grains in a fluid the DEM withdraws it first, at
 * MSC_WALL_WITHDRAW_LAT, until no grain touches it (finish_withdrawn_walls); the stage does not end before
 * that (stages.c). */
int msc_run_remove_walls(msc_run_ctx *c, const msc_stage *st, msc_error *err) {
  const int n_walls = c->scene.n_walls;
  int idx[256];
  int n = 0;
  if (st->n_walls < 0 || !st->walls) {
    for (int w = 0; w < n_walls && n < 256; w++) idx[n++] = w;
  } else {
    for (int i = 0; i < st->n_walls && n < 256; i++) idx[n++] = st->walls[i];
  }
  for (int i = 0; i < n; i++) {
    if (idx[i] < 0 || idx[i] >= n_walls)
      return msc_error_set(err, "", "remove_walls: wall %d does not exist (the scene has %d)", idx[i],
                           n_walls);
    c->wall_removed[idx[i]] = true;
  }
  if (c->dem && c->plan.lattice && c->plan.coupling) {
    for (int i = 0; i < n; i++) {
      double normal[3], v[3];
      int active = 0;
      if (msc_dem_wall_state(c->dem, idx[i], normal, NULL, NULL, &active) || !active) continue;
      for (int a = 0; a < 3; a++) v[a] = -MSC_WALL_WITHDRAW_LAT * c->lat.velocity_scale_si * normal[a];
      if (msc_dem_set_wall_velocity(c->dem, idx[i], v, err)) return -1;
    }
    if (finish_withdrawn_walls(c, err)) return -1;
    msc_run_log(c, "stage %s: %d walls withdrawn at %.3g m/s (%.3g cells/step) until no grain touches them",
                st->name, n, MSC_WALL_WITHDRAW_LAT * c->lat.velocity_scale_si, MSC_WALL_WITHDRAW_LAT);
  } else if (c->dem && msc_dem_remove_walls(c->dem, idx, n, err)) {
    return -1;
  }
  if (c->plan.lattice && c->plan.solids) {
    if (msc_run_build_solids(c, err)) return -1;
    if (c->ops->set_solids(c->backend, &c->solids, err)) return -1;
    if (msc_run_refresh_solid(c, err)) return -1;
  }
  msc_run_log(c, "stage %s: %d walls removed", st->name, n);
  return 0;
}

/* Compaction: every remaining scene wall is servo-controlled to the stage's confining stress; the stage then
 * relaxes until the grains stop moving. */
int msc_run_start_compaction(msc_run_ctx *c, const msc_stage *st, msc_error *err) {
  if (!c->dem) return msc_error_set(err, "", "stage '%s': compact needs free grains", st->name);
  if (isnan(st->stress)) return msc_error_set(err, "", "stage '%s': compact needs a stress", st->name);
  int n = 0;
  for (int w = 0; w < c->scene.n_walls; w++) {
    if (c->wall_removed[w]) continue;
    if (msc_dem_set_wall_servo(c->dem, w, st->stress, NAN, err)) return -1;
    n++;
  }
  if (n == 0) return msc_error_set(err, "", "stage '%s': no walls to compact with", st->name);
  msc_run_log(c, "stage %s: %d walls servo-controlled to %.4g Pa", st->name, n, st->stress);
  return 0;
}
