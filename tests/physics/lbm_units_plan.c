/* Unit test (label unit): the plan's buffer decisions, bytes per cell against what the cpu backend allocates,
 * the capillary-scaling conversion and the stability report's refusals (docs/model.md sections 9-10). */
#include <string.h>

#include "check.h"
#include "meniscus/backend.h"
#include "meniscus/plan.h"
#include "meniscus/units.h"

static void doublet(msc_scene *s) {
  msc_scene_init(s);
  s->size[0] = 6e-3, s->size[1] = 3e-3, s->size[2] = 3e-3;
  s->n_fluids = 2;
  s->liquid = (msc_fluid){1000, 1e-3};
  s->gas = (msc_fluid){1.2, 1.8e-5};
  s->surface_tension = 0.072;
  static msc_grain g[2];
  memset(g, 0, sizeof g);
  g[0].center[0] = 1.95e-3, g[0].center[1] = 1.5e-3, g[0].center[2] = 1.5e-3;
  g[1].center[0] = 4.05e-3, g[1].center[1] = 1.5e-3, g[1].center[2] = 1.5e-3;
  g[0].radius = g[1].radius = 1e-3;
  g[0].fixed = g[1].fixed = true;
  g[0].contact_angle_deg = g[1].contact_angle_deg = NAN;
  s->grains = g;
  s->n_grains = 2;
  s->numerics.cells_per_radius = 16;
}

int main(void) {
  msc_scene s;
  msc_lattice_params lat;
  msc_stability rep;
  msc_plan plan;
  msc_error err;
  char buf[2048];

  /* the DESIGN 5a doublet */
  doublet(&s);
  REQUIRE(msc_units_derive(&s, &lat, &rep, &err) == 0, "%s", err.message);
  CHECK_REL(lat.dx_si, 1e-3 / 16, 1e-12, "dx = R / cells_per_radius");
  CHECK(lat.n[0] == 96 && lat.n[1] == 48 && lat.n[2] == 48, "cells %d %d %d", lat.n[0], lat.n[1], lat.n[2]);
  CHECK_REL(lat.rho_gas_lat, 1.2 / 1000, 1e-12, "rho_g = 1 / (SI density ratio)");
  CHECK_REL(lat.nu_gas_lat / lat.nu_liquid_lat, (1.8e-5 / 1.2) / (1e-3 / 1000), 1e-12, "nu_g/nu_l from SI");
  CHECK_REL(lat.force_scale_si, 0.072 / 0.01 * lat.dx_si, 1e-12, "F_si = F_lat (sigma/sigma_lat) dx");
  CHECK_REL(lat.pressure_scale_si, 0.072 / 0.01 / lat.dx_si, 1e-12, "p_si = p_lat (sigma/sigma_lat) / dx");
  /* Ca is preserved: U_si / (sigma/mu)_si = U_lat / (sigma/mu)_lat */
  CHECK_REL(lat.velocity_scale_si * (0.01 / (lat.nu_liquid_lat * 1.0)), 0.072 / 1e-3, 1e-12,
            "velocity scale preserves sigma/mu");
  CHECK_REL(lat.dt_si, lat.dx_si / lat.velocity_scale_si, 1e-12, "dt = dx / velocity scale");
  CHECK(lat.width_lat == 5.0, "default W = 5: %g", lat.width_lat);
  CHECK_REL(lat.beta_lat, 12 * 0.01 / 5, 1e-12, "beta = 12 sigma / W");
  CHECK_REL(lat.kappa_lat, 1.5 * 0.01 * 5, 1e-12, "kappa = 3 sigma W / 2");
  /* tau_gas = 3 nu_g + 1/2 with nu_g = 0.1 * 15 = 1.5 -> 5.0: stable side */
  printf("doublet stability ok = %d (%d items)\n", rep.ok, rep.n_items);
  for (int i = 0; i < rep.n_items; i++)
    printf("  %-26s %12.5g %2s %-8.4g %s\n", rep.items[i].quantity, rep.items[i].value, rep.items[i].relation,
           rep.items[i].limit, rep.items[i].ok ? "ok" : "REFUSED");
  CHECK(rep.ok && msc_stability_check(&rep, &err) == 0, "doublet refused: %s", err.message);

  REQUIRE(msc_plan_make(&s, &lat, &plan, &err) == 0, "%s", err.message);
  msc_plan_describe(&plan, buf, sizeof buf);
  printf("%s", buf);
  CHECK(plan.lattice && plan.phase_field && plan.solids && plan.wetting && plan.grain_forces,
        "two-phase doublet");
  CHECK(!plan.dem && !plan.moving_solids && !plan.coupling, "fixed grains: no DEM");
  CHECK(!plan.volume_change && !plan.body_force, "no ramp, no gravity");
  const double pad = (double)(96 + 2) * 50 * 50 / (96.0 * 48 * 48);
  CHECK(plan.bytes_per_cell == (size_t)ceil(2 * 19 * 8 + 2 * 7 * 8 + 8 * pad + 5), "bytes/cell %zu",
        plan.bytes_per_cell);
  /* the CUDA backend streams in place: one copy of g and h, + the 4-byte link mask (cuda, issue 8) */
  CHECK(plan.bytes_per_cell_cuda == (size_t)ceil(19 * 8 + 7 * 8 + 8 * pad + 9), "cuda bytes/cell %zu",
        plan.bytes_per_cell_cuda);

  /* refusals: tau_liquid too small, density ratio beyond 1000, W too thin; all named in one message */
  s.numerics.tau_liquid = 0.501;
  s.numerics.density_ratio_lattice = 5000;
  s.numerics.interface_width_cells = 2;
  REQUIRE(msc_units_derive(&s, &lat, &rep, &err) == 0, "%s", err.message);
  CHECK(!rep.ok, "should be refused");
  CHECK(msc_stability_check(&rep, &err) != 0, "check should fail");
  printf("refusal: %s\n", err.message);
  CHECK(strstr(err.message, "tau_liquid") && strstr(err.message, "density_ratio") &&
            strstr(err.message, "interface_width_cells"),
        "message names every failure: %s", err.message);

  /* one fluid, no grains: no phase field, no solids, no wetting; only g is allocated */
  msc_scene_init(&s);
  s.n_fluids = 1;
  s.liquid = (msc_fluid){1000, 1e-3};
  REQUIRE(msc_units_derive(&s, &lat, &rep, &err) == 0, "%s", err.message);
  CHECK(lat.n[0] == 32, "size/32 without grains or droplets: %d", lat.n[0]);
  REQUIRE(msc_plan_make(&s, &lat, &plan, &err) == 0, "%s", err.message);
  CHECK(plan.lattice && !plan.phase_field && !plan.solids && !plan.wetting, "single phase plan");
  CHECK(plan.bytes_per_cell == 2 * 19 * 8, "single phase bytes/cell %zu", plan.bytes_per_cell);
  CHECK(plan.bytes_per_cell_cuda == 19 * 8, "single phase cuda bytes/cell %zu", plan.bytes_per_cell_cuda);
  msc_backend *b;
  REQUIRE(msc_backend_cpu.create(&lat, &plan, 0, &b, &err) == 0, "%s", err.message);
  CHECK(msc_backend_cpu.fetch_field(b, MSC_FIELD_PHI, NULL, &err) != 0,
        "no phi buffer in a single-phase run");
  msc_backend_cpu.destroy(b);

  /* dry scene: no lattice at all */
  s.n_fluids = 0;
  REQUIRE(msc_units_derive(&s, &lat, &rep, &err) == 0, "%s", err.message);
  REQUIRE(msc_plan_make(&s, &lat, &plan, &err) == 0, "%s", err.message);
  CHECK(!plan.lattice && plan.bytes_per_cell == 0 && plan.cells == 0, "dry: no lattice");

  /* two fluids, wall axis, gravity, a condense stage: wetting on (walls) without solid map, body force on */
  msc_scene_init(&s);
  s.n_fluids = 2;
  s.surface_tension = 0.072;
  s.boundary[2] = MSC_BOUNDARY_WALL;
  s.gravity[2] = -9.81;
  msc_stage st = {0};
  st.kind = MSC_STAGE_CONDENSE;
  s.stages = &st;
  s.n_stages = 1;
  REQUIRE(msc_units_derive(&s, &lat, &rep, &err) == 0, "%s", err.message);
  REQUIRE(msc_plan_make(&s, &lat, &plan, &err) == 0, "%s", err.message);
  CHECK(plan.phase_field && !plan.solids && plan.wetting && plan.body_force && plan.volume_change,
        "walls + gravity + condense");
  /* Bond number preserved: rho_l g dx^2 / sigma (SI) = rho_l,lat g_lat / sigma_lat per cell^2 */
  CHECK_REL(lat.gravity_lat[2] * 1.0 / 0.01, -9.81 * 1000 * lat.dx_si * lat.dx_si / 0.072, 1e-12,
            "gravity keeps the Bond number");
  return msc_check_summary();
}
