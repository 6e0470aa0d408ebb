/* Engine reports -> JSON (jansson), for `meniscus validate`, GET /v1/jobs/{id} and problem+json bodies.
 * Non-finite numbers (a NAN "unknown", an overflowed estimate) become null: JSON has no NaN, and
 * json_real refuses it. Every function returns a new reference, or NULL when out of memory. */
#ifndef MENISCUS_API_REPORT_JSON_H
#define MENISCUS_API_REPORT_JSON_H

#include <jansson.h>

#include "meniscus/error.h"
#include "meniscus/plan.h"
#include "meniscus/run.h"
#include "meniscus/units.h"
#include "meniscus_api/spec.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A number, or null when v is NaN or infinite. */
json_t *msc_json_number(double v);

/* {"n": [..], "dx_si": .., "dt_si": .., "tau_liquid": .., ..., "force_scale_si": ..} with lattice words as
 * strings ("D3Q19", "mrt", "periodic"). */
json_t *msc_lattice_params_to_json(const msc_lattice_params *lat);
/* {"ok": bool, "items": [{"quantity", "value", "relation", "limit", "ok", "note"}]} */
json_t *msc_stability_to_json(const msc_stability *st);
/* {"modules": {"lattice": bool, ...}, "q_hydro", "q_phase", "snapshot_fields": [..], "cells",
 *  "bytes_per_cell", "bytes_per_cell_cuda", "bytes_total", "dem_bytes"} */
json_t *msc_plan_to_json(const msc_plan *plan);
/* {"backend", "steps_estimate", "lattice": {...}, "stability": {...}, "plan": {...}} */
json_t *msc_run_report_to_json(const msc_run_report *report);

/* {"pointer": "/scene/grains/3/radius", "message": "must be > 0 (got -0.001)"}, the shape of the
 * entries of a problem+json "errors" list (server/spec_glue.c uses the same keys) */
json_t *msc_error_to_json(const msc_error *err);
/* [ {"pointer", "message"}, ... ]; an entry {"pointer": "", "message": "N more errors ..."} when some were
 * dropped */
json_t *msc_spec_errors_to_json(const msc_spec_errors *errs);

#ifdef __cplusplus
}
#endif
#endif
