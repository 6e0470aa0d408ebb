/* SI <-> lattice conversion by capillary scaling, and the stability report (docs/model.md, "Units").
 * Statics scale with sigma and length only: F_si = F_lat (sigma/sigma_lat) dx, p_si = p_lat
 * (sigma/sigma_lat)/dx. Time is mapped through the capillary velocity sigma/mu_liquid (Ca is preserved, Oh is
 * not: both are reported). */
#ifndef MENISCUS_UNITS_H
#define MENISCUS_UNITS_H

#include <stdbool.h>
#include <stddef.h>

#include "meniscus/scene.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct msc_lattice_params {
  int n[3];         /* cells per axis; cell centres at origin + (i + 1/2) dx */
  double origin[3]; /* m */
  msc_boundary boundary[3];
  double dx_si; /* m per cell */
  double dt_si; /* s per step */
  int n_fluids; /* 0, 1 or 2 */
  double rho_liquid_lat, rho_gas_lat;
  double tau_liquid, tau_gas; /* hydrodynamic relaxation times */
  double nu_liquid_lat, nu_gas_lat;
  double sigma_lat; /* surface tension */
  double width_lat; /* interface width W, cells */
  double mobility_lat;
  double tau_phase;           /* relaxation time of the phase field */
  double beta_lat, kappa_lat; /* beta = 12 sigma/W, kappa = 3 sigma W / 2 */
  double gravity_lat[3];
  msc_lattice_kind lattice, phase_lattice;
  msc_collision_kind collision;
  msc_viscosity_interp viscosity_interpolation;
  /* conversion factors: SI = lattice * scale */
  double force_scale_si;    /* N */
  double pressure_scale_si; /* Pa */
  double velocity_scale_si; /* m/s */
  double volume_scale_si;   /* m^3 (= dx^3) */
  double mass_scale_si;     /* kg */
  /* added by issue 3: a uniform force density (lattice units) on every fluid cell, e.g. a pressure-gradient
   * drive for channel flows; 0 from msc_units_derive (gravity goes through gravity_lat) */
  double body_force_lat[3];
  /* density-gradient forces of two fluids (docs/model.md 3.1), from numerics.interface_force: 0 = F_p + F_mu
   * ("standard", the default), 1 = the conservative link force F_link ("link"); both backends */
  int density_link_force;
} msc_lattice_params;

typedef struct msc_stability_item {
  char quantity[48]; /* e.g. "tau_gas", "mach_max", "gap_min_cells" */
  double value;
  double limit;
  char relation[4]; /* the stable side: "<", "<=", ">", ">=" or "" for information only */
  bool ok;
  char note[160];
} msc_stability_item;

#define MSC_STABILITY_MAX 32
typedef struct msc_stability {
  msc_stability_item items[MSC_STABILITY_MAX];
  int n_items;
  bool ok;
} msc_stability;

/* Derives the lattice parameters of a validated scene and its stability report. Returns 0 even when the
 * report is not ok (so `validate` can print it); use msc_stability_check to refuse. */
int msc_units_derive(const msc_scene *scene, msc_lattice_params *lat, msc_stability *report, msc_error *err);
/* Non-zero with a message naming every failing quantity, its value and its limit when !report->ok. */
int msc_stability_check(const msc_stability *report, msc_error *err);
/* Appends an item; used by units and by modules that add their own checks (DEM step ratio, ...). */
void msc_stability_add(msc_stability *report, const char *quantity, double value, const char *relation,
                       double limit, const char *note);

#ifdef __cplusplus
}
#endif
#endif
