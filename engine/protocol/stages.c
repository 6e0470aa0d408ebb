/* The stage machine (docs/protocol.md): each stage is a list of segments; a segment is an optional action
 * (a volume increment, removing walls) followed by relaxation, either for a fixed number of steps or until
 * equilibrium. Observations, records and the convergence check happen once per window. The cursor is plain
 * data, so a checkpoint taken at a window boundary resumes bit-identically. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "protocol/run_ctx.h"

/* Runaway guards (docs/stability.md): beyond these the lattice solution is meaningless. */
#define MSC_PHI_LOW (-0.1)
#define MSC_PHI_HIGH 1.1
/* Equilibrium (docs/protocol.md): the residual is a relative change per MSC_RESIDUAL_REF_STEPS steps (the
 * default record window), whatever record.every_steps is, so how often one records does not decide whether a
 * stage reaches equilibrium (docs/stability.md, Owed 13); it must stay below the tolerance MSC_CALM_WINDOWS
 * windows in a row. */
#define MSC_RESIDUAL_REF_STEPS 200.0
#define MSC_CALM_WINDOWS 2 /* consecutive windows below tolerance that count as equilibrium */
/* and the flow below this capillary number mu_l u_rms / sigma (two fluids; flow_capillary_number) */
#define MSC_EQUILIBRIUM_CA_MAX 0.05
/* Steps of relaxation between the pieces of a volume increment that moves the interface by more than
 * MSC_VOLUME_SHIFT_MAX cells (docs/protocol.md, docs/stability.md item 21): the profile and the contact lines
 * settle over ~W^2 / M steps, and the interface then moves at most 1 cell per 100 steps. */
#define MSC_VOLUME_PIECE_STEPS 100

static int n_segments(const msc_stage *st) {
  switch (st->kind) {
  case MSC_STAGE_CONDENSE:
  case MSC_STAGE_EVAPORATE:
    return st->increments > 0 ? st->increments : 1;
  case MSC_STAGE_WETTING_PATH:
  case MSC_STAGE_DRYING_PATH:
    return st->n_saturations > 0 ? st->n_saturations : 1;
  default:
    return 1;
  }
}

static bool relaxes_to_equilibrium(const msc_stage *st) {
  return st->kind != MSC_STAGE_RUN && st->kind != MSC_STAGE_HOLD;
}

static long fixed_steps(const msc_run_ctx *c, const msc_stage *st) {
  if (st->steps > 0) return st->steps;
  if (!isnan(st->duration)) {
    const double n = ceil(st->duration / c->dt_si);
    return n < 1 ? 1 : (long)n;
  }
  return c->window;
}

static double stage_tolerance(const msc_run_ctx *c, const msc_stage *st) {
  return isnan(st->tolerance) ? c->scene.numerics.equilibrium_tolerance : st->tolerance;
}

static long stage_max_steps(const msc_run_ctx *c, const msc_stage *st) {
  return st->max_steps > 0 ? st->max_steps : c->scene.numerics.max_steps_per_stage;
}

static int apply_volume_piece(msc_run_ctx *c, msc_error *err);

/* Advances the main loop by n steps: lattice steps (with DEM sub-steps and a solid-map update per step when
 * grains move) or DEM steps for a dry scene, and the pieces of a volume increment as they fall due. Polls
 * the caller for cancellation every few steps. */
static int advance(msc_run_ctx *c, long n, bool *cancelled, msc_error *err) {
  const long poll_every = 16;
  for (long done = 0; done < n;) {
    long chunk = n - done < poll_every ? n - done : poll_every;
    if (c->cur.volume_pending_lat != 0.0) { /* the next piece of a volume increment, when it is due */
      if (c->cur.volume_piece_steps >= MSC_VOLUME_PIECE_STEPS && apply_volume_piece(c, err)) return -1;
      const long to_piece = MSC_VOLUME_PIECE_STEPS - c->cur.volume_piece_steps;
      if (c->cur.volume_pending_lat != 0.0 && to_piece > 0 && to_piece < chunk) chunk = to_piece;
    }
    if (c->plan.lattice && !c->plan.coupling) {
      if (c->ops->step(c->backend, chunk, err)) return -1;
      if (c->dem && msc_dem_advance_dry(c, chunk, err)) return -1;
    } else if (c->plan.lattice) {
      for (long s = 0; s < chunk; s++) {
        if (c->ops->step(c->backend, 1, err)) return -1;
        if (msc_run_couple_step(c, err)) return -1;
      }
    } else {
      if (msc_dem_advance_dry(c, chunk, err)) return -1;
    }
    done += chunk;
    c->cur.step += chunk;
    c->cur.segment_steps += chunk;
    c->cur.volume_piece_steps += chunk;
    c->cur.time_si += (double)chunk * c->dt_si;
    if (c->opt->cb.control && c->opt->cb.control(c->opt->cb.user) == MSC_CONTROL_CANCEL) {
      *cancelled = true;
      return 0;
    }
  }
  return 0;
}

/* The liquid clusters of at least W^3 cells (smaller ones are beads without a liquid core, stability
 * report liquid_volume_w3): how many, and the volumes (cells) of the MSC_RESIDUAL_BODIES largest into
 * out[], largest first, zeros after (kept sorted by insertion: no allocation); -1 without clusters. */
static int liquid_bodies(const msc_run_ctx *c, double *out) {
  for (int i = 0; i < MSC_RESIDUAL_BODIES; i++) out[i] = 0.0;
  if (!c->have_clusters) return -1;
  const msc_clusters *lc = &c->liquid_clusters;
  const double w3 = c->lat.width_lat * c->lat.width_lat * c->lat.width_lat;
  int n = 0;
  for (int i = 0; i < lc->count; i++) {
    const double v = lc->volume[i];
    if (v < w3) continue;
    n++;
    int k = MSC_RESIDUAL_BODIES - 1;
    if (v <= out[k]) continue;
    for (; k > 0 && out[k - 1] < v; k--) out[k] = out[k - 1];
    out[k] = v;
  }
  return n;
}

/* Change of the liquid bodies (now: n bodies, volumes from liquid_bodies) since the last window: the sum of
 * |V_i - V_i,prev| over the largest bodies (matched by rank of size) relative to their total (floor
 * 10^-3 R_min^3); 1 when their number changed. */
static double bodies_change(const msc_run_ctx *c, int n, const double *now, double r_min_si) {
  if (n < 0 || c->cur.prev_n_bodies < 0) return 0.0;
  if (n != c->cur.prev_n_bodies) return 1.0;
  const double r_min = r_min_si / c->lat.dx_si;
  double change = 0.0, total = 0.0;
  for (int i = 0; i < MSC_RESIDUAL_BODIES; i++) {
    change += fabs(now[i] - c->cur.prev_body_volume[i]);
    total += now[i];
  }
  return change / fmax(total, 1e-3 * r_min * r_min * r_min);
}

/* The terms of a two-fluid residual, each per MSC_RESIDUAL_REF_STEPS steps (0 where a term does not apply):
 * a stage that fails at its step limit names them, so the user sees what still moves (docs/protocol.md). */
typedef struct residual_terms {
  double force, suction, bodies;
} residual_terms;

/* Relative change of the observables since the last window, per MSC_RESIDUAL_REF_STEPS steps
 * (docs/protocol.md, "Equilibrium"); steps: the length of the window just run; terms (two fluids): the parts
 * of which the residual is the largest. */
static double window_residual(msc_run_ctx *c, long steps, residual_terms *terms) {
  const double per_ref = steps > 0 ? MSC_RESIDUAL_REF_STEPS / (double)steps : 1.0;
  const msc_scene *s = &c->scene;
  double r = 0.0;
  *terms = (residual_terms){0.0, 0.0, 0.0};
  double bodies[MSC_RESIDUAL_BODIES];
  const int n_bodies = liquid_bodies(c, bodies);
  const double r_min = isnan(msc_scene_min_radius(s)) ? c->lat.dx_si * 8.0 : msc_scene_min_radius(s);
  if (c->plan.lattice && c->plan.phase_field) {
    const double sigma = s->surface_tension;
    const double force_floor = 1e-3 * sigma * r_min;
    const double suction_floor = 1e-3 * sigma / r_min;
    if (c->n_grains > 0 && c->plan.grain_forces) {
      double force_max = 0.0, change_max = 0.0;
      for (int i = 0; i < 3 * c->n_grains; i++) {
        force_max = fmax(force_max, fabs(c->force_si[i]));
        change_max = fmax(change_max, fabs(c->force_si[i] - c->prev_force_si[i]));
      }
      terms->force = change_max / fmax(force_max, force_floor) * per_ref;
    }
    if (isfinite(c->obs.suction) && isfinite(c->cur.prev_suction))
      terms->suction =
          fabs(c->obs.suction - c->cur.prev_suction) / fmax(fabs(c->obs.suction), suction_floor) * per_ref;
    /* the liquid bodies: the phase field keeps the total liquid volume, but not where it sits; a bridge
     * still feeding another through the gas, or a bead still merging, is not at rest */
    terms->bodies = bodies_change(c, n_bodies, bodies, r_min) * per_ref;
    r = fmax(terms->force, fmax(terms->suction, terms->bodies));
  } else {
    /* one fluid or dry: displacement in MSC_RESIDUAL_REF_STEPS steps relative to the smallest radius */
    const double ref_time = MSC_RESIDUAL_REF_STEPS * c->dt_si;
    r = c->obs.max_velocity * ref_time / r_min;
  }
  if (c->n_grains > 0) memcpy(c->prev_force_si, c->force_si, sizeof(double) * 3 * (size_t)c->n_grains);
  c->cur.prev_suction = c->obs.suction;
  c->cur.prev_n_bodies = n_bodies;
  memcpy(c->cur.prev_body_volume, bodies, sizeof bodies);
  if (!c->cur.have_prev) {
    c->cur.have_prev = true;
    return 1.0;
  }
  return r;
}

/* The flow as a capillary number mu_l u / sigma: the larger of the liquid's root-mean-square speed
 * u_rms = sqrt(2 E_l / (rho_l V_l)), E_l its kinetic energy (cells weighted by phi: the gas's share, divided
 * by the liquid's mass, would count the gas's speeds a thousand times over in a box mostly of gas), and the
 * fastest grain's speed (a grain flying through gas stirs little liquid). Two fluids, NAN otherwise. At rest
 * only the spurious currents of the discrete interface remain, and they are local: measured 0.0016 on the CI
 * doublet and 0.011-0.014 on the standing wet assembly of couple_assembly; a grain flying at 10 m/s through
 * a bridge reads 0.14 from its speed, 0.034 from the liquid's (docs/protocol.md, "Equilibrium"). */
static double flow_capillary_number(const msc_run_ctx *c) {
  if (!c->plan.lattice || !c->plan.phase_field || !(c->scene.surface_tension > 0)) return NAN;
  const double volume_cells = c->obs.volume_liquid / c->lat.volume_scale_si;
  if (!(volume_cells > 0)) return NAN;
  const double u_rms_lat = sqrt(2.0 * c->obs.kinetic_energy_liquid / (c->lat.rho_liquid_lat * volume_cells));
  const double u_si = fmax(u_rms_lat * c->lat.velocity_scale_si, c->obs.grain_speed_max);
  return c->scene.liquid.viscosity * u_si / c->scene.surface_tension;
}

static int check_divergence(msc_run_ctx *c, msc_run_status *status, msc_error *err) {
  const msc_obs *o = &c->obs;
  if (!o->finite) {
    *status = MSC_RUN_DIVERGED;
    return msc_error_set(err, "", "diverged at step %ld: NaN or Inf in the fields", c->cur.step);
  }
  if (c->plan.lattice) {
    const double speed_lat = o->max_velocity / c->lat.velocity_scale_si;
    const double limit_lat = c->scene.numerics.runaway_speed_lat; /* default 0.35: Mach ~0.6 */
    if (speed_lat > limit_lat) {
      *status = MSC_RUN_DIVERGED;
      return msc_error_set(err, "",
                           "diverged at step %ld: max velocity %.3g cells/step exceeds %.3g (runaway)",
                           c->cur.step, speed_lat, limit_lat);
    }
    if (c->plan.phase_field && (o->phi_min < MSC_PHI_LOW || o->phi_max > MSC_PHI_HIGH)) {
      *status = MSC_RUN_DIVERGED;
      return msc_error_set(err, "",
                           "diverged at step %ld: phase field out of range [%.3g, %.3g] (limits %g, %g)",
                           c->cur.step, o->phi_min, o->phi_max, MSC_PHI_LOW, MSC_PHI_HIGH);
    }
  }
  return 0;
}

static void report_progress(msc_run_ctx *c, double within_stage) {
  if (!c->opt->cb.on_progress) return;
  const int n = c->scene.n_stages;
  msc_progress p;
  memset(&p, 0, sizeof p);
  p.stage_index = c->cur.stage;
  p.n_stages = n;
  snprintf(p.stage_name, sizeof p.stage_name, "%s",
           c->cur.stage < n ? c->scene.stages[c->cur.stage].name : "end");
  p.step = c->cur.step;
  p.fraction = n > 0 ? ((double)c->cur.stage + fmin(fmax(within_stage, 0.0), 1.0)) / n : 1.0;
  const double elapsed = msc_wall_seconds() - c->wall_start;
  p.eta_s = p.fraction > 1e-3 ? elapsed * (1.0 - p.fraction) / p.fraction : NAN;
  p.mlups = c->mlups;
  p.residual = c->cur.residual;
  c->opt->cb.on_progress(c->opt->cb.user, &p);
}

/* Applies the segment's action: a volume increment toward the stage's target, or removing walls. */
static int segment_action(msc_run_ctx *c, const msc_stage *st, msc_error *err) {
  const double vol_scale = c->lat.volume_scale_si;
  const int nseg = n_segments(st);
  double target_lat = NAN;
  switch (st->kind) {
  case MSC_STAGE_CONDENSE:
  case MSC_STAGE_EVAPORATE: {
    if (c->cur.segment == 0) {
      c->cur.volume_start_lat = c->obs.volume_liquid / vol_scale;
      c->cur.volume_target_lat = !isnan(st->to_volume) ? st->to_volume / vol_scale
                                                       : st->to_saturation * c->obs.volume_void / vol_scale;
    }
    const double frac = (double)(c->cur.segment + 1) / nseg;
    target_lat = c->cur.volume_start_lat + frac * (c->cur.volume_target_lat - c->cur.volume_start_lat);
    break;
  }
  case MSC_STAGE_WETTING_PATH:
  case MSC_STAGE_DRYING_PATH:
    target_lat = st->saturations[c->cur.segment] * c->obs.volume_void / vol_scale;
    break;
  case MSC_STAGE_REMOVE_WALLS:
    return msc_run_remove_walls(c, st, err);
  case MSC_STAGE_COMPACT:
    return msc_run_start_compaction(c, st, err);
  default:
    return 0;
  }
  if (!c->plan.phase_field) return msc_error_set(err, "", "stage '%s' needs two fluids", st->name);
  c->cur.volume_asked_lat = target_lat - c->obs.volume_liquid / vol_scale;
  c->cur.volume_pending_lat = c->cur.volume_asked_lat;
  c->cur.volume_added_lat = 0.0;
  c->cur.volume_pieces = 0;
  return apply_volume_piece(c, err);
}

/* One piece of the current volume increment: as much of what is pending as one change_volume call moves
 * (at most MSC_VOLUME_SHIFT_MAX cells of interface); the rest follows every MSC_VOLUME_PIECE_STEPS steps
 * (advance), and the stage cannot end before it is all in. A piece that adds nothing (no interface left)
 * ends the increment with what was added. */
static int apply_volume_piece(msc_run_ctx *c, msc_error *err) {
  const msc_stage *st = &c->scene.stages[c->cur.stage];
  const double vol_scale = c->lat.volume_scale_si, asked = c->cur.volume_asked_lat;
  double applied = 0.0;
  if (c->ops->change_volume(c->backend, c->cur.volume_pending_lat, &applied, err)) return -1;
  c->cur.volume_added_lat += applied;
  c->cur.volume_pieces++;
  c->cur.volume_piece_steps = 0;
  const double left = asked - c->cur.volume_added_lat;
  const bool complete = fabs(left) <= 1e-9 * fmax(fabs(asked), 1e-300);
  const bool stuck = fabs(applied) <= 1e-12 * fmax(fabs(asked), 1e-300);
  c->cur.volume_pending_lat = complete || stuck ? 0.0 : left;
  if (c->cur.volume_pending_lat == 0.0) {
    if (c->cur.volume_pieces == 1)
      msc_run_log(c, "stage %s: volume change %.4g m^3 asked, %.4g applied", st->name, asked * vol_scale,
                  c->cur.volume_added_lat * vol_scale);
    else
      msc_run_log(
          c,
          "stage %s: volume change %.4g m^3 asked, %.4g applied in %d pieces of at most %.3g cells of "
          "interface shift, %d steps apart",
          st->name, asked * vol_scale, c->cur.volume_added_lat * vol_scale, c->cur.volume_pieces,
          (double)MSC_VOLUME_SHIFT_MAX, MSC_VOLUME_PIECE_STEPS);
  }
  return 0;
}

static int maybe_checkpoint(msc_run_ctx *c, msc_control ctl, bool *stop, msc_error *err) {
  *stop = false;
  const bool timer = c->opt->checkpoint_path && c->opt->checkpoint_every_s > 0 &&
                     msc_wall_seconds() - c->wall_last_checkpoint >= c->opt->checkpoint_every_s;
  if (!c->opt->checkpoint_path) {
    if (ctl == MSC_CONTROL_CHECKPOINT_AND_STOP) *stop = true; /* nothing to save to: stop all the same */
    return 0;
  }
  if (timer || ctl == MSC_CONTROL_CHECKPOINT || ctl == MSC_CONTROL_CHECKPOINT_AND_STOP) {
    if (msc_run_checkpoint(c, err)) return -1;
    c->wall_last_checkpoint = msc_wall_seconds();
  }
  if (ctl == MSC_CONTROL_CHECKPOINT_AND_STOP) *stop = true;
  return 0;
}

/* True while remove_walls is still withdrawing a wall from the grains (grains.c): the stage relaxes only
 * after. */
static bool walls_withdrawing(const msc_run_ctx *c, const msc_stage *st) {
  if (st->kind != MSC_STAGE_REMOVE_WALLS || !c->dem || !c->wall_removed) return false;
  for (int w = 0; w < c->scene.n_walls; w++) {
    int active = 0;
    if (c->wall_removed[w] && msc_dem_wall_state(c->dem, w, NULL, NULL, NULL, &active) == 0 && active)
      return true;
  }
  return false;
}

/* One window: advance, observe, record, check. Returns 1 when the segment is done. */
static int window_step(msc_run_ctx *c, const msc_stage *st, msc_run_status *status, msc_error *err) {
  const bool to_equilibrium = relaxes_to_equilibrium(st);
  const long fixed = to_equilibrium ? 0 : fixed_steps(c, st);
  long n = c->window;
  if (!to_equilibrium && fixed - c->cur.segment_steps < n) n = fixed - c->cur.segment_steps;
  const double wall0 = msc_wall_seconds();
  const long step0 = c->cur.step;
  bool cancelled = false;
  if (n > 0 && advance(c, n, &cancelled, err)) return -1;
  if (c->plan.lattice) {
    const double dt_wall = msc_wall_seconds() - wall0;
    if (dt_wall > 0) c->mlups = (double)c->cells * (double)(c->cur.step - step0) / dt_wall * 1e-6;
  }
  if (msc_run_observe(c, err)) return -1;
  residual_terms terms;
  c->cur.residual = window_residual(c, c->cur.step - step0, &terms);
  /* over ranks the record's forces reach rank 0 only: its residual decides on every rank */
  if (c->ops && c->ops->share_root && c->ops->share_root(c->backend, &c->cur.residual, 1, err)) return -1;
  if (check_divergence(c, status, err)) {
    msc_error keep = *err;
    if (msc_run_emit_record(c, err)) return -1; /* the diverged state is recorded too, flagged */
    *err = keep;
    return -1;
  }
  if (msc_run_emit_record(c, err)) return -1;
  if (c->scene.record.snapshot_mode == MSC_SNAPSHOT_EVERY && c->scene.record.snapshot_every_steps > 0 &&
      c->cur.step / c->scene.record.snapshot_every_steps != step0 / c->scene.record.snapshot_every_steps) {
    if (msc_run_emit_snapshot(c, err)) return -1;
  }
  if (cancelled) {
    *status = MSC_RUN_CANCELLED;
    return 2;
  }
  const double tol = stage_tolerance(c, st);
  double within;
  bool done;
  if (to_equilibrium) {
    const double ca = flow_capillary_number(c);
    const bool flow_calm = !(ca > MSC_EQUILIBRIUM_CA_MAX);   /* NAN (one fluid, dry): the residual decides */
    const bool volume_in = c->cur.volume_pending_lat == 0.0; /* every piece of the increment applied */
    c->cur.calm_windows = c->cur.residual < tol && flow_calm && volume_in && !walls_withdrawing(c, st)
                              ? c->cur.calm_windows + 1
                              : 0;
    done = c->cur.calm_windows >= MSC_CALM_WINDOWS;
    within = c->cur.residual > 0 ? fmin(1.0, log10(fmax(c->cur.residual, 1e-300)) / log10(tol)) : 1.0;
    if (!done && c->cur.segment_steps >= stage_max_steps(c, st)) {
      *status = MSC_RUN_FAILED;
      if (!flow_calm)
        return msc_error_set(
            err, "",
            "stage '%s' did not reach equilibrium within %ld steps: the liquid or a grain still "
            "moves at capillary number %.3g > %.3g (residual %.3g, tolerance %.3g; raise max_steps, or "
            "check the stability report)",
            st->name, c->cur.segment_steps, ca, MSC_EQUILIBRIUM_CA_MAX, c->cur.residual, tol);
      if (!volume_in) /* the stage's limit came before the last piece of its volume change */
        return msc_error_set(
            err, "",
            "stage '%s' did not reach equilibrium within %ld steps: %.3g cells of its volume change were "
            "still to be applied (in pieces %d steps apart; raise max_steps)",
            st->name, c->cur.segment_steps, c->cur.volume_pending_lat, MSC_VOLUME_PIECE_STEPS);
      if (walls_withdrawing(c, st))
        return msc_error_set(
            err, "",
            "stage '%s' did not reach equilibrium within %ld steps: its walls were still being "
            "withdrawn (raise max_steps)",
            st->name, c->cur.segment_steps);
      if (c->cur.residual < tol) /* calm in the last window, but not yet for MSC_CALM_WINDOWS in a row */
        return msc_error_set(
            err, "",
            "stage '%s' did not reach equilibrium within %ld steps: the residual %.3g fell below the "
            "tolerance %.3g only in its last window (%d calm windows in a row needed; raise max_steps)",
            st->name, c->cur.segment_steps, c->cur.residual, tol, MSC_CALM_WINDOWS);
      if (c->plan.lattice && c->plan.phase_field) /* name the terms: which observable still moves */
        return msc_error_set(
            err, "",
            "stage '%s' did not reach equilibrium within %ld steps: residual %.3g > tolerance %.3g (per %g "
            "steps: grain forces %.3g, suction %.3g, liquid bodies %.3g; raise max_steps or tolerance, or "
            "check the stability report)",
            st->name, c->cur.segment_steps, c->cur.residual, tol, MSC_RESIDUAL_REF_STEPS, terms.force,
            terms.suction, terms.bodies);
      return msc_error_set(
          err, "",
          "stage '%s' did not reach equilibrium within %ld steps: residual %.3g > tolerance %.3g "
          "(raise max_steps or tolerance, or check the stability report)",
          st->name, c->cur.segment_steps, c->cur.residual, tol);
    }
  } else {
    done = c->cur.segment_steps >= fixed;
    within = (double)c->cur.segment_steps / (double)fixed;
  }
  const int nseg = n_segments(st);
  report_progress(c, ((double)c->cur.segment + fmax(within, 0.0)) / nseg);
  return done ? 1 : 0;
}

int msc_run_stages(msc_run_ctx *c, msc_run_status *status, msc_error *err) {
  *status = MSC_RUN_SUCCEEDED;
  while (c->cur.stage < c->scene.n_stages) {
    const msc_stage *st = &c->scene.stages[c->cur.stage];
    const int nseg = n_segments(st);
    if (c->cur.phase == 0) {
      if (c->cur.segment == 0)
        msc_run_log(c, "stage %d/%d '%s' begins at step %ld", c->cur.stage + 1, c->scene.n_stages, st->name,
                    c->cur.step);
      if (segment_action(c, st, err)) {
        *status = MSC_RUN_FAILED;
        return -1;
      }
      c->cur.phase = 1;
      c->cur.segment_steps = 0;
      c->cur.calm_windows = 0;
      c->cur.have_prev = false;
    }
    int rc = window_step(c, st, status, err);
    if (rc < 0) {
      if (*status == MSC_RUN_SUCCEEDED) *status = MSC_RUN_FAILED;
      return -1;
    }
    if (rc == 2) return 0; /* cancelled */
    if (rc == 1) {
      char name[64];
      if (nseg > 1)
        snprintf(name, sizeof name, "%.40s %d/%d", st->name, c->cur.segment + 1, nseg);
      else
        snprintf(name, sizeof name, "%s", st->name);
      if (msc_run_emit_stage(c, name, err)) return -1;
      if (c->scene.record.snapshot_mode == MSC_SNAPSHOT_STAGE_END && msc_run_emit_snapshot(c, err)) return -1;
      const double ca = flow_capillary_number(c);
      if (isnan(ca))
        msc_run_log(c, "stage '%s' reached its end at step %ld (residual %.3g)", name, c->cur.step,
                    c->cur.residual);
      else
        msc_run_log(c, "stage '%s' reached its end at step %ld (residual %.3g, flow capillary number %.3g)",
                    name, c->cur.step, c->cur.residual, ca);
      c->cur.phase = 0;
      if (++c->cur.segment >= nseg) {
        c->cur.segment = 0;
        c->cur.stage++;
      }
    }
    const msc_control ctl = c->opt->cb.control ? c->opt->cb.control(c->opt->cb.user) : MSC_CONTROL_CONTINUE;
    if (ctl == MSC_CONTROL_CANCEL) {
      *status = MSC_RUN_CANCELLED;
      return 0;
    }
    bool stop = false;
    if (maybe_checkpoint(c, ctl, &stop, err)) return -1;
    if (stop) {
      *status = MSC_RUN_SUSPENDED;
      return 0;
    }
  }
  return 0;
}
