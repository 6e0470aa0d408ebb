/* Engine reports -> JSON. Builders collect failures in one flag instead of checking every call, then give
 * back NULL for the whole object: a half-built report is worse than none. */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "meniscus_api/report_json.h"

json_t *msc_json_number(double v) {
  return isfinite(v) ? json_real(v) : json_null();
}

/* Sets key to value (stealing it); records a failure when either is NULL or the insertion fails. */
static void put(json_t *obj, const char *key, json_t *value, bool *ok) {
  if (!obj || !value || json_object_set_new(obj, key, value) != 0) *ok = false;
}

static void append(json_t *arr, json_t *value, bool *ok) {
  if (!arr || !value || json_array_append_new(arr, value) != 0) *ok = false;
}

static json_t *finish(json_t *obj, bool ok) {
  if (ok) return obj;
  json_decref(obj);
  return NULL;
}

static json_t *vec3_number(const double v[3], bool *ok) {
  json_t *a = json_array();
  for (int i = 0; i < 3; i++) append(a, msc_json_number(v[i]), ok);
  return a;
}

static const char *lattice_word(msc_lattice_kind k) {
  switch (k) {
  case MSC_LATTICE_D3Q19:
    return "D3Q19";
  case MSC_LATTICE_D3Q27:
    return "D3Q27";
  case MSC_LATTICE_D3Q7:
    return "D3Q7";
  case MSC_LATTICE_D3Q15:
    return "D3Q15";
  }
  return "unknown";
}

json_t *msc_lattice_params_to_json(const msc_lattice_params *lat) {
  if (!lat) return json_null();
  bool ok = true;
  json_t *o = json_object();
  json_t *n = json_array(), *b = json_array();
  for (int i = 0; i < 3; i++) {
    append(n, json_integer(lat->n[i]), &ok);
    append(b, json_string(lat->boundary[i] == MSC_BOUNDARY_WALL ? "wall" : "periodic"), &ok);
  }
  put(o, "n", n, &ok);
  put(o, "origin", vec3_number(lat->origin, &ok), &ok);
  put(o, "boundary", b, &ok);
  put(o, "dx_si", msc_json_number(lat->dx_si), &ok);
  put(o, "dt_si", msc_json_number(lat->dt_si), &ok);
  put(o, "n_fluids", json_integer(lat->n_fluids), &ok);
  put(o, "rho_liquid_lat", msc_json_number(lat->rho_liquid_lat), &ok);
  put(o, "rho_gas_lat", msc_json_number(lat->rho_gas_lat), &ok);
  put(o, "tau_liquid", msc_json_number(lat->tau_liquid), &ok);
  put(o, "tau_gas", msc_json_number(lat->tau_gas), &ok);
  put(o, "nu_liquid_lat", msc_json_number(lat->nu_liquid_lat), &ok);
  put(o, "nu_gas_lat", msc_json_number(lat->nu_gas_lat), &ok);
  put(o, "sigma_lat", msc_json_number(lat->sigma_lat), &ok);
  put(o, "width_lat", msc_json_number(lat->width_lat), &ok);
  put(o, "mobility_lat", msc_json_number(lat->mobility_lat), &ok);
  put(o, "tau_phase", msc_json_number(lat->tau_phase), &ok);
  put(o, "beta_lat", msc_json_number(lat->beta_lat), &ok);
  put(o, "kappa_lat", msc_json_number(lat->kappa_lat), &ok);
  put(o, "gravity_lat", vec3_number(lat->gravity_lat, &ok), &ok);
  put(o, "lattice", json_string(lattice_word(lat->lattice)), &ok);
  put(o, "phase_lattice", json_string(lattice_word(lat->phase_lattice)), &ok);
  put(o, "collision", json_string(lat->collision == MSC_COLLISION_BGK ? "bgk" : "mrt"), &ok);
  put(o, "interface_force", json_string(lat->density_link_force ? "link" : "standard"), &ok);
  put(o, "viscosity_interpolation",
      json_string(lat->viscosity_interpolation == MSC_VISC_HARMONIC ? "harmonic" : "linear"), &ok);
  put(o, "force_scale_si", msc_json_number(lat->force_scale_si), &ok);
  put(o, "pressure_scale_si", msc_json_number(lat->pressure_scale_si), &ok);
  put(o, "velocity_scale_si", msc_json_number(lat->velocity_scale_si), &ok);
  put(o, "volume_scale_si", msc_json_number(lat->volume_scale_si), &ok);
  put(o, "mass_scale_si", msc_json_number(lat->mass_scale_si), &ok);
  return finish(o, ok);
}

json_t *msc_stability_to_json(const msc_stability *st) {
  if (!st) return json_null();
  bool ok = true;
  json_t *o = json_object();
  json_t *items = json_array();
  int n = st->n_items < 0 ? 0 : (st->n_items > MSC_STABILITY_MAX ? MSC_STABILITY_MAX : st->n_items);
  for (int i = 0; i < n; i++) {
    const msc_stability_item *it = &st->items[i];
    json_t *e = json_object();
    /* the fixed-size strings may be unterminated if a writer filled them to the brim: bound them */
    put(e, "quantity", json_stringn_nocheck(it->quantity, strnlen(it->quantity, sizeof it->quantity)), &ok);
    put(e, "value", msc_json_number(it->value), &ok);
    put(e, "relation", json_stringn_nocheck(it->relation, strnlen(it->relation, sizeof it->relation)), &ok);
    put(e, "limit", msc_json_number(it->limit), &ok);
    put(e, "ok", json_boolean(it->ok), &ok);
    put(e, "note", json_stringn_nocheck(it->note, strnlen(it->note, sizeof it->note)), &ok);
    append(items, e, &ok);
  }
  put(o, "ok", json_boolean(st->ok), &ok);
  put(o, "items", items, &ok);
  return finish(o, ok);
}

json_t *msc_plan_to_json(const msc_plan *p) {
  if (!p) return json_null();
  bool ok = true;
  json_t *o = json_object();
  json_t *m = json_object();
  put(m, "lattice", json_boolean(p->lattice), &ok);
  put(m, "phase_field", json_boolean(p->phase_field), &ok);
  put(m, "solids", json_boolean(p->solids), &ok);
  put(m, "wetting", json_boolean(p->wetting), &ok);
  put(m, "moving_solids", json_boolean(p->moving_solids), &ok);
  put(m, "grain_forces", json_boolean(p->grain_forces), &ok);
  put(m, "dem", json_boolean(p->dem), &ok);
  put(m, "coupling", json_boolean(p->coupling), &ok);
  put(m, "volume_change", json_boolean(p->volume_change), &ok);
  put(m, "body_force", json_boolean(p->body_force), &ok);
  put(m, "clusters", json_boolean(p->clusters), &ok);
  put(m, "stress", json_boolean(p->stress), &ok);
  put(o, "modules", m, &ok);
  json_t *f = json_array();
  static const struct {
    unsigned bit;
    const char *name;
  } fields[] = {{MSC_FIELD_PHI, "phi"},
                {MSC_FIELD_PRESSURE, "pressure"},
                {MSC_FIELD_VELOCITY, "velocity"},
                {MSC_FIELD_SOLID, "solid"}};
  for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++)
    if (p->snapshot_fields & fields[i].bit) append(f, json_string(fields[i].name), &ok);
  put(o, "snapshot_fields", f, &ok);
  put(o, "q_hydro", json_integer(p->q_hydro), &ok);
  put(o, "q_phase", json_integer(p->q_phase), &ok);
  put(o, "cells", json_integer((json_int_t)p->cells), &ok);
  put(o, "bytes_per_cell", json_integer((json_int_t)p->bytes_per_cell), &ok);
  put(o, "bytes_per_cell_cuda", json_integer((json_int_t)p->bytes_per_cell_cuda), &ok);
  put(o, "bytes_total", json_integer((json_int_t)p->bytes_total), &ok);
  put(o, "dem_bytes", json_integer((json_int_t)p->dem_bytes), &ok);
  return finish(o, ok);
}

json_t *msc_run_report_to_json(const msc_run_report *r) {
  if (!r) return json_null();
  bool ok = true;
  json_t *o = json_object();
  put(o, "backend", json_stringn_nocheck(r->backend, strnlen(r->backend, sizeof r->backend)), &ok);
  put(o, "steps_estimate", json_integer(r->steps_estimate), &ok);
  put(o, "lattice", msc_lattice_params_to_json(&r->lattice), &ok);
  put(o, "stability", msc_stability_to_json(&r->stability), &ok);
  put(o, "plan", msc_plan_to_json(&r->plan), &ok);
  /* the sample region of S_r and theta_w (docs/observables.md); lo, hi null until a packing is generated */
  json_t *sr = json_object();
  put(sr, "rule", json_string(msc_region_rule_name(r->saturation_rule)), &ok);
  const bool cells = r->saturation_known && r->plan.lattice;
  put(sr, "lo", r->saturation_known ? vec3_number(r->saturation_lo, &ok) : json_null(), &ok);
  put(sr, "hi", r->saturation_known ? vec3_number(r->saturation_hi, &ok) : json_null(), &ok);
  put(sr, "cells_lo", cells ? vec3_number(r->saturation_cells_lo, &ok) : json_null(), &ok);
  put(sr, "cells_hi", cells ? vec3_number(r->saturation_cells_hi, &ok) : json_null(), &ok);
  put(o, "saturation_region", finish(sr, ok), &ok);
  return finish(o, ok);
}

json_t *msc_error_to_json(const msc_error *err) {
  if (!err) return json_null();
  bool ok = true;
  json_t *o = json_object();
  /* messages quote user text (a key, a word): json_stringn validates UTF-8 and the pointer may hold any
   * key; fall back to a placeholder rather than losing the whole error */
  json_t *p = json_stringn(err->path, strnlen(err->path, sizeof err->path));
  json_t *d = json_stringn(err->message, strnlen(err->message, sizeof err->message));
  put(o, "pointer", p ? p : json_string("(not valid UTF-8)"), &ok);
  put(o, "message", d ? d : json_string("(message not valid UTF-8)"), &ok);
  return finish(o, ok);
}

json_t *msc_spec_errors_to_json(const msc_spec_errors *errs) {
  bool ok = true;
  json_t *a = json_array();
  if (!errs) return a;
  for (int i = 0; i < errs->count && i < MSC_SPEC_MAX_ERRORS; i++)
    append(a, msc_error_to_json(&errs->items[i]), &ok);
  if (errs->dropped > 0) {
    char msg[96];
    snprintf(msg, sizeof msg, "%d more errors not listed", errs->dropped);
    json_t *e = json_object();
    put(e, "pointer", json_string(""), &ok);
    put(e, "message", json_string(msg), &ok);
    append(a, e, &ok);
  }
  return finish(a, ok);
}
