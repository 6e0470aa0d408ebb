/* One observation of the run (docs/observables.md): reductions from the backend, cluster analysis on the
 * host, SI conversion, and the record / stage result / snapshot written to the results file and handed to the
 * caller's callbacks. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "observe/fluid_observables.h"
#include "protocol/run_ctx.h"

static double max_abs3(const double *v, int n) {
  double m = 0.0;
  for (int i = 0; i < 3 * n; i++) m = fmax(m, fabs(v[i]));
  return m;
}

void msc_run_reduction_init(msc_run_ctx *c, msc_reduction *red) {
  memset(red, 0, sizeof *red);
  red->force = c->force_lat;
  red->force_pressure = c->force_p_lat;
  red->force_viscous = c->force_v_lat;
  red->torque = c->torque_lat;
}

bool msc_run_sample_cells(const msc_scene *s, const msc_lattice_params *lat, msc_region_rule *rule,
                          double lo[3], double hi[3]) {
  double blo[3], bhi[3];
  msc_region_rule r;
  const bool known = msc_scene_saturation_box(s, &r, blo, bhi);
  if (rule) *rule = r;
  for (int a = 0; a < 3; a++) {
    lo[a] = hi[a] = 0.0;
    if (!known) continue;
    if (r == MSC_REGION_DOMAIN) { /* every cell whole, whatever rounding made n of size / dx */
      hi[a] = lat->n[a];
      continue;
    }
    /* cell i spans [origin + i dx, origin + (i + 1) dx) */
    lo[a] = fmin(fmax((blo[a] - lat->origin[a]) / lat->dx_si, 0.0), (double)lat->n[a]);
    hi[a] = fmin(fmax((bhi[a] - lat->origin[a]) / lat->dx_si, 0.0), (double)lat->n[a]);
  }
  return known;
}

double msc_run_sample_volume_cells(const double lo[3], const double hi[3]) {
  double v = 1.0;
  for (int a = 0; a < 3; a++) v *= fmax(hi[a] - lo[a], 0.0);
  return v;
}

static int observe_fluid(msc_run_ctx *c, msc_error *err) {
  const msc_lattice_params *lat = &c->lat;
  msc_obs *o = &c->obs;
  msc_reduction red;
  msc_run_reduction_init(c, &red);
  /* S_r and theta_w over the sample region (docs/observables.md): V_void its fluid volume, V_total its volume
   * (a cell at a face counting with its share), V_w all the liquid */
  msc_region_rule rule;
  if (!msc_run_sample_cells(&c->scene, lat, &rule, red.region_lo, red.region_hi))
    return msc_error_set(err, "/scene/saturation_region", "the saturation region (%s) is not known",
                         msc_region_rule_name(rule));
  const double region_cells = msc_run_sample_volume_cells(red.region_lo, red.region_hi);
  if (!(region_cells > 0.0))
    return msc_error_set(err, "/scene/saturation_region",
                         "the saturation region (%s) holds no lattice volume", msc_region_rule_name(rule));
  if (c->ops->reduce(c->backend, &red, err)) return -1;
  o->finite = red.finite;
  o->phi_min = red.phi_min;
  o->phi_max = red.phi_max;
  o->max_velocity = red.max_speed * lat->velocity_scale_si;
  o->kinetic_energy = red.kinetic_energy;
  o->kinetic_energy_liquid = red.kinetic_energy_liquid;
  o->volume_liquid = red.volume_liquid * lat->volume_scale_si;
  o->volume_void = red.volume_fluid_region * lat->volume_scale_si;
  o->volume_total = region_cells * lat->volume_scale_si;
  o->saturation = o->volume_void > 0 ? o->volume_liquid / o->volume_void : NAN;
  o->water_content = o->volume_liquid / o->volume_total;

  for (int i = 0; i < 3 * c->n_grains; i++) {
    c->force_si[i] = c->force_lat[i] * lat->force_scale_si;
    c->force_suction_si[i] = c->force_p_lat[i] * lat->force_scale_si;
    const double viscous = c->force_v_lat[i] * lat->force_scale_si;
    c->force_tension_si[i] = c->force_si[i] - c->force_suction_si[i] - viscous;
    c->torque_si[i] = c->torque_lat[i] * lat->force_scale_si * lat->dx_si;
  }

  o->suction = NAN;
  o->n_liquid_clusters = o->n_gas_clusters = 0;
  o->regime = MSC_REGIME_DRY;
  c->have_clusters = false;
  if (!c->plan.phase_field || !o->finite) return 0;
  /* the clusters stay in the context until the next observation: the record's /clusters rows (io_stab) */
  msc_clusters *liquid = &c->liquid_clusters, *gas = &c->gas_clusters;
  msc_clusters_free(liquid);
  msc_clusters_free(gas);
  double suction_lat = NAN;
  if (c->ops->cluster_sums) {
    /* the backend labels and sums on its side: only the tables and the pressure sums cross (docs/cuda.md) */
    msc_cluster_sums ls, gs;
    memset(&ls, 0, sizeof ls), memset(&gs, 0, sizeof gs);
    int rc = c->ops->cluster_sums(c->backend, true, c->n_grains, liquid, &ls, err);
    if (!rc) rc = c->ops->cluster_sums(c->backend, false, c->n_grains, gas, &gs, err);
    if (!rc) rc = msc_fluid_suction_from_sums(liquid, gas, &ls, &gs, &suction_lat, err);
    msc_cluster_sums_free(&ls);
    msc_cluster_sums_free(&gs);
    if (rc) {
      msc_clusters_free(liquid);
      msc_clusters_free(gas);
      return -1;
    }
  } else {
    if (c->ops->fetch_field(c->backend, MSC_FIELD_PHI, c->phi, err)) return -1;
    if (c->ops->fetch_field(c->backend, MSC_FIELD_PRESSURE, c->pressure, err)) return -1;
    msc_cluster_grid grid;
    memset(&grid, 0, sizeof grid);
    for (int a = 0; a < 3; a++) {
      grid.n[a] = lat->n[a];
      grid.periodic[a] = lat->boundary[a] == MSC_BOUNDARY_PERIODIC;
    }
    grid.solid = c->solid;
    grid.solid_owner = c->owner;
    grid.n_grains = c->n_grains;
    if (msc_clusters_find(&grid, c->phi, true, liquid, err)) return -1;
    if (msc_clusters_find(&grid, c->phi, false, gas, err)) {
      msc_clusters_free(liquid);
      return -1;
    }
    if (msc_fluid_suction(&grid, c->phi, c->pressure, liquid, gas, &suction_lat, err)) return -1;
  }
  o->n_liquid_clusters = liquid->count;
  o->n_gas_clusters = gas->count;
  o->regime = msc_regime_classify(liquid, gas);
  c->have_clusters = true;
  o->suction = suction_lat * lat->pressure_scale_si;
  return 0;
}

static void observe_stress(msc_run_ctx *c) {
  msc_obs *o = &c->obs;
  for (int i = 0; i < 9; i++) o->stress_total[i] = o->stress_contact[i] = o->stress_capillary[i] = NAN;
  o->p_cap = NAN;
  o->chi = NAN;
  if (!c->dem || !c->plan.stress) return;
  /* DEM reports soil-mechanics stresses (compression positive); the results use the same convention, and
   * p_cap = -tr(sigma_cap)/3 is then positive when capillarity pulls the grains together
   * (docs/observables.md). */
  msc_dem_stress(c->dem, o->stress_total, o->stress_contact);
  for (int i = 0; i < 9; i++) o->stress_capillary[i] = o->stress_total[i] - o->stress_contact[i];
  o->p_cap = -(o->stress_capillary[0] + o->stress_capillary[4] + o->stress_capillary[8]) / 3.0;
  o->chi = (isfinite(o->suction) && o->suction != 0.0) ? o->p_cap / o->suction : NAN;
}

int msc_run_observe(msc_run_ctx *c, msc_error *err) {
  msc_obs *o = &c->obs;
  if (c->dem) {
    const double *pos = msc_dem_positions(c->dem);
    const double *vel = msc_dem_velocities(c->dem);
    memcpy(c->position_si, pos, sizeof(double) * 3 * (size_t)c->n_grains);
    memcpy(c->velocity_si, vel, sizeof(double) * 3 * (size_t)c->n_grains);
  }
  if (c->plan.lattice) {
    /* moving grains: the host clusters and suction read the solid map as it is now, not as it started (a
     * backend with cluster_sums reads its own) */
    if (c->plan.moving_solids && !c->ops->cluster_sums && msc_run_refresh_solid(c, err)) return -1;
    if (observe_fluid(c, err)) return -1;
  } else {
    memset(o, 0, sizeof *o);
    o->finite = true;
    o->suction = NAN;
    o->saturation = NAN;
    o->max_velocity = c->dem ? max_abs3(c->velocity_si, c->n_grains) : 0.0;
    o->kinetic_energy = c->dem ? msc_dem_kinetic_energy(c->dem) : 0.0;
  }
  o->grain_speed_max = 0.0;
  for (int g = 0; c->dem && g < c->n_grains; g++) {
    const double *v = c->velocity_si + 3 * g;
    o->grain_speed_max = fmax(o->grain_speed_max, sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
  }
  observe_stress(c);
  return 0;
}

int msc_run_emit_record(msc_run_ctx *c, msc_error *err) {
  const msc_obs *o = &c->obs;
  msc_record r;
  memset(&r, 0, sizeof r);
  r.seq = c->cur.seq;
  r.step = c->cur.step;
  r.time = c->cur.time_si;
  r.stage_index = c->cur.stage;
  snprintf(r.stage_name, sizeof r.stage_name, "%s",
           c->cur.stage < c->scene.n_stages ? c->scene.stages[c->cur.stage].name : "end");
  r.volume_liquid = o->volume_liquid;
  r.saturation = o->saturation;
  r.water_content = o->water_content;
  r.suction = o->suction;
  r.p_cap = o->p_cap;
  r.chi = o->chi;
  r.residual = c->cur.residual;
  r.max_velocity = o->max_velocity;
  r.mlups = c->mlups;
  r.n_grains = c->plan.grain_forces || c->dem ? c->n_grains : 0;
  r.radius = c->radius_si;
  r.position = c->position_si;
  r.velocity = c->velocity_si;
  r.force = c->force_si;
  r.force_suction = c->force_suction_si;
  r.force_tension = c->force_tension_si;
  r.torque = c->torque_si;
  memcpy(r.stress_total, o->stress_total, sizeof r.stress_total);
  memcpy(r.stress_contact, o->stress_contact, sizeof r.stress_contact);
  memcpy(r.stress_capillary, o->stress_capillary, sizeof r.stress_capillary);
  r.n_liquid_clusters = o->n_liquid_clusters;
  r.n_gas_clusters = o->n_gas_clusters;
  r.regime = o->regime;
  r.flags = o->finite ? 0u : MSC_RECORD_NONFINITE;
  if (c->have_clusters && c->plan.clusters) { /* io_stab: /clusters rows, unless record.clusters is false */
    r.liquid_clusters = &c->liquid_clusters;
    r.gas_clusters = &c->gas_clusters;
    r.cluster_cell_volume = c->lat.volume_scale_si;
  }
  if (msc_h5_append_record(c->h5, &r, err)) return -1;
  c->cur.seq++;
  if (c->opt->cb.on_record) c->opt->cb.on_record(c->opt->cb.user, &r);
  return 0;
}

int msc_run_emit_stage(msc_run_ctx *c, const char *name, msc_error *err) {
  const msc_obs *o = &c->obs;
  msc_stage_result s;
  memset(&s, 0, sizeof s);
  s.index = c->cur.stages_written;
  snprintf(s.name, sizeof s.name, "%s", name);
  s.step = c->cur.step;
  s.time = c->cur.time_si;
  s.volume_liquid = o->volume_liquid;
  s.saturation = o->saturation;
  s.suction = o->suction;
  s.regime = o->regime;
  s.n_grains = c->n_grains;
  s.force = c->force_si;
  s.force_suction = c->force_suction_si;
  s.force_tension = c->force_tension_si;
  s.torque = c->torque_si;
  if (msc_h5_append_stage(c->h5, &s, err)) return -1;
  c->cur.stages_written++;
  if (c->opt->cb.on_stage) c->opt->cb.on_stage(c->opt->cb.user, &s);
  return 0;
}

/* Fields in SI: phi as is, pressure in Pa, velocity in m/s, solid 0/1. */
int msc_run_emit_snapshot(msc_run_ctx *c, msc_error *err) {
  const msc_scene *s = &c->scene;
  const unsigned want = s->record.snapshot_fields ? s->record.snapshot_fields : MSC_FIELD_PHI;
  if (!c->plan.lattice) return 0;
  msc_snapshot snap;
  memset(&snap, 0, sizeof snap);
  snap.step = c->cur.step;
  snap.time = c->cur.time_si;
  for (int a = 0; a < 3; a++) {
    snap.n[a] = c->lat.n[a];
    snap.origin[a] = c->lat.origin[a];
  }
  snap.dx = c->lat.dx_si;
  if ((want & MSC_FIELD_PHI) && c->plan.phase_field) {
    if (c->ops->fetch_field(c->backend, MSC_FIELD_PHI, c->phi, err)) return -1;
    snap.phi = c->phi;
  }
  if (want & MSC_FIELD_PRESSURE) {
    if (c->ops->fetch_field(c->backend, MSC_FIELD_PRESSURE, c->pressure, err)) return -1;
    for (size_t i = 0; i < c->cells; i++) c->pressure[i] *= c->lat.pressure_scale_si;
    snap.pressure = c->pressure;
  }
  if (want & MSC_FIELD_VELOCITY) {
    if (c->ops->fetch_field(c->backend, MSC_FIELD_VELOCITY, c->velocity, err)) return -1;
    for (size_t i = 0; i < 3 * c->cells; i++) c->velocity[i] *= c->lat.velocity_scale_si;
    snap.velocity = c->velocity;
  }
  if (want & MSC_FIELD_SOLID) {
    /* with cluster_sums the records leave the host's map as it last was: fetched here when grains move */
    if (c->plan.moving_solids && c->ops->cluster_sums && msc_run_refresh_solid(c, err)) return -1;
    snap.solid = c->solid;
  }
  if (msc_h5_write_snapshot(c->h5, &snap, err)) return -1;
  c->cur.snapshots_written++;
  return 0;
}
