/* The scene model: everything a job spec describes, in SI units (m, s, kg/m^3, Pa s, N/m, m^3, Pa).
 * api/spec.c fills it from JSON; engine/scene/validate.c checks its physical sanity; the engine only reads
 * it. Unset optional numbers are NAN (test with isnan) unless a default is stated; msc_scene_init sets
 * defaults. */
#ifndef MENISCUS_SCENE_H
#define MENISCUS_SCENE_H

#include <stdbool.h>
#include <stdint.h>

#include "meniscus/error.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum msc_boundary { MSC_BOUNDARY_PERIODIC = 0, MSC_BOUNDARY_WALL = 1 } msc_boundary;

typedef struct msc_material {
  double young_modulus;    /* Pa; default 7.0e10 (glass/quartz-like) */
  double poisson_ratio;    /* default 0.25 */
  double friction;         /* Coulomb coefficient; default 0.5 */
  double density;          /* kg/m^3; default 2650 */
  double restitution;      /* normal coefficient of restitution in (0, 1]; default 0.5 (1 = no damping) */
  double rolling_friction; /* dimensionless rolling resistance coefficient; default 0 (off) */
  /* added by issue 5 (DEM): the contact law and, for the linear law, the normal contact stiffness */
  int contact_law;         /* msc_contact_law; default MSC_CONTACT_HERTZ_MINDLIN (0) */
  double stiffness_normal; /* N/m, linear law only; NAN or <= 0: Hertz tangent stiffness at d = 1e-3 R* */
} msc_material;

/* added by issue 5: a pair uses the linear law when either side's material asks for it */
typedef enum msc_contact_law { MSC_CONTACT_HERTZ_MINDLIN = 0, MSC_CONTACT_LINEAR = 1 } msc_contact_law;

typedef struct msc_grain {
  double center[3];           /* m */
  double radius;              /* m */
  double velocity[3];         /* m/s, default 0 */
  double angular_velocity[3]; /* rad/s, default 0 */
  bool fixed;                 /* default false */
  msc_material material;      /* default: the scene's default material */
  double contact_angle_deg;   /* NAN: the scene's contact_angle_deg */
} msc_grain;

/* A plane n.x = offset; n is a unit normal pointing into the region the grains occupy. */
typedef struct msc_wall {
  double normal[3];
  double offset;            /* m */
  double velocity[3];       /* m/s, default 0 */
  bool servo;               /* stress-servoed along its normal */
  double servo_stress;      /* Pa (compressive positive), valid when servo */
  msc_material material;    /* default: the scene's default material */
  double contact_angle_deg; /* NAN: the scene's */
} msc_wall;

typedef struct msc_fluid {
  double density;   /* kg/m^3 */
  double viscosity; /* dynamic, Pa s */
} msc_fluid;

typedef struct msc_packing {
  bool enabled;
  int count;
  double diameter_min, diameter_max; /* m */
  uint64_t seed;
  double target_porosity;  /* NAN if unset */
  double confining_stress; /* Pa, NAN if unset */
  int container_walls[6];  /* added by issue 5: indices in scene walls of the six walls msc_packing_generate
                              adds */
  bool generated; /* (dem) set by msc_packing_generate: the scene's grains and container walls are its
                     output, so grains + packing is then no contradiction */
} msc_packing;

typedef struct msc_bridge {
  int grains[2];
  double volume; /* m^3 */
} msc_bridge;

typedef struct msc_droplet {
  double center[3];
  double radius;
} msc_droplet;

typedef struct msc_seed_at_contacts {
  bool enabled;
  double cutoff;            /* m: seed a drop where the surface gap is below this */
  double volume_each;       /* m^3, NAN if unset */
  double target_saturation; /* NAN if unset */
} msc_seed_at_contacts;

/* The sample region over which the degree of saturation and the water content are taken (docs/observables.md,
 * "The sample region"): S_r = V_w / V_void and theta_w = V_w / V_total with V_void the fluid volume and
 * V_total the volume of this box, V_w all the liquid. */
typedef enum msc_region_rule {
  MSC_REGION_AUTO = 0, /* default: the packing's box with a packing, else the domain */
  MSC_REGION_DOMAIN,   /* "domain": the whole domain */
  MSC_REGION_PACKING,  /* "packing": the box the packing's six walls enclosed when compaction ended */
  MSC_REGION_BOX       /* {"lo": [...], "hi": [...]}: an explicit box in m */
} msc_region_rule;

typedef struct msc_saturation_region {
  msc_region_rule rule;
  double lo[3], hi[3]; /* m, MSC_REGION_BOX only (NAN otherwise) */
} msc_saturation_region;

typedef enum msc_lattice_kind {
  MSC_LATTICE_D3Q19 = 0,
  MSC_LATTICE_D3Q27 = 1,
  MSC_LATTICE_D3Q7 = 2,
  MSC_LATTICE_D3Q15 = 3
} msc_lattice_kind;

typedef enum msc_collision_kind {
  MSC_COLLISION_MRT = 0, /* moment-space relaxation, ghost moments at rate 1 (docs/model.md) */
  MSC_COLLISION_BGK = 1  /* fallback, not stable at high density ratio with low viscosity */
} msc_collision_kind;

typedef enum msc_viscosity_interp { MSC_VISC_LINEAR = 0, MSC_VISC_HARMONIC = 1 } msc_viscosity_interp;

typedef struct msc_numerics {
  double cells_per_radius; /* lattice cells per smallest grain radius (or per domain/16 when no grains) */
  double dx;               /* m; NAN: derived from cells_per_radius */
  double interface_width_cells;   /* W, default 4 */
  msc_lattice_kind lattice;       /* D3Q19 (default) or D3Q27 */
  msc_lattice_kind phase_lattice; /* D3Q7 (default) or D3Q15 */
  msc_collision_kind collision;   /* MRT default */
  msc_viscosity_interp viscosity_interpolation;
  bool link_force; /* "interface_force": "link": F_link instead of F_p + F_mu (docs/model.md 3.1); off */
  double equilibrium_tolerance; /* residual (relative change per 200 steps) that ends 'equilibrate'; 1e-4 */
  long max_steps_per_stage;     /* default 20000 */
  double runaway_speed_lat;     /* divergence guard: a speed above this (cells/step) stops the run; 0.35 */
  /* lattice-unit choices of capillary scaling (docs/model.md, units); defaults in msc_scene_init */
  double surface_tension_lattice; /* sigma_lat, default 0.01 */
  double tau_liquid;              /* relaxation time of the liquid, default 0.8 */
  double mobility_lattice;        /* M of the Allen-Cahn equation, default 0.05 */
  double density_ratio_lattice;   /* NAN: use the SI ratio rho_l/rho_g */
} msc_numerics;

typedef enum msc_stage_kind {
  MSC_STAGE_EQUILIBRATE = 0,
  MSC_STAGE_RUN,
  MSC_STAGE_HOLD,
  MSC_STAGE_CONDENSE,
  MSC_STAGE_EVAPORATE,
  MSC_STAGE_REMOVE_WALLS,
  MSC_STAGE_COMPACT,
  MSC_STAGE_WETTING_PATH,
  MSC_STAGE_DRYING_PATH
} msc_stage_kind;

typedef struct msc_stage {
  msc_stage_kind kind;
  char name[64];        /* label used in results; default: the stage keyword */
  double to_volume;     /* m^3, NAN if unset (condense/evaporate) */
  double to_saturation; /* NAN if unset (condense/evaporate) */
  int increments;       /* condense/evaporate: number of volume increments, default 4 */
  double duration;      /* s, NAN if unset (run/hold) */
  long steps;           /* lattice steps, 0 if unset (run/hold) */
  int *walls;           /* remove_walls: indices into scene walls; NULL with n_walls = -1 means all */
  int n_walls;
  double *saturations; /* wetting_path / drying_path targets */
  int n_saturations;
  double stress;    /* compact: target confining stress, Pa; NAN if unset */
  double tolerance; /* NAN: numerics.equilibrium_tolerance */
  long max_steps;   /* 0: numerics.max_steps_per_stage */
} msc_stage;

typedef enum msc_field_bits {
  MSC_FIELD_PHI = 1u << 0,
  MSC_FIELD_PRESSURE = 1u << 1,
  MSC_FIELD_VELOCITY = 1u << 2,
  MSC_FIELD_SOLID = 1u << 3
} msc_field_bits;

typedef enum msc_snapshot_mode {
  MSC_SNAPSHOT_NONE = 0,
  MSC_SNAPSHOT_STAGE_END,
  MSC_SNAPSHOT_EVERY
} msc_snapshot_mode;

typedef struct msc_record_spec {
  long every_steps; /* default 200 */
  msc_snapshot_mode snapshot_mode;
  long snapshot_every_steps;
  unsigned snapshot_fields; /* msc_field_bits */
  bool grains;              /* per-grain datasets, default true when there are grains */
  bool clusters;            /* flood-fill cluster statistics, default true for two fluids */
  bool stress;              /* stress tensors, default true when there are grains */
} msc_record_spec;

typedef enum msc_device_kind { MSC_DEVICE_AUTO = 0, MSC_DEVICE_CPU = 1, MSC_DEVICE_CUDA = 2 } msc_device_kind;

typedef struct msc_device {
  msc_device_kind kind;
  int index; /* for cuda:N; -1 = any */
} msc_device;

typedef struct msc_scene {
  char name[128];
  /* domain */
  double size[3];   /* m */
  double origin[3]; /* m, default 0 */
  msc_boundary boundary[3];
  /* fluids: n_fluids = 0 (dry: DEM alone), 1 (liquid only: hydrodynamics alone) or 2 (liquid + gas) */
  int n_fluids;
  msc_fluid liquid, gas;
  double surface_tension; /* N/m */
  /* solids */
  msc_grain *grains;
  int n_grains;
  msc_wall *walls;
  int n_walls;
  msc_packing packing;
  msc_material default_material;
  double contact_angle_deg; /* default for every solid surface, default 90 */
  /* initial water */
  msc_bridge *bridges;
  int n_bridges;
  msc_droplet *droplets;
  int n_droplets;
  msc_seed_at_contacts seed_at_contacts;
  bool saturated;                          /* water.fill = "saturated": every pore full of liquid at start */
  msc_saturation_region saturation_region; /* scene.saturation_region; default MSC_REGION_AUTO */
  double gravity[3];                       /* m/s^2, default 0 */
  msc_numerics numerics;
  msc_stage *stages;
  int n_stages;
  msc_record_spec record;
  msc_device device;
  int ranks;       /* MPI ranks asked for, default 1 */
  char *spec_json; /* the submitted JSON text (owned), stored in results under /spec; may be NULL */
} msc_scene;

/* Fills defaults (no grains, no stages, periodic unit box of 1 mm, no fluids). */
void msc_scene_init(msc_scene *scene);
/* Frees every owned array and string; leaves the struct re-initialised. */
void msc_scene_free(msc_scene *scene);
/* Deep copy. */
int msc_scene_copy(msc_scene *dst, const msc_scene *src, msc_error *err);

/* Physical sanity of a filled scene (grains inside the domain, no deep overlaps of fixed grains, volumes > 0,
 * bridge grain indices in range ...). Paths in err are JSON pointers into the spec. */
int msc_scene_validate(const msc_scene *scene, msc_error *err);

/* Helpers shared by validation, units and plan. */
double msc_scene_min_radius(const msc_scene *scene);                     /* NAN without grains */
double msc_scene_grain_contact_angle(const msc_scene *scene, int grain); /* degrees, resolved */
const char *msc_stage_kind_name(msc_stage_kind kind);
/* The sample region as it resolves now (docs/observables.md): the rule it resolved to (AUTO becomes PACKING
 * or DOMAIN) and its box in m. Returns false (lo, hi NAN) while the box is not known: a packing not generated
 * yet. */
bool msc_scene_saturation_box(const msc_scene *scene, msc_region_rule *rule, double lo[3], double hi[3]);
const char *msc_region_rule_name(msc_region_rule rule); /* "domain", "packing", "box" ("auto") */
/* Volume of the sphere (centre c, radius r) inside the box [lo, hi], in m^3. An axis with periodic[a] counts
 * the sphere's images along it; an axis the box spans whole (lo..hi = the period) is then not cut. */
double msc_sphere_box_volume(const double c[3], double r, const double lo[3], const double hi[3],
                             const bool periodic[3], const double period[3]);
/* Pore volume of the sample region: the box's volume minus the grains' volume inside it (contacts' overlaps
 * ignored), m^3; NAN while the box is not known. */
double msc_scene_sample_pore_volume(const msc_scene *scene);
bool msc_scene_has_free_grains(const msc_scene *scene);

#ifdef __cplusplus
}
#endif
#endif
