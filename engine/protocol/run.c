/* msc_run_prepare / msc_run_execute (run.h): the data flow of DESIGN section 3 — scene -> units and stability
 * -> plan -> backend -> protocol loop -> results file. The run owns everything it allocates; nothing is
 * global. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "couple/water_init.h"
#include "meniscus/version.h"
#include "protocol/run_ctx.h"

double msc_wall_seconds(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void msc_run_log(msc_run_ctx *c, const char *fmt, ...) {
  if (!c->opt->cb.on_log) return;
  char line[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(line, sizeof line, fmt, ap);
  va_end(ap);
  c->opt->cb.on_log(c->opt->cb.user, line);
}

const char *msc_run_status_name(msc_run_status s) {
  switch (s) {
  case MSC_RUN_SUCCEEDED:
    return "succeeded";
  case MSC_RUN_FAILED:
    return "failed";
  case MSC_RUN_DIVERGED:
    return "diverged";
  case MSC_RUN_REFUSED:
    return "refused";
  case MSC_RUN_CANCELLED:
    return "cancelled";
  case MSC_RUN_SUSPENDED:
    return "suspended";
  }
  return "unknown";
}

/* Which backend a scene goes to: "cpu" or "cuda" (device auto takes a GPU when one is there). */
static int choose_backend(const msc_scene *scene, const msc_backend_ops **ops, char name[16],
                          msc_error *err) {
  const msc_backend_ops *cuda = msc_backend_cuda();
  msc_device_info dev;
  const bool have_gpu = cuda && msc_cuda_devices(&dev, 1) > 0;
  switch (scene->device.kind) {
  case MSC_DEVICE_CPU:
    *ops = &msc_backend_cpu;
    break;
  case MSC_DEVICE_CUDA:
    if (!cuda)
      return msc_error_set(err, "/device", "device \"cuda\" asked, but this build has no CUDA backend");
    if (!have_gpu) return msc_error_set(err, "/device", "device \"cuda\" asked, but no GPU is present");
    *ops = cuda;
    break;
  default:
    *ops = have_gpu ? cuda : &msc_backend_cpu;
    break;
  }
  snprintf(name, 16, "%s", (*ops)->name);
  return 0;
}

static long estimate_steps(const msc_scene *s, double dt_si) {
  long total = 0;
  for (int i = 0; i < s->n_stages; i++) {
    const msc_stage *st = &s->stages[i];
    const long cap = st->max_steps > 0 ? st->max_steps : s->numerics.max_steps_per_stage;
    long segs = 1;
    if (st->kind == MSC_STAGE_CONDENSE || st->kind == MSC_STAGE_EVAPORATE)
      segs = st->increments > 0 ? st->increments : 1;
    if (st->kind == MSC_STAGE_WETTING_PATH || st->kind == MSC_STAGE_DRYING_PATH) segs = st->n_saturations;
    if (st->kind == MSC_STAGE_RUN || st->kind == MSC_STAGE_HOLD) {
      if (st->steps > 0)
        total += st->steps;
      else if (!isnan(st->duration) && dt_si > 0)
        total += (long)ceil(st->duration / dt_si);
    } else {
      total += segs * cap;
    }
  }
  return total;
}

/* Dry scenes have no lattice: the DEM step sets the clock. */
static int derive_dry(const msc_scene *scene, msc_lattice_params *lat, msc_stability *stab, msc_error *err) {
  memset(lat, 0, sizeof *lat);
  memset(stab, 0, sizeof *stab);
  stab->ok = true;
  for (int a = 0; a < 3; a++) {
    lat->origin[a] = scene->origin[a];
    lat->boundary[a] = scene->boundary[a];
  }
  (void)err;
  return 0;
}

/* Free grains in a fluid: the DEM sub-cycles per lattice step go into the stability report, so `validate` and
 * the daemon's submit refuse a stiff spec before it runs (docs/stability.md). A generated packing is not
 * known yet here; its check happens when the run starts. */
static void check_dem_clock(const msc_scene *scene, msc_run_report *r) {
  if (!r->plan.dem || !r->plan.lattice || scene->n_grains == 0) return;
  msc_dem *dem = NULL;
  msc_error ignored;
  if (msc_dem_create(scene, &dem, &ignored)) return; /* the run reports DEM set-up errors itself */
  const double critical_s = msc_dem_critical_step(dem);
  const double needed = ceil(r->lattice.dt_si / (MSC_DEM_SAFETY * critical_s));
  char note[160];
  snprintf(note, sizeof note, "DEM steps per lattice step (lattice dt %.3g s, DEM critical step %.3g s)",
           r->lattice.dt_si, critical_s);
  msc_stability_add(&r->stability, "dem_substeps", needed, "<=", MSC_MAX_DEM_SUBSTEPS, note);
  msc_dem_destroy(dem);
}

int msc_run_prepare(const msc_scene *scene, msc_run_report *report, msc_error *err) {
  memset(report, 0, sizeof *report);
  if (msc_scene_validate(scene, err)) return -1;
  if (scene->n_fluids == 0) {
    if (derive_dry(scene, &report->lattice, &report->stability, err)) return -1;
  } else if (msc_units_derive(scene, &report->lattice, &report->stability, err)) {
    return -1;
  }
  if (msc_plan_make(scene, &report->lattice, &report->plan, err)) return -1;
  const msc_backend_ops *ops = NULL;
  if (scene->n_fluids > 0) {
    if (choose_backend(scene, &ops, report->backend, err)) return -1;
  } else {
    snprintf(report->backend, sizeof report->backend, "cpu");
  }
  check_dem_clock(scene, report);
  report->steps_estimate = estimate_steps(scene, report->lattice.dt_si);
  report->saturation_known =
      msc_scene_saturation_box(scene, &report->saturation_rule, report->saturation_lo, report->saturation_hi);
  if (report->saturation_known && report->plan.lattice)
    msc_run_sample_cells(scene, &report->lattice, NULL, report->saturation_cells_lo,
                         report->saturation_cells_hi);
  return 0;
}

static void *alloc_or_fail(size_t n, size_t size, bool *failed) {
  if (n == 0) return NULL;
  void *p = calloc(n, size);
  if (!p) *failed = true;
  return p;
}

static int allocate_buffers(msc_run_ctx *c, msc_error *err) {
  bool failed = false;
  const size_t ng3 = 3 * (size_t)c->n_grains;
  c->radius_si = alloc_or_fail((size_t)c->n_grains, sizeof(double), &failed);
  c->position_si = alloc_or_fail(ng3, sizeof(double), &failed);
  c->velocity_si = alloc_or_fail(ng3, sizeof(double), &failed);
  c->force_lat = alloc_or_fail(ng3, sizeof(double), &failed);
  c->force_p_lat = alloc_or_fail(ng3, sizeof(double), &failed);
  c->force_v_lat = alloc_or_fail(ng3, sizeof(double), &failed);
  c->torque_lat = alloc_or_fail(ng3, sizeof(double), &failed);
  c->force_si = alloc_or_fail(ng3, sizeof(double), &failed);
  c->force_suction_si = alloc_or_fail(ng3, sizeof(double), &failed);
  c->force_tension_si = alloc_or_fail(ng3, sizeof(double), &failed);
  c->torque_si = alloc_or_fail(ng3, sizeof(double), &failed);
  c->prev_force_si = alloc_or_fail(ng3, sizeof(double), &failed);
  c->wall_removed = alloc_or_fail((size_t)c->scene.n_walls, sizeof(bool), &failed);
  if (c->plan.lattice) {
    c->cells = (size_t)c->lat.n[0] * (size_t)c->lat.n[1] * (size_t)c->lat.n[2];
    c->pressure = alloc_or_fail(c->cells, sizeof(double), &failed);
    c->solid = alloc_or_fail(c->cells, sizeof(uint8_t), &failed);
    c->owner = alloc_or_fail(c->cells, sizeof(int32_t), &failed);
    c->solid_d = alloc_or_fail(c->cells, sizeof(double), &failed);
    if (c->plan.phase_field) c->phi = alloc_or_fail(c->cells, sizeof(double), &failed);
    if (c->scene.record.snapshot_fields & MSC_FIELD_VELOCITY)
      c->velocity = alloc_or_fail(3 * c->cells, sizeof(double), &failed);
  }
  if (failed) return msc_error_set(err, "", "out of host memory for the run's buffers");
  for (int g = 0; g < c->n_grains; g++) {
    c->radius_si[g] = c->scene.grains[g].radius;
    for (int a = 0; a < 3; a++) {
      c->position_si[3 * g + a] = c->scene.grains[g].center[a];
      c->velocity_si[3 * g + a] = c->scene.grains[g].velocity[a];
    }
  }
  return 0;
}

/* Solid map on the host (for clusters) from the backend's own map, so both agree cell by cell. */
int msc_run_refresh_solid(msc_run_ctx *c, msc_error *err) {
  if (!c->plan.lattice) return 0;
  if (c->plan.solids) {
    if (c->ops->fetch_field(c->backend, MSC_FIELD_SOLID, c->solid_d, err)) return -1;
    for (size_t i = 0; i < c->cells; i++) c->solid[i] = c->solid_d[i] != 0.0;
  } else {
    memset(c->solid, 0, c->cells);
  }
  msc_run_owner_map(c);
  return 0;
}

static int start_lattice(msc_run_ctx *c, msc_error *err) {
  /* "cuda" or "auto" without an index (index -1) means the first device; the CPU backend ignores it */
  int device_index = c->opt->device_index >= 0 ? c->opt->device_index : c->scene.device.index;
  if (device_index < 0) device_index = 0;
  if (c->ops->create(&c->lat, &c->plan, device_index, &c->backend, err)) return -1;
  if (msc_run_build_solids(c, err)) return -1;
  /* also without a solid map: set_solids carries the contact angles of wall domain faces (plan.wetting) */
  if ((c->plan.solids || c->plan.wetting) && c->ops->set_solids(c->backend, &c->solids, err)) return -1;
  if (msc_run_refresh_solid(c, err)) return -1;
  double *phi0 = NULL;
  if (c->plan.phase_field) {
    phi0 = malloc(c->cells * sizeof *phi0);
    if (!phi0) return msc_error_set(err, "", "out of memory for the initial phase field");
    if (msc_water_init_phi(&c->scene, &c->lat, phi0, err)) {
      free(phi0);
      return -1;
    }
    for (size_t i = 0; i < c->cells; i++)
      if (c->solid[i]) phi0[i] = 0.0;
  }
  int rc = c->ops->init_fields(c->backend, phi0, NULL, err);
  free(phi0);
  return rc;
}

static int lattice_json(const msc_run_ctx *c, char *buf, size_t n) {
  const msc_lattice_params *l = &c->lat;
  return snprintf(buf, n,
                  "{\"n\":[%d,%d,%d],\"dx_si\":%.17g,\"dt_si\":%.17g,\"rho_liquid_lat\":%.17g,"
                  "\"rho_gas_lat\":%.17g,\"tau_liquid\":%.17g,\"tau_gas\":%.17g,\"tau_phase\":%.17g,"
                  "\"sigma_lat\":%.17g,\"width_lat\":%.17g,\"mobility_lat\":%.17g,\"force_scale_si\":%.17g,"
                  "\"pressure_scale_si\":%.17g,\"velocity_scale_si\":%.17g,\"volume_scale_si\":%.17g,"
                  "\"dem_substeps\":%d}",
                  l->n[0], l->n[1], l->n[2], l->dx_si, l->dt_si, l->rho_liquid_lat, l->rho_gas_lat,
                  l->tau_liquid, l->tau_gas, l->tau_phase, l->sigma_lat, l->width_lat, l->mobility_lat,
                  l->force_scale_si, l->pressure_scale_si, l->velocity_scale_si, l->volume_scale_si,
                  c->dem_substeps);
}

static void stability_text(const msc_stability *s, char *buf, size_t n) {
  size_t used = 0;
  buf[0] = '\0';
  for (int i = 0; i < s->n_items && used < n; i++) {
    const msc_stability_item *it = &s->items[i];
    used += (size_t)snprintf(buf + used, n - used, "%-24s %12.5g %3s %-12.5g %s %s\n", it->quantity,
                             it->value, it->relation, it->limit, it->ok ? "ok" : "REFUSED", it->note);
  }
}

static int open_results(msc_run_ctx *c, msc_error *err) {
  char lattice[2048], plan[4096], stab[8192];
  lattice_json(c, lattice, sizeof lattice);
  msc_plan_describe(&c->plan, plan, sizeof plan);
  stability_text(&c->stability, stab, sizeof stab);
  msc_h5_meta meta;
  memset(&meta, 0, sizeof meta);
  meta.spec_json = c->scene.spec_json ? c->scene.spec_json : "{}";
  meta.lattice_json = lattice;
  meta.plan_text = plan;
  meta.stability_text = stab;
  meta.version = MSC_VERSION;
  meta.commit = MSC_GIT_COMMIT;
  meta.device = c->device_name;
  meta.n_grains = c->n_grains;
  meta.grain_radius = c->radius_si;
  for (int a = 0; a < 3; a++) {
    meta.grid[a] = c->plan.lattice ? c->lat.n[a] : 0;
    meta.origin[a] = c->lat.origin[a];
  }
  meta.dx = c->lat.dx_si;
  double cell_lo[3], cell_hi[3];
  msc_region_rule rule;
  if (c->plan.lattice && msc_run_sample_cells(&c->scene, &c->lat, &rule, cell_lo, cell_hi)) {
    meta.saturation_rule = msc_region_rule_name(rule);
    for (int a = 0; a < 3; a++) {
      meta.saturation_lo[a] = c->lat.origin[a] + cell_lo[a] * c->lat.dx_si;
      meta.saturation_hi[a] = c->lat.origin[a] + cell_hi[a] * c->lat.dx_si;
    }
    meta.saturation_cells = msc_run_sample_volume_cells(cell_lo, cell_hi);
    msc_run_log(
        c,
        "saturation region (%s): [%.9g, %.9g] x [%.9g, %.9g] x [%.9g, %.9g] m, %.6g cells of volume; pore "
        "volume %.9g m^3 (box minus grains)",
        meta.saturation_rule, meta.saturation_lo[0], meta.saturation_hi[0], meta.saturation_lo[1],
        meta.saturation_hi[1], meta.saturation_lo[2], meta.saturation_hi[2], meta.saturation_cells,
        msc_scene_sample_pore_volume(&c->scene));
  }
  return msc_h5_open(c->opt->result_path, &meta, c->opt->resume, c->cur.seq, c->cur.stages_written,
                     c->cur.snapshots_written, &c->h5, err);
}

static void destroy_ctx(msc_run_ctx *c) {
  if (c->backend) c->ops->destroy(c->backend);
  if (c->dem) msc_dem_destroy(c->dem);
  free(c->spheres);
  free(c->planes);
  free(c->phi);
  free(c->pressure);
  free(c->velocity);
  free(c->solid_d);
  free(c->solid);
  free(c->owner);
  free(c->radius_si);
  free(c->position_si);
  free(c->velocity_si);
  free(c->force_lat);
  free(c->force_p_lat);
  free(c->force_v_lat);
  free(c->torque_lat);
  free(c->force_si);
  free(c->force_suction_si);
  free(c->force_tension_si);
  free(c->torque_si);
  free(c->prev_force_si);
  free(c->wall_removed);
  msc_clusters_free(&c->liquid_clusters); /* io_stab: kept for /clusters */
  msc_clusters_free(&c->gas_clusters);
  msc_scene_free(&c->scene);
}

/* Fills in what generators add to the scene (packing, droplets at contacts) before units are derived. */
static int complete_scene(msc_run_ctx *c, msc_error *err) {
  msc_scene *s = &c->scene;
  if (s->packing.enabled && s->n_grains == 0) {
    msc_run_log(c, "generating a packing of %d grains", s->packing.count);
    if (msc_packing_generate(s, err)) return -1;
  }
  if (s->seed_at_contacts.enabled) {
    msc_bridge *seeded = NULL;
    int n_seeded = 0;
    if (msc_dem_seed_at_contacts(s, &seeded, &n_seeded, err)) return -1;
    msc_bridge *all = realloc(s->bridges, sizeof *all * (size_t)(s->n_bridges + n_seeded));
    if (!all && s->n_bridges + n_seeded > 0) {
      free(seeded);
      return msc_error_set(err, "", "out of memory for %d seeded bridges", n_seeded);
    }
    if (n_seeded > 0) memcpy(all + s->n_bridges, seeded, sizeof *all * (size_t)n_seeded);
    s->bridges = all;
    s->n_bridges += n_seeded;
    free(seeded);
    msc_run_log(c, "seeded %d liquid bridges at contacts", n_seeded);
  }
  return 0;
}

static int execute(msc_run_ctx *c, msc_run_status *status, msc_error *err) {
  *status = MSC_RUN_FAILED;
  if (msc_scene_validate(&c->scene, err)) {
    *status = MSC_RUN_REFUSED;
    return -1;
  }
  if (complete_scene(c, err)) return -1;
  msc_run_report report;
  if (msc_run_prepare(&c->scene, &report, err)) {
    *status = MSC_RUN_REFUSED;
    return -1;
  }
  c->lat = report.lattice;
  c->stability = report.stability;
  c->plan = report.plan;
  c->n_grains = c->scene.n_grains;
  c->window = c->scene.record.every_steps > 0 ? c->scene.record.every_steps : 200;
  if (msc_stability_check(&c->stability, err)) {
    *status = MSC_RUN_REFUSED;
    return -1;
  }
  if (c->plan.lattice && c->opt->backend) { /* added (mpi, issue 10): a caller's backend */
    c->ops = c->opt->backend;
    snprintf(c->device_name, sizeof c->device_name, "%s", c->ops->name);
  } else if (c->plan.lattice) {
    if (choose_backend(&c->scene, &c->ops, c->device_name, err)) return -1;
  } else {
    snprintf(c->device_name, sizeof c->device_name, "cpu");
  }
  if (allocate_buffers(c, err)) return -1;
  if (c->plan.dem) {
    if (msc_dem_create(&c->scene, &c->dem, err)) return -1;
    if (msc_run_plan_dem_clock(c, err)) {
      *status = MSC_RUN_REFUSED;
      return -1;
    }
  } else {
    c->dt_si = c->lat.dt_si;
    c->dem_substeps = 0;
  }
  if (c->plan.lattice && start_lattice(c, err)) return -1;
  /* a backend over ranks divides the DEM's grains among them (docs/scale-out.md section 4) */
  if (c->dem && c->plan.lattice && c->ops->attach_dem && c->ops->attach_dem(c->backend, c->dem, err))
    return -1;
  c->cur.magic = MSC_CURSOR_MAGIC;
  c->cur.prev_suction = NAN;
  c->cur.prev_n_bodies = -1;
  /* the observation is not part of the checkpoint but the next stage's start reads it (the liquid volume a
   * condense/evaporate step changes from): take it again from the restored state, as it was at the stop */
  if (c->opt->resume && (msc_run_restore(c, err) || msc_run_observe(c, err))) return -1;
  if (open_results(c, err)) return -1;
  if (msc_h5_set_outcome(c->h5, "running", "", err)) goto close;
  c->wall_start = c->wall_last_checkpoint = msc_wall_seconds();
  msc_run_log(c, "run on %s: %d x %d x %d cells, %d grains, %d stages, dt %.3g s%s", c->device_name,
              c->lat.n[0], c->lat.n[1], c->lat.n[2], c->n_grains, c->scene.n_stages, c->dt_si,
              c->opt->resume ? " (resumed)" : "");
  if (!c->opt->resume) {
    if (msc_run_observe(c, err)) goto close;
    c->cur.residual = NAN;
    if (msc_run_emit_record(c, err)) goto close;
  }
  int rc = msc_run_stages(c, status, err);
  msc_error close_err;
  msc_error_clear(&close_err);
  /* how the run ended, in the file itself (a reader of a results file sees a failed or suspended run) */
  if (rc != 0 && *status == MSC_RUN_SUCCEEDED) *status = MSC_RUN_FAILED;
  if (msc_h5_set_outcome(c->h5, msc_run_status_name(*status),
                         *status == MSC_RUN_SUCCEEDED ? "" : err->message, &close_err) &&
      rc == 0) {
    *err = close_err;
    *status = MSC_RUN_FAILED;
    rc = -1;
  }
  msc_error_clear(&close_err);
  if (msc_h5_close(c->h5, &close_err) && rc == 0) {
    *err = close_err;
    *status = MSC_RUN_FAILED;
    rc = -1;
  }
  c->h5 = NULL;
  return rc;
close : {
  msc_error ignored;
  msc_h5_set_outcome(c->h5, "failed", err->message, &ignored); /* best effort: the file may be what failed */
  msc_h5_close(c->h5, &ignored);
  c->h5 = NULL;
  return -1;
}
}

int msc_run_execute(const msc_scene *scene, const msc_run_options *opt, msc_run_status *status,
                    msc_error *err) {
  msc_run_status local_status = MSC_RUN_FAILED;
  if (!status) status = &local_status;
  *status = MSC_RUN_FAILED;
  if (!opt || !opt->result_path) return msc_error_set(err, "", "no result path given");
  msc_run_ctx *c = calloc(1, sizeof *c);
  if (!c) return msc_error_set(err, "", "out of memory for the run");
  c->opt = opt;
  if (msc_scene_copy(&c->scene, scene, err)) {
    free(c);
    return -1;
  }
#ifdef _OPENMP
  if (opt->threads > 0) omp_set_num_threads(opt->threads);
#endif
  int rc = execute(c, status, err);
  destroy_ctx(c);
  free(c);
  (void)rc; /* how the run ended is in *status, why in err: the call itself worked */
  return 0;
}
