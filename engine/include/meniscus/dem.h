/* Discrete elements: spheres, plane walls, contacts, velocity-Verlet integration, stresses, packing
 * generation and droplet seeding (docs/dem.md). Everything here is SI (m, s, kg, N, Pa, J).
 *
 * Contact laws (per pair of materials, msc_material.contact_law):
 *   Hertz-Mindlin (default): F_n = max(0, 4/3 E* sqrt(R*) d^{3/2} + gamma_n sqrt(m* 4/3 E* sqrt(R*)) d^{1/4}
 * dd/dt), tangential Mindlin stiffness k_t = 8 G* sqrt(R* d) on an incremental spring, Coulomb cap mu F_n.
 *   Linear spring-dashpot: F_n = k_n d + gamma_n sqrt(m* k_n) dd/dt (classical, not clamped), k_t = (4 G* /
 * E*) k_n. gamma_n is calibrated from the restitution coefficient e by integrating the dimensionless contact
 * equation (Hertz; velocity independent, Tsuji/Antypov form) or in closed form (linear), so the restitution
 * is e exactly. Rolling resistance (rolling_friction mu_r > 0): elastic-plastic spring k_r = 2.25 k_n mu_r^2
 * R*^2, capped at mu_r R* F_n. Walls act as spheres of infinite radius and mass with the wall's material.
 * Sign conventions: stresses are compression positive (soil mechanics); a wall's normal points into the
 * grains. */
#ifndef MENISCUS_DEM_H
#define MENISCUS_DEM_H

#include <stddef.h>

#include "meniscus/error.h"
#include "meniscus/scene.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct msc_dem msc_dem;

/* The sub-step safety factor: a DEM step is at most MSC_DEM_SAFETY * msc_dem_critical_step. */
#define MSC_DEM_SAFETY 0.2
/* The servo gain: each step a servo wall closes this fraction of its stress error, estimated with the summed
 * normal tangent stiffness K and damping C of its contacts: v = MSC_DEM_SERVO_ALPHA (sigma_target - sigma) A
 * / (K dt + C); without contacts it moves into touch with the nearest grain. Speed capped (set_wall_servo).
 */
#define MSC_DEM_SERVO_ALPHA 0.25

/* Builds the DEM of a scene: its grains (fixed grains never move), its walls (fixed, moving at their
 * velocity or servo-controlled), one fixed plane wall at each face of a "wall" domain axis (appended after
 * the scene's walls, with the scene's default material), gravity, and periodic wrapping (minimum image) on
 * periodic axes. The contact forces of the initial configuration are computed here. */
int msc_dem_create(const msc_scene *scene, msc_dem **out, msc_error *err);
void msc_dem_destroy(msc_dem *d);

/* Critical time step of the stiffest, lightest pair in the scene, s:
 *   Hertz: the Rayleigh time pi R sqrt(rho/G) / (0.1631 nu + 0.8766) of the smallest grain of each material,
 *          scaled by sqrt(E*_self / E*_pair) for a stiffer partner (grain or wall) -- velocity independent;
 *   linear: sqrt(m* / k_n) of the lightest pair (the Verlet limit is 2 sqrt(m* / k_n)).
 * The step used is at most MSC_DEM_SAFETY times this (>= 15 steps per contact for both laws). */
double msc_dem_critical_step(const msc_dem *d);
/* Sub-cycles needed to cover one outer step: ceil(dt_outer / (MSC_DEM_SAFETY * critical)) (>= 1). When that
 * is above max_substeps, fails with a message naming the critical step, the outer step, their ratio and the
 * limit. */
int msc_dem_plan_substeps(const msc_dem *d, double dt_outer_si, int max_substeps, int *substeps,
                          msc_error *err);

/* One velocity-Verlet step of dt_si. external_force / external_torque: n_grains*3 (N, N m), applied during
 * this step in addition to the contacts and gravity, or NULL. */
int msc_dem_step(msc_dem *d, double dt_si, const double *external_force, const double *external_torque,
                 msc_error *err);
/* substeps steps of dt_outer_si / substeps with the same external forces. */
int msc_dem_advance(msc_dem *d, double dt_outer_si, int substeps, const double *external_force,
                    const double *external_torque, msc_error *err);

/* Accessors. Arrays are n_grains*3, owned by the DEM, valid until the next step. Positions are wrapped into
 * the domain on periodic axes. Forces and torques are the contact forces only (no gravity, no external). */
int msc_dem_n_grains(const msc_dem *d);
int msc_dem_n_walls(const msc_dem *d); /* scene walls + domain walls */
const double *msc_dem_positions(const msc_dem *d);
const double *msc_dem_velocities(const msc_dem *d);
const double *msc_dem_angular_velocities(const msc_dem *d);
const double *msc_dem_forces(const msc_dem *d);
const double *msc_dem_torques(const msc_dem *d);
const double *msc_dem_radii(const msc_dem *d);
double msc_dem_time(const msc_dem *d); /* s, sum of the steps taken */
long msc_dem_steps(const msc_dem *d);
double msc_dem_kinetic_energy(const msc_dem *d); /* J, translation + rotation */
double msc_dem_elastic_energy(const msc_dem *d); /* J, normal + tangential + rolling springs */
int msc_dem_n_contacts(const msc_dem *d);        /* grain-grain + grain-wall pairs with overlap > 0 */
double msc_dem_max_overlap(const msc_dem *d);    /* m, largest overlap of any contact */
/* Walls: the plane n.x = offset (offset moves with the wall), and the force the grains exert on it (N). */
int msc_dem_wall_state(const msc_dem *d, int wall, double normal[3], double *offset, double force_on_wall[3],
                       int *active);
/* A wall's velocity (m/s; a servo wall: the speed of its last step). Returns -1 for no such wall. */
int msc_dem_wall_velocity(const msc_dem *d, int wall, double velocity_si[3]);
/* Normal stress of the grains on a wall, Pa (compression positive): normal force / cross-section of the
 * sample box perpendicular to the wall's axis. */
double msc_dem_wall_normal_stress(const msc_dem *d, int wall);
/* Changes a wall's velocity (m/s; stops its servo) or servo target (Pa, compression positive; max_speed_si
 * <= 0 or NAN: 1e-3 smallest radius per step). */
int msc_dem_set_wall_velocity(msc_dem *d, int wall, const double velocity_si[3], msc_error *err);
int msc_dem_set_wall_servo(msc_dem *d, int wall, double target_stress_pa, double max_speed_si,
                           msc_error *err);
/* Frees walls: they no longer touch grains and no longer count in the sample box. */
int msc_dem_remove_walls(msc_dem *d, const int *idx, int n, msc_error *err);

/* Stress tensors (row-major 3x3, Pa, compression positive) over the sample volume V (msc_dem_sample_box):
 *   contact: Love-Weber, (1/V) [ sum_{grain pairs} f_AB (x) (x_B - x_A) + sum_{grain-wall} s f_wg (x) n_w ],
 *            f_AB the force on B from A, s the centre-plane distance, f_wg the wall's force on the grain;
 *   total:   from the wall forces, -(1/V) sum_{wall contacts} f_wg (x) (x_c - x_box_centre) -- for a pair of
 *            opposite walls the diagonal is the mean normal force per area of the pair.
 * Equal in static equilibrium without body forces. Either pointer may be NULL. */
void msc_dem_stress(const msc_dem *d, double total[9], double contact[9]);
/* The sample box: per axis, between two opposite axis-aligned active walls, else the domain. Returns V, m^3.
 */
double msc_dem_sample_box(const msc_dem *d, double lo[3], double hi[3]);

/* State blob for checkpoints: load into a DEM created from the same scene continues bit-identically. */
int msc_dem_save_state(const msc_dem *d, void **blob, size_t *size, msc_error *err); /* free(*blob) */
int msc_dem_load_state(msc_dem *d, const void *blob, size_t size, msc_error *err);

/* Grains over ranks (docs/scale-out.md section 4). Every rank holds the same DEM; with ranks set, a rank
 * integrates only the grains it owns (owner(x) == rank for the centre x) and evaluates only the contacts that
 * touch one of them (a pair across owners on both, in the list's (min id, max id) order, so both get the same
 * force bit for bit) and the wall contacts of its own grains. After the drift of each step the owners'
 * positions and half-step velocities are gathered (allgatherv over all ranks, in rank order, each rank's part
 * its own grains ascending); after the second kick their velocities, forces, torques, wall contacts and the
 * pairs whose first grain they own (contact history): so every rank again holds the whole state,
 * bit-identical to one DEM without ranks given the same external forces, and a grain that moved to another
 * owner (owners are taken again after msc_dem_step and at the end of msc_dem_advance: the rank the external
 * forces went to integrates a grain for all sub-steps) continues there with its history. Wall forces and
 * stresses are summed in grain order from the gathered contacts, so they are counted once and the servo moves
 * every rank's wall alike. External forces are read only for the grains a rank owns. */
typedef struct msc_dem_ranks {
  int rank, size;
  void *user;
  /* the rank owning a grain centred at x_si (every rank must answer the same) */
  int (*owner)(void *user, const double x_si[3]);
  /* collective over the ranks: all = the concatenation of every rank's mine (counts[r] bytes at displs[r]) */
  int (*allgatherv)(void *user, const void *mine, int n_mine, void *all, const int *counts, const int *displs,
                    msc_error *err);
  /* Optional, all four or none: ghost copies within an advance (docs/scale-out.md section 4). With them, the
   * sub-steps of msc_dem_advance before its last send each owned free grain's x, v, w only to the peers whose
   * subdomain a ball of MSC_DEM_GHOST_REACH around it meets (before or after the drift: a copy left behind
   * lies beyond the reach), the wall contacts in contact to every rank (sparse), and agree on the largest
   * speed with allreduce_max; the last sub-step (and one that rebuilds the Verlet list) gathers as above.
   * reaches: 1 when a ball of radius reach_si around x_si meets rank's subdomain (every rank answers alike).
   * peers: the other ranks whose subdomains lie within reach_si of this rank's (symmetric), at most max.
   * exchange: collective over the peers: n_send[k] bytes to peers[k]; from peers[k] recv[k] (malloc'd, the
   * caller frees) of n_recv[k] bytes. allreduce_max: v[0..n) = its largest value over the ranks. */
  int (*reaches)(void *user, const double x_si[3], double reach_si, int rank);
  int (*peers)(void *user, double reach_si, int *out, int max);
  int (*exchange)(void *user, int n_peers, const int *peers, const void *const *send, const int *n_send,
                  void **recv, int *n_recv, msc_error *err);
  int (*allreduce_max)(void *user, double *v, int n, msc_error *err);
} msc_dem_ranks;
/* The ghost reach in units of the largest radius, plus the Verlet skin: a partner in contact with an owned
 * grain lies within 2 r_max of it, and the owned grain within r_max of its subdomain during an advance (a
 * sub-step where one is farther gathers instead). */
#define MSC_DEM_GHOST_REACH_RADII 3.0
int msc_dem_set_ranks(msc_dem *d, const msc_dem_ranks *ranks, msc_error *err);
/* The owner of each grain (n_grains), NULL without ranks. */
const int *msc_dem_owners(const msc_dem *d);
/* Work done on this rank since creation: grain steps integrated (free grains owned), pair force evaluations.
 */
long msc_dem_integrated(const msc_dem *d);
long msc_dem_pairs_computed(const msc_dem *d);
/* Bytes this rank sent for the grains since msc_dem_set_ranks: gathers over all ranks (a part sent to each of
 * the other size - 1 ranks counts size - 1 times) and neighbour messages (ghosts); sub-steps done with
 * neighbour messages. */
void msc_dem_message_bytes(const msc_dem *d, long long *gather_bytes, long long *neighbour_bytes,
                           long *ghost_steps);

/* Packing generator (scene->packing): random insertion without overlap in a box, six walls, compaction with
 * gravity off and friction 0 by servo-controlled walls to the target porosity or confining stress (on a
 * softened copy of the material), relaxation with the real material. Replaces the scene's grains (must be
 * none) and appends six fixed walls at the final box (indices in packing.container_walls), centred in the
 * domain. Fails when the target cannot be reached or the final box does not fit in the domain. */
int msc_packing_generate(msc_scene *scene, msc_error *err);

/* Liquid bridges at contacts and near contacts (surface gap < seed_at_contacts.cutoff), one per grain pair,
 * minimum image on periodic axes, sorted by (i, j). Volumes: volume_each, or target_saturation S_r shared in
 * proportion to R_h^3 (R_h = 2 R_i R_j / (R_i + R_j)) so the total is S_r (V_domain - V_grains).
 * Nothing (0 bridges, *bridges NULL) when seeding is not enabled. *bridges is malloc'd (free it). */
int msc_dem_seed_at_contacts(const msc_scene *scene, msc_bridge **bridges, int *n_bridges, msc_error *err);

#ifdef __cplusplus
}
#endif
#endif
