/* DEM internals shared by dem.c, contact.c, packing.c and seed.c; not a public header. */
#ifndef MENISCUS_DEM_INTERNAL_H
#define MENISCUS_DEM_INTERNAL_H

#include <stdint.h>

#include "meniscus/dem.h"

/* Parameters of one pair of materials (grain-grain or grain-wall). */
typedef struct msc_dem_pair_params {
  int law;         /* msc_contact_law */
  double e_star;   /* Pa, 1 / ((1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b) */
  double g_star;   /* Pa, 1 / ((2 - nu_a)/G_a + (2 - nu_b)/G_b) */
  double friction; /* Coulomb, min of the two */
  double rolling;  /* rolling resistance, min of the two */
  double restitution;
  double gamma_n;   /* dimensionless damping: c = gamma_n sqrt(m* k(d)) */
  double kt_ratio;  /* linear: k_t / k_n = 4 G* / E* */
  double kn_linear; /* N/m, linear law, <= 0: derived from E* and R* */
} msc_dem_pair_params;

/* A candidate grain pair of the Verlet list (i < j) with its contact history and last forces. */
typedef struct msc_dem_pair {
  int i, j;
  int in_contact;
  double xi[3];        /* tangential spring displacement, m */
  double xr[3];        /* rolling spring angle, rad */
  double f[3];         /* contact force on i, N (on j: -f) */
  double ti[3], tj[3]; /* torques on i and j, N m */
  double branch[3];    /* x_j - x_i (minimum image), m */
  double delta;        /* overlap, m */
  double energy;       /* J, stored in the springs */
} msc_dem_pair;

/* A grain-wall contact (one slot per grain and wall). */
typedef struct msc_dem_wall_contact {
  int in_contact;
  double xi[3], xr[3];
  double f[3]; /* force of the wall on the grain, N */
  double t[3];
  double s;  /* centre-plane distance, m */
  double kn; /* normal tangent stiffness, N/m */
  double cn; /* normal damping coefficient, N s/m */
  double delta, energy;
} msc_dem_wall_contact;

typedef struct msc_dem_wall {
  double normal[3];
  double offset;      /* m */
  double velocity[3]; /* m/s */
  int servo;
  double servo_stress;    /* Pa */
  double servo_max_speed; /* m/s, <= 0: 1e-3 r_min per step */
  double servo_alpha;     /* gain, <= 0: MSC_DEM_SERVO_ALPHA */
  int mat;
  int active;
  double force[3];  /* force of the grains on the wall, N */
  double stiffness; /* summed normal tangent stiffness of its contacts, N/m */
  double damping;   /* summed normal damping coefficients, N s/m (the servo divides by K dt + C) */
  double gap_min;   /* m, smallest surface gap of a grain to the plane (negative: overlap) */
} msc_dem_wall;

struct msc_dem {
  int n, n_walls, n_scene_walls;
  double *x, *v, *w, *f, *t; /* n*3 */
  double *r, *m, *inertia;   /* n */
  unsigned char *fixed;
  int *mat; /* n, material index per grain */
  int n_mat;
  msc_material *mats;
  msc_dem_pair_params *pp; /* n_mat * n_mat */
  msc_dem_wall *walls;
  msc_dem_wall_contact *wc; /* n * n_walls */
  double origin[3], size[3];
  int periodic[3];
  double gravity[3];
  double r_min, r_max, skin;
  double local_damping; /* Cundall's non-viscous damping (packing only), 0 off */
  /* cell list */
  int nc[3];
  double cell[3];
  int *cell_start, *cell_items, *cell_of;
  int n_cells;
  /* Verlet list */
  msc_dem_pair *pairs, *pairs_old;
  int n_pairs, cap_pairs, cap_pairs_old;
  int *pair_start, *pair_start_old; /* n + 1 */
  int *pair_count;
  double disp_accum; /* m, summed max displacement since the last rebuild */
  int need_rebuild;
  double time;
  long steps;
  double dt_last;
  /* grains over ranks (msc_dem_set_ranks, docs/scale-out.md section 4); has_ranks 0: every grain here */
  int has_ranks;
  msc_dem_ranks ranks;
  int *owner;          /* n, the rank owning each grain (the cell of its centre), after the last step */
  unsigned char *mine; /* n, owner == this rank */
  double *sync_send, *sync_recv;
  size_t cap_send, cap_recv;
  int *sync_counts, *sync_displs; /* ranks.size */
  long integrated;                /* grain steps this rank integrated (free grains it owned) */
  long pairs_computed;            /* pair force evaluations on this rank */
  /* ghost copies within an advance (the optional callbacks of msc_dem_ranks) */
  int ghosts;             /* the callbacks are given */
  double *x_prev;         /* n*3, owned grains' positions before the drift of a ghost sub-step */
  long long bytes_gather; /* bytes sent by the gathers over all ranks (times the size - 1 receivers) */
  long long bytes_ghost;  /* bytes sent in neighbour messages */
  long ghost_steps;       /* sub-steps done with neighbour messages */
};

enum { MSC_DEM_NO_DOMAIN_WALLS = 1 };

int msc_dem__create_ex(const msc_scene *scene, int flags, msc_dem **out, msc_error *err);
/* Replaces the material of every grain (n entries) and wall (n_walls entries, NULL keeps them). */
int msc_dem__set_materials(msc_dem *d, const msc_material *grain_mats, const msc_material *wall_mats,
                           msc_error *err);
/* Pair parameters of two materials (restitution calibrated). */
int msc_dem__pair_params(const msc_material *a, const msc_material *b, msc_dem_pair_params *p,
                         msc_error *err);
/* Dimensionless damping for restitution e: Hertz (integrated, clamped) or linear (closed form). */
double msc_dem__gamma_for_restitution(int law, double e);
/* Restitution of the dimensionless equation for a given gamma (used by the calibration and the tests). */
double msc_dem__restitution_of_gamma(int law, double gamma, double *contact_time);
/* Recomputes contact forces at the current state (no spring increments). */
void msc_dem__refresh_forces(msc_dem *d);

/* What the packing generator did (bench and tests). */
typedef struct msc_packing_stats {
  long steps_compaction, steps_relaxation;
  double e_pack;        /* Pa, softened modulus of the compaction */
  double dt_compaction; /* s */
  double dt_relaxation; /* s */
} msc_packing_stats;
int msc_packing__generate_ex(msc_scene *scene, msc_packing_stats *stats, msc_error *err);

/* splitmix64-seeded xoshiro256** (no global state). */
typedef struct msc_rng {
  uint64_t s[4];
} msc_rng;
void msc_rng_seed(msc_rng *g, uint64_t seed);
uint64_t msc_rng_next(msc_rng *g);
double msc_rng_uniform(msc_rng *g); /* [0, 1) */

#endif
