/* SI -> lattice parameters by capillary scaling, and the stability report (docs/model.md section 9). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "meniscus/units.h"

/* lattice sound speed cs = 1/sqrt(3) of D3Q19/27 */
static const double cs_lat = 0.57735026918962576;

/* Stable-region limits (docs/model.md section 9): measured or conventional, see there. */
#define MSC_TAU_MIN 0.505    /* below this the BGK/regularised relaxation is marginal (over-relaxation) */
#define MSC_RATIO_MAX 1000.0 /* verified density ratio (tests/physics/lbm_laplace.c) */
#define MSC_MACH_MAX 0.173   /* |u| < 0.1 lattice: compressibility error < 1 % */
#define MSC_WIDTH_MIN                                                                                        \
  3.0 /* measured discrete-sigma error: -10 % at W = 3, -5.7 % at 4, -2.8 % at 5 (model.md 11) */
#define MSC_RADIUS_CELLS_MIN 4.0 /* below, staircase spheres are not spheres */
/* Two fluids: a surface gap below one cell next to a grain of R < 10 cells blows up within 10 steps
 * (measured, fixed doublet, bridge 1.2e-11 m^3, theta 40, W = 4: at R = 5, 6, 7, 8 cells most gaps in [0, 1)
 * diverge, e.g. 0, 0.1, 0.36, 0.9, 0.95 at R = 5; at R = 9, 10 and 12 cells none of 0, 0.1, 0.36, 0.9, 0.95
 * does, nor the reference triplet's 0.36-cell gaps at R = 16; docs/stability.md, Owed 1) */
#define MSC_GAP_CELLS_MIN 1.0
#define MSC_GAP_RADIUS_CELLS 10.0
#define MSC_GRAIN_DENSITY_RATIO_MIN 0.1 /* free grains: rho_s / rho_l (docs/stability.md, Owed 9) */
/* Smallest initial bridge or droplet, in W^3 cells^3 (docs/stability.md, Owed 3, rule of the bridges
 * engineer): 25.6 and 48 cells^3 (0.2 to 0.75 W^3) dissolved, 58 cells^3 at W = 4 (0.9 W^3) and 102 cells^3
 * at W = 5 (0.82 W^3) kept a liquid core */
#define MSC_LIQUID_VOLUME_W3_MIN 0.8
/* Spurious currents of a resting drop (docs/stability.md, Owed 8; water/air, R = 5 cells, W = 4, tau 0.506 to
 * 0.8, sigma_lat 0.01 and 0.03): the largest speed is at most 0.030 sigma/mu at large Ohnesorge number and
 * saturates at 1.14 sqrt(sigma/(rho R)) at small tau. The bound min(0.035 sigma/mu, 1.25 sqrt(sigma/(rho R)))
 * lies 5 to 60 % above every measurement. */
#define MSC_SPURIOUS_COEFF 0.035
#define MSC_INERTIAL_MARGIN 1.25
/* The standard interface force F_p + F_mu has a slowly growing mode at grains of R < 10 cells
 * (docs/stability.md, Owed 14; equilibrated doublet bridge, 10^5 steps after equilibrium, H100, 2026-12-25):
 * at R = 5 cells the largest speed stays flat for 4e4 steps, then grows (x1.13 by 5e4, x6 by 1e5) and the
 * grain force drifts +65 %; at R = 10 and 20 cells, and with the link force at R = 5, speed and force stay
 * flat (drift <= 0.13 %). Fixed run/hold steps beyond the onset are refused there; equilibrating stages end
 * on their own residual. */
#define MSC_STANDARD_FORCE_RADIUS_CELLS 10.0
#define MSC_STANDARD_FORCE_HOLD_STEPS_MAX 40000.0

/* Surface gaps (grain-grain with periodic images, grain-domain wall, grain-scene wall), in cells: *all_min
 * the smallest (negative for an overlap), *open_min the smallest that is not an overlap (>=
 * -OVERLAP_EPS_CELLS; INFINITY when none), *open_small_min the same over pairs whose smaller radius is below
 * MSC_GAP_RADIUS_CELLS. */
#define OVERLAP_EPS_CELLS                                                                                    \
  1e-6 /* round-off of centres given in m: touching spheres are a gap of 0, not overlap */
static void gap_cells(const msc_scene *s, double dx, double *all_min, double *open_min,
                      double *open_small_min) {
  double all = INFINITY, open = INFINITY, small = INFINITY;
#define GAP(g, r_small)                                                                                      \
  do {                                                                                                       \
    const double gc = (g) / dx;                                                                              \
    all = fmin(all, gc);                                                                                     \
    if (gc >= -OVERLAP_EPS_CELLS) {                                                                          \
      open = fmin(open, fmax(gc, 0.0));                                                                      \
      if ((r_small) / dx < MSC_GAP_RADIUS_CELLS) small = fmin(small, fmax(gc, 0.0));                         \
    }                                                                                                        \
  } while (0)
  for (int i = 0; i < s->n_grains; i++) {
    const msc_grain *a = &s->grains[i];
    for (int j = i + 1; j < s->n_grains; j++) {
      const msc_grain *b = &s->grains[j];
      double d2 = 0;
      for (int k = 0; k < 3; k++) {
        double d = a->center[k] - b->center[k];
        if (s->boundary[k] == MSC_BOUNDARY_PERIODIC) d -= s->size[k] * round(d / s->size[k]);
        d2 += d * d;
      }
      GAP(sqrt(d2) - a->radius - b->radius, fmin(a->radius, b->radius));
    }
    for (int k = 0; k < 3; k++) {
      if (s->boundary[k] != MSC_BOUNDARY_WALL) continue;
      GAP(a->center[k] - s->origin[k] - a->radius, a->radius);
      GAP(s->origin[k] + s->size[k] - a->center[k] - a->radius, a->radius);
    }
    for (int w = 0; w < s->n_walls; w++) {
      const msc_wall *wl = &s->walls[w];
      GAP(wl->normal[0] * a->center[0] + wl->normal[1] * a->center[1] + wl->normal[2] * a->center[2] -
              wl->offset - a->radius,
          a->radius);
    }
  }
#undef GAP
  *all_min = all;
  *open_min = open;
  *open_small_min = small;
}

/* Hindered-settling factor of a body that fills the fraction c of the box (Hasimoto 1959, cubic array of
 * spheres: 1 - 1.7601 c^(1/3) + c - 1.5593 c^2), kept in [0.2, 1] where the series no longer holds. */
static double hindrance(double c) {
  const double f = 1.0 - 1.7601 * cbrt(c) + c - 1.5593 * c * c;
  return fmin(1.0, fmax(0.2, f));
}

/* Body-force speed estimate (lattice units): the hindered Stokes settling speed (2/9) |g| drho R^2 / mu_out
 * f(c) of the fastest free body: a droplet in the gas, or a free grain in the liquid. Measured (water/air
 * drop R = 5 cells, periodic 20^3 box, tau 0.8, rho ratio 833; docs/stability.md, Owed 7): the largest speed
 * is linear in g (860 g_lat) and the estimate bounds it by 1.26x (Earth, g_lat 5.5e-5: 0.047 measured, 0.060
 * estimated); 1.37x at tau 0.6, 1.39x in a 30^3 box; at rho ratio 100 it reads 0.0074 against 0.0098
 * measured. */
static double settling_speed_lat(const msc_scene *s, const msc_lattice_params *lat, double mu_l_lat) {
  const double g =
      sqrt(lat->gravity_lat[0] * lat->gravity_lat[0] + lat->gravity_lat[1] * lat->gravity_lat[1] +
           lat->gravity_lat[2] * lat->gravity_lat[2]);
  if (!(g > 0)) return 0.0;
  const double box_cells = (double)lat->n[0] * lat->n[1] * lat->n[2];
  double u = 0.0;
  if (s->n_fluids == 2) {
    const double mu_g_lat = lat->rho_gas_lat * lat->nu_gas_lat;
    for (int i = 0; i < s->n_droplets; i++) {
      const double r = s->droplets[i].radius / lat->dx_si;
      const double c = 4.0 / 3.0 * M_PI * r * r * r / box_cells;
      u = fmax(u, 2.0 / 9.0 * g * (lat->rho_liquid_lat - lat->rho_gas_lat) * r * r / mu_g_lat * hindrance(c));
    }
  }
  for (int i = 0; i < s->n_grains; i++) {
    const msc_grain *gr = &s->grains[i];
    if (gr->fixed) continue;
    const double r = gr->radius / lat->dx_si;
    const double rho_s_lat = gr->material.density / s->liquid.density * lat->rho_liquid_lat;
    const double c = 4.0 / 3.0 * M_PI * r * r * r / box_cells;
    u = fmax(u, 2.0 / 9.0 * g * fabs(rho_s_lat - lat->rho_liquid_lat) * r * r / mu_l_lat * hindrance(c));
  }
  return u;
}

/* Largest prescribed solid speed in m/s: grain velocity plus surface speed |omega| R, and wall velocities. */
static double solid_speed_max(const msc_scene *s) {
  double u = 0.0;
  for (int i = 0; i < s->n_grains; i++) {
    const msc_grain *g = &s->grains[i];
    const double v = sqrt(g->velocity[0] * g->velocity[0] + g->velocity[1] * g->velocity[1] +
                          g->velocity[2] * g->velocity[2]);
    const double w = sqrt(g->angular_velocity[0] * g->angular_velocity[0] +
                          g->angular_velocity[1] * g->angular_velocity[1] +
                          g->angular_velocity[2] * g->angular_velocity[2]);
    u = fmax(u, v + w * g->radius);
  }
  for (int k = 0; k < s->n_walls; k++) {
    const double *v = s->walls[k].velocity;
    u = fmax(u, sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
  }
  return u;
}

/* Steps of the protocol's fixed-length stages (run, hold: steps or duration); the other stages end on their
 * own equilibrium test. */
static double hold_steps(const msc_scene *s, double dt_si) {
  double total = 0;
  for (int i = 0; i < s->n_stages; i++) {
    const msc_stage *st = &s->stages[i];
    if (st->kind != MSC_STAGE_RUN && st->kind != MSC_STAGE_HOLD) continue;
    if (st->steps > 0)
      total += (double)st->steps;
    else if (!isnan(st->duration) && dt_si > 0)
      total += ceil(st->duration / dt_si);
  }
  return total;
}

int msc_units_derive(const msc_scene *scene, msc_lattice_params *lat, msc_stability *report, msc_error *err) {
  if (!scene || !lat || !report) return msc_error_set(err, "", "msc_units_derive: NULL argument");
  memset(lat, 0, sizeof *lat);
  memset(report, 0, sizeof *report);
  report->ok = true;
  const msc_numerics *nu = &scene->numerics;
  lat->n_fluids = scene->n_fluids;
  for (int d = 0; d < 3; d++) {
    lat->origin[d] = scene->origin[d];
    lat->boundary[d] = scene->boundary[d];
  }
  lat->lattice = nu->lattice;
  lat->phase_lattice = nu->phase_lattice;
  lat->collision = nu->collision;
  lat->density_link_force = nu->link_force ? 1 : 0;
  lat->viscosity_interpolation = nu->viscosity_interpolation;
  if (scene->n_fluids == 0) return 0; /* dry: DEM alone, no lattice */

  /* resolution: dx given, else cells per smallest grain radius, else per smallest droplet, else size/32 */
  double rmin = INFINITY;
  for (int i = 0; i < scene->n_grains; i++) rmin = fmin(rmin, scene->grains[i].radius);
  if (scene->packing.enabled && isfinite(scene->packing.diameter_min))
    rmin = fmin(rmin, 0.5 * scene->packing.diameter_min);
  const bool have_grains = isfinite(rmin);
  if (!have_grains)
    for (int i = 0; i < scene->n_droplets; i++) rmin = fmin(rmin, scene->droplets[i].radius);
  double dx;
  if (isfinite(nu->dx) && nu->dx > 0) {
    dx = nu->dx;
  } else if (isfinite(rmin) && nu->cells_per_radius > 0) {
    dx = rmin / nu->cells_per_radius;
  } else {
    dx = fmin(scene->size[0], fmin(scene->size[1], scene->size[2])) / 32.0;
  }
  if (!(dx > 0) || !isfinite(dx))
    return msc_error_set(err, "/numerics/dx", "lattice spacing %g m is not usable", dx);
  for (int d = 0; d < 3; d++) {
    const double cells = round(scene->size[d] / dx);
    if (cells < 1 || cells > 1 << 20)
      return msc_error_set(err, "/scene/domain/size", "axis %d would have %.0f cells (dx = %g m)", d, cells,
                           dx);
    lat->n[d] = (int)cells;
  }
  lat->dx_si = dx;
  const double nu_l_si = scene->liquid.viscosity / scene->liquid.density;

  /* hydrodynamics: rho_l = 1, tau_l chosen, nu_g from the SI kinematic viscosity ratio */
  lat->rho_liquid_lat = 1.0;
  lat->tau_liquid = nu->tau_liquid;
  lat->nu_liquid_lat = (lat->tau_liquid - 0.5) / 3.0;
  double ratio = 1.0;
  if (scene->n_fluids == 2) {
    ratio = isfinite(nu->density_ratio_lattice) ? nu->density_ratio_lattice
                                                : scene->liquid.density / scene->gas.density;
    const double nu_g_si = scene->gas.viscosity / scene->gas.density;
    lat->rho_gas_lat = 1.0 / ratio;
    lat->nu_gas_lat = lat->nu_liquid_lat * nu_g_si / nu_l_si;
    lat->tau_gas = 3.0 * lat->nu_gas_lat + 0.5;
    lat->sigma_lat = nu->surface_tension_lattice;
    lat->width_lat = nu->interface_width_cells;
    lat->mobility_lat = nu->mobility_lattice;
    const double cs2_phase = nu->phase_lattice == MSC_LATTICE_D3Q15 ? 1.0 / 3.0 : 0.25;
    lat->tau_phase = lat->mobility_lat / cs2_phase + 0.5;
    lat->beta_lat = 12.0 * lat->sigma_lat / lat->width_lat;
    lat->kappa_lat = 1.5 * lat->sigma_lat * lat->width_lat;
  } else {
    lat->rho_gas_lat = lat->rho_liquid_lat;
    lat->nu_gas_lat = lat->nu_liquid_lat;
    lat->tau_gas = lat->tau_liquid;
  }
  const double mu_l_lat = lat->rho_liquid_lat * lat->nu_liquid_lat;
  if (scene->n_fluids == 2) {
    /* capillary scaling: sigma/mu (a velocity) is preserved, so Ca is; lengths by dx */
    const double sig_ratio = scene->surface_tension / lat->sigma_lat;
    lat->velocity_scale_si = (scene->surface_tension / scene->liquid.viscosity) / (lat->sigma_lat / mu_l_lat);
    lat->dt_si = dx / lat->velocity_scale_si;
    lat->force_scale_si = sig_ratio * dx;
    lat->pressure_scale_si = sig_ratio / dx;
    lat->mass_scale_si = lat->force_scale_si * lat->dt_si * lat->dt_si / dx;
    /* gravity keeps the Bond number rho_l g L^2 / sigma */
    for (int d = 0; d < 3; d++)
      lat->gravity_lat[d] = scene->gravity[d] * scene->liquid.density * dx * dx * lat->sigma_lat /
                            (scene->surface_tension * lat->rho_liquid_lat);
  } else {
    /* one fluid: viscous scaling, nu and rho preserved */
    lat->dt_si = lat->nu_liquid_lat * dx * dx / nu_l_si;
    lat->velocity_scale_si = dx / lat->dt_si;
    lat->mass_scale_si = scene->liquid.density * dx * dx * dx / lat->rho_liquid_lat;
    lat->force_scale_si = lat->mass_scale_si * dx / (lat->dt_si * lat->dt_si);
    lat->pressure_scale_si = lat->force_scale_si / (dx * dx);
    for (int d = 0; d < 3; d++) lat->gravity_lat[d] = scene->gravity[d] * lat->dt_si * lat->dt_si / dx;
  }
  lat->volume_scale_si = dx * dx * dx;

  /* ---- stability report ---- */
  char note[160];
  msc_stability_add(report, "tau_liquid", lat->tau_liquid, ">", MSC_TAU_MIN, "relaxation time of the liquid");
  if (scene->n_fluids == 2) {
    snprintf(note, sizeof note, "relaxation time of the gas (nu_g/nu_l = %.4g from SI)",
             lat->nu_gas_lat / lat->nu_liquid_lat);
    msc_stability_add(report, "tau_gas", lat->tau_gas, ">", MSC_TAU_MIN, note);
    msc_stability_add(report, "tau_phase", lat->tau_phase, ">", MSC_TAU_MIN,
                      "phase field, from mobility_lattice");
    msc_stability_add(report, "density_ratio", ratio, "<=", MSC_RATIO_MAX, "rho_l / rho_g on the lattice");
    msc_stability_add(report, "interface_width_cells", lat->width_lat, ">=", MSC_WIDTH_MIN,
                      "W; 5 recommended: discrete sigma error -10 % at W = 3, -6 % at 4, -3 % at 5");
  }
  const double r_cells = isfinite(rmin) ? rmin / dx : NAN;
  /* body-force speed (docs/stability.md, Owed 7), lattice units */
  const double u_gravity = settling_speed_lat(scene, lat, mu_l_lat);
  /* peak velocity estimate: the inertio-capillary speed sqrt(sigma / (rho R)), or sigma/mu when viscous
   * forces dominate (the smaller of the two), at least the spurious-current bound above, combined in
   * quadrature with the settling speed (the two peaks are separate motions: measured 0.047 cells/step for an
   * Earth-gravity drop whose capillary estimate alone is 0.056 and whose spurious speed without gravity is
   * 0.002) */
  if (scene->n_fluids == 2) {
    const double r_ref = isfinite(r_cells) ? r_cells : fmin(lat->n[0], fmin(lat->n[1], lat->n[2])) / 4.0;
    const double u_visc = lat->sigma_lat / mu_l_lat;
    const double u_inert = sqrt(lat->sigma_lat / (lat->rho_liquid_lat * r_ref));
    const double u_cap =
        fmax(fmin(u_visc, u_inert), fmin(MSC_SPURIOUS_COEFF * u_visc, MSC_INERTIAL_MARGIN * u_inert));
    const double u_est = hypot(u_cap, u_gravity);
    snprintf(note, sizeof note,
             "|(max(min(s/mu, u_i), min(%.3g s/mu, %.3g u_i)), u_settle)| / cs; u_i = sqrt(s/(rho R)), "
             "u_settle = %.3g",
             MSC_SPURIOUS_COEFF, MSC_INERTIAL_MARGIN, u_gravity);
    msc_stability_add(report, "mach_estimate", u_est / cs_lat, "<", MSC_MACH_MAX, note);
    const double r_si = r_ref * dx;
    const double oh_si =
        scene->liquid.viscosity / sqrt(scene->liquid.density * scene->surface_tension * r_si);
    const double oh_lat = mu_l_lat / sqrt(lat->rho_liquid_lat * lat->sigma_lat * r_ref);
    msc_stability_add(report, "ohnesorge_si", oh_si, "", 0, "mu / sqrt(rho sigma R), the physical value");
    msc_stability_add(report, "ohnesorge_lattice", oh_lat, "", 0, "what the lattice runs (not preserved)");
    msc_stability_add(report, "capillary_velocity_si", scene->surface_tension / scene->liquid.viscosity, "",
                      0, "sigma/mu in m/s: Ca = mu U / sigma is preserved by the scaling");
  }
  if (scene->n_fluids == 1 && u_gravity > 0)
    msc_stability_add(
        report, "mach_estimate", u_gravity / cs_lat, "<", MSC_MACH_MAX,
        "u_settle / cs: hindered Stokes settling speed of the fastest free grain, lattice units");
  /* prescribed grain and wall speeds (Owed 6), every scene with a lattice */
  const double u_solid_lat = solid_speed_max(scene) / lat->velocity_scale_si;
  msc_stability_add(report, "mach_grain", u_solid_lat / cs_lat, "<", MSC_MACH_MAX,
                    "max(|v_grain| + |omega| R, |v_wall|) / (velocity scale cs), lattice units");
  /* very light free grains (Owed 9, rule of the DEM engineer): the explicit momentum-exchange coupling
   * diverges when the added mass ~ rho_l V / 2 exceeds the grain's inertia; measured, one free grain R = 5
   * cells in water at 0.01 m/s: rho_s = 1, 10, 30 kg/m^3 NaN by step 50, 100 to 3000 kg/m^3 run */
  double light = INFINITY;
  for (int i = 0; i < scene->n_grains; i++)
    if (!scene->grains[i].fixed)
      light = fmin(light, scene->grains[i].material.density / scene->liquid.density);
  if (scene->packing.enabled && scene->packing.count > 0)
    light = fmin(light, scene->default_material.density / scene->liquid.density);
  if (isfinite(light))
    msc_stability_add(report, "density_ratio_grain", light, ">=", MSC_GRAIN_DENSITY_RATIO_MIN,
                      "rho_grain / rho_liquid of the lightest free grain (explicit fluid-grain coupling)");
  /* liquid bodies too small for the interface (Owed 3, rule of the bridges engineer): a bridge or droplet of
   * less than 0.8 W^3 cells^3 keeps no liquid core (phi > 1/2) and dissolves into the interface */
  if (scene->n_fluids == 2 && lat->width_lat > 0) {
    const double w3 = lat->width_lat * lat->width_lat * lat->width_lat, cell3 = dx * dx * dx;
    double v_min = INFINITY;
    char where[64] = "";
    for (int i = 0; i < scene->n_bridges; i++)
      if (scene->bridges[i].volume / cell3 / w3 < v_min) {
        v_min = scene->bridges[i].volume / cell3 / w3;
        snprintf(where, sizeof where, "/scene/water/bridges/%d/volume", i);
      }
    for (int i = 0; i < scene->n_droplets; i++) {
      const double r = scene->droplets[i].radius;
      if (4.0 / 3.0 * M_PI * r * r * r / cell3 / w3 < v_min) {
        v_min = 4.0 / 3.0 * M_PI * r * r * r / cell3 / w3;
        snprintf(where, sizeof where, "/scene/water/droplets/%d/radius", i);
      }
    }
    if (isfinite(v_min)) {
      snprintf(note, sizeof note,
               "%s: V / W^3 of the smallest liquid body; below 0.8 no liquid core survives", where);
      msc_stability_add(report, "liquid_volume_w3", v_min, ">=", MSC_LIQUID_VOLUME_W3_MIN, note);
    }
  }
  if (isfinite(r_cells))
    msc_stability_add(report, have_grains ? "radius_min_cells" : "droplet_radius_min_cells", r_cells,
                      ">=", MSC_RADIUS_CELLS_MIN, "cells per smallest radius");
  if (scene->n_fluids == 2 && have_grains && !nu->link_force && r_cells < MSC_STANDARD_FORCE_RADIUS_CELLS) {
    const double hold = hold_steps(scene, lat->dt_si);
    if (hold > 0)
      msc_stability_add(report, "hold_steps_standard_force", hold, "<=", MSC_STANDARD_FORCE_HOLD_STEPS_MAX,
                        "fixed run/hold steps with interface_force standard at R < 10 cells (growing mode, "
                        "stability Owed 14): use \"link\" or >= 10 cells per radius");
  }
  double gap_all = INFINITY, gap_open = INFINITY, gap_small = INFINITY;
  gap_cells(scene, dx, &gap_all, &gap_open, &gap_small);
  /* a surface gap (not an overlap) below one cell next to a grain of fewer than MSC_GAP_RADIUS_CELLS cells,
   * with two fluids (Owed 1): refused; a sub-cell gap between larger grains is reported */
  if (scene->n_fluids == 2 && gap_small < MSC_GAP_CELLS_MIN)
    msc_stability_add(
        report, "gap_min_cells", gap_small, ">=", MSC_GAP_CELLS_MIN - OVERLAP_EPS_CELLS,
        "smallest surface gap (grains, walls) at a grain of R < 10 cells: 0 <= gap < 1 cell blows up");
  else if (scene->n_fluids == 2 && isfinite(gap_open))
    msc_stability_add(
        report, "gap_min_cells", gap_open, gap_open < MSC_GAP_CELLS_MIN ? "" : ">=",
        gap_open < MSC_GAP_CELLS_MIN ? 0 : MSC_GAP_CELLS_MIN - OVERLAP_EPS_CELLS,
        "smallest surface gap that is not an overlap; below 1 cell allowed only at R >= 10 cells");
  else if (isfinite(gap_open))
    msc_stability_add(report, "gap_min_cells", gap_open, "", 0,
                      "smallest surface gap that is not an overlap (grains, walls)");
  if (isfinite(gap_all) && gap_all < -OVERLAP_EPS_CELLS)
    msc_stability_add(report, "overlap_max_cells", -gap_all, "", 0,
                      "deepest overlap (grains, walls), allowed by the overlap rule of validation");
  msc_stability_add(report, "cells", (double)lat->n[0] * lat->n[1] * lat->n[2], "", 0, "lattice size");
  return 0;
}
