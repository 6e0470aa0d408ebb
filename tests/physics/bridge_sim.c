/* Bridge scenes through the backend directly (see bridge_sim.h). */
#include "bridge_sim.h"

#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "couple/water_init.h"
#include "meniscus/plan.h"
#include "meniscus/scene.h"
#include "observe/fluid_observables.h"
#include "oracle/young_laplace.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void bridge_numerics_default(bridge_numerics *n) {
  memset(n, 0, sizeof *n);
  n->width = 4.0;
  n->sigma = 0.01;
  n->mobility = 0.05;
  n->nu = 0.1;
  n->density_ratio = 1000.0;
  n->max_steps = 40000;
  n->window = 250;
  n->force_tol = 2e-4;
  const char *wd = getenv("BRIDGE_WIDTH"); /* interface width override (sweeps) */
  if (wd && atof(wd) > 0.0) n->width = atof(wd);
  const char *w = getenv("BRIDGE_MAX_WALL_S");
  n->max_wall_s = w ? atof(w) : 0.0;
  n->speed_tol =
      2e-3; /* 2 % of the capillary velocity sigma / (rho_l nu) = 0.1: above the spurious currents */
}

typedef struct sim {
  const msc_backend_ops *ops;
  msc_lattice_params lat;
  msc_plan plan;
  msc_backend *b;
  msc_solid_sphere sph[3];
  int ns;
  size_t cells;
  double *phi, *p, *solid_d;
  uint8_t *solid;
  int32_t *owner;
  /* quarter triplet: lattice sphere 0 is the bottom-right grain (its mirror is the bottom-left grain, index
   * 2 of the full scene), lattice sphere 1 the upper grain (its own mirror) */
  bool mirror_x;
} sim;

static void sim_free(sim *s) {
  if (s->b) s->ops->destroy(s->b);
  free(s->phi);
  free(s->p);
  free(s->solid_d);
  free(s->solid);
  free(s->owner);
  memset(s, 0, sizeof *s);
}

static void lattice_params(msc_lattice_params *l, const int n[3], const bridge_numerics *num) {
  memset(l, 0, sizeof *l);
  for (int d = 0; d < 3; d++) {
    l->n[d] = n[d];
    l->boundary[d] = MSC_BOUNDARY_PERIODIC;
  }
  l->dx_si = 1.0;
  l->dt_si = 1.0;
  l->n_fluids = 2;
  l->rho_liquid_lat = 1.0;
  l->rho_gas_lat = 1.0 / num->density_ratio;
  l->nu_liquid_lat = l->nu_gas_lat = num->nu;
  l->tau_liquid = l->tau_gas = 3.0 * num->nu + 0.5;
  l->sigma_lat = num->sigma;
  l->width_lat = num->width;
  l->mobility_lat = num->mobility;
  l->tau_phase = num->mobility / 0.25 + 0.5; /* D3Q7, cs^2 = 1/4 */
  l->beta_lat = 12.0 * num->sigma / num->width;
  l->kappa_lat = 1.5 * num->sigma * num->width;
  l->lattice = MSC_LATTICE_D3Q19;
  l->phase_lattice = MSC_LATTICE_D3Q7;
  l->collision = MSC_COLLISION_MRT;
  l->viscosity_interpolation = MSC_VISC_LINEAR;
  l->force_scale_si = l->pressure_scale_si = l->velocity_scale_si = l->volume_scale_si = l->mass_scale_si =
      1.0;
}

/* Creates the backend with the spheres and the initial water (bridges between the listed pairs). */
static int sim_start(sim *s, const int n[3], bool walls, const msc_solid_sphere *sph, int ns, int ns_lattice,
                     const int (*pairs)[2], const double *volumes, int n_bridges, const bridge_numerics *num,
                     char *msg, int msg_n) {
  msc_error err;
  memset(s, 0, sizeof *s);
  /* BRIDGE_BACKEND=cuda runs the same scenes on the CUDA backend (when built with it) */
  const char *which = getenv("BRIDGE_BACKEND");
  s->ops = &msc_backend_cpu;
  if (which && strcmp(which, "cuda") == 0) {
    if (!msc_backend_cuda()) {
      snprintf(msg, (size_t)msg_n, "BRIDGE_BACKEND=cuda but this build has no CUDA backend");
      return -1;
    }
    s->ops = msc_backend_cuda();
  }
  lattice_params(&s->lat, n, num);
  if (walls)
    for (int d = 0; d < 3; d++) s->lat.boundary[d] = MSC_BOUNDARY_WALL;
  /* spheres 0 .. ns_lattice-1 are solids of the lattice; the others only shape the initial water (mirror
   * images beyond a symmetry wall) */
  s->ns = ns_lattice;
  memcpy(s->sph, sph, (size_t)ns * sizeof *sph);
  s->cells = (size_t)n[0] * n[1] * n[2];
  memset(&s->plan, 0, sizeof s->plan);
  s->plan.lattice = s->plan.phase_field = s->plan.solids = s->plan.wetting = s->plan.grain_forces = true;
  s->plan.volume_change = s->plan.clusters = true;
  s->plan.q_hydro = 19;
  s->plan.q_phase = 7;
  s->plan.cells = s->cells;
  s->phi = malloc(s->cells * sizeof *s->phi);
  s->p = malloc(s->cells * sizeof *s->p);
  s->solid_d = malloc(s->cells * sizeof *s->solid_d);
  s->solid = malloc(s->cells);
  s->owner = malloc(s->cells * sizeof *s->owner);
  if (!s->phi || !s->p || !s->solid_d || !s->solid || !s->owner) {
    snprintf(msg, (size_t)msg_n, "out of memory for %zu cells", s->cells);
    return -1;
  }
  if (num->threads > 0) omp_set_num_threads(num->threads);
  if (s->ops->create(&s->lat, &s->plan, 0, &s->b, &err)) goto fail;
  msc_solids so;
  memset(&so, 0, sizeof so);
  so.spheres = s->sph;
  so.n_spheres = ns_lattice;
  for (int d = 0; d < 3; d++) so.face_contact_angle_deg[d][0] = so.face_contact_angle_deg[d][1] = 90.0;
  if (s->ops->set_solids(s->b, &so, &err)) goto fail;
  /* initial water from the engine's own initialiser, the scene given in lattice units */
  msc_scene sc;
  msc_scene_init(&sc);
  sc.n_fluids = 2;
  msc_grain grains[3];
  msc_bridge bridges[3];
  memset(grains, 0, sizeof grains);
  for (int k = 0; k < ns; k++) {
    for (int d = 0; d < 3; d++) grains[k].center[d] = sph[k].center[d];
    grains[k].radius = sph[k].radius;
    grains[k].fixed = true;
    grains[k].contact_angle_deg = sph[k].contact_angle_deg;
  }
  for (int k = 0; k < n_bridges; k++) {
    bridges[k].grains[0] = pairs[k][0];
    bridges[k].grains[1] = pairs[k][1];
    bridges[k].volume = volumes[k];
  }
  sc.grains = grains;
  sc.n_grains = ns;
  sc.bridges = bridges;
  sc.n_bridges = n_bridges;
  int rc = msc_water_init_phi(&sc, &s->lat, s->phi, &err);
  sc.grains = NULL;
  sc.bridges = NULL;
  sc.n_grains = sc.n_bridges = 0;
  msc_scene_free(&sc);
  if (rc) goto fail;
  if (s->ops->init_fields(s->b, s->phi, NULL, &err)) goto fail;
  if (s->ops->fetch_field(s->b, MSC_FIELD_SOLID, s->solid_d, &err)) goto fail;
  for (size_t i = 0; i < s->cells; i++) {
    s->solid[i] = s->solid_d[i] != 0.0;
    s->owner[i] = -1;
  }
  /* owner of each solid cell: the sphere containing its centre (minimum image) */
  for (int z = 0; z < n[2]; z++)
    for (int y = 0; y < n[1]; y++)
      for (int x = 0; x < n[0]; x++) {
        size_t i = ((size_t)z * n[1] + y) * n[0] + x;
        if (!s->solid[i]) continue;
        const double c[3] = {x + 0.5, y + 0.5, z + 0.5};
        for (int k = 0; k < ns_lattice; k++) {
          double r2 = 0.0;
          for (int d = 0; d < 3; d++) {
            double dd = c[d] - sph[k].center[d];
            if (!walls) dd -= n[d] * floor(dd / n[d] + 0.5);
            r2 += dd * dd;
          }
          if (r2 < sph[k].radius * sph[k].radius) {
            s->owner[i] = k;
            break;
          }
        }
      }
  return 0;
fail:
  snprintf(msg, (size_t)msg_n, "%s", err.message);
  return -1;
}

static int sim_observe(sim *s, bridge_state *st, char *msg, int msg_n) {
  msc_error err;
  double f[9], fp[9], fv[9], tq[9];
  msc_reduction red;
  memset(&red, 0, sizeof red);
  red.force = f;
  red.force_pressure = fp;
  red.force_viscous = fv;
  red.torque = tq;
  if (s->ops->reduce(s->b, &red, &err)) goto fail;
  st->volume = red.volume_liquid;
  st->max_speed = red.max_speed;
  memcpy(st->force, f, sizeof(double) * 3 * (size_t)s->ns);
  memcpy(st->force_pressure, fp, sizeof(double) * 3 * (size_t)s->ns);
  memcpy(st->force_viscous, fv, sizeof(double) * 3 * (size_t)s->ns);
  if (!red.finite) {
    snprintf(msg, (size_t)msg_n, "non-finite field");
    return -1;
  }
  if (s->ops->fetch_field(s->b, MSC_FIELD_PHI, s->phi, &err)) goto fail;
  if (s->ops->fetch_field(s->b, MSC_FIELD_PRESSURE, s->p, &err)) goto fail;
  msc_cluster_grid g;
  memset(&g, 0, sizeof g);
  for (int d = 0; d < 3; d++) {
    g.n[d] = s->lat.n[d];
    g.periodic[d] = s->lat.boundary[d] == MSC_BOUNDARY_PERIODIC;
  }
  g.solid = s->solid;
  g.solid_owner = s->owner;
  g.n_grains = s->ns;
  msc_clusters liq, gas;
  if (msc_clusters_find(&g, s->phi, true, &liq, &err)) goto fail;
  if (msc_clusters_find(&g, s->phi, false, &gas, &err)) {
    msc_clusters_free(&liq);
    goto fail;
  }
  st->n_liquid = liq.count;
  st->n_gas = gas.count;
  st->regime = msc_regime_classify(&liq, &gas);
  st->max_grains_touched = 0;
  bool *at_mirror = NULL;
  if (s->mirror_x && liq.count > 0) {
    at_mirror = calloc((size_t)liq.count, sizeof *at_mirror);
    if (!at_mirror) {
      msc_clusters_free(&liq);
      msc_clusters_free(&gas);
      snprintf(msg, (size_t)msg_n, "out of memory");
      return -1;
    }
    for (int z = 0; z < s->lat.n[2]; z++)
      for (int y = 0; y < s->lat.n[1]; y++) {
        int32_t l = liq.label[((size_t)z * s->lat.n[1] + y) * s->lat.n[0]];
        if (l >= 0) at_mirror[l] = true;
      }
  }
  /* specks (phi just above 1/2 in staircase corners, condensation on the wetting layer) are not bridges: the
   * counts below take clusters holding at least 5 % of the liquid (a bridge of the triplet holds ~1/3) */
  const double v_min_cluster = 0.05 * liq.total_volume;
  int n_sig = 0;
  for (int l = 0; l < liq.count; l++) n_sig += liq.volume[l] >= v_min_cluster;
  st->n_liquid = n_sig;
  for (int l = 0; l < liq.count; l++) {
    if (liq.volume[l] < v_min_cluster) continue;
    int touched = liq.n_grains_touched[l];
    if (at_mirror && at_mirror[l]) {
      /* the cluster joins its mirror image across x = 0: the bottom-right grain brings the bottom-left one */
      for (int k = liq.grains_offset[l]; k < liq.grains_offset[l + 1]; k++)
        if (liq.grains[k] == 0) touched++;
    }
    if (touched > st->max_grains_touched) st->max_grains_touched = touched;
  }
  if (at_mirror) {
    /* the regime with mirrored grain counts: funicular needs >= 3 grains in one cluster */
    if (st->regime == MSC_REGIME_PENDULAR && st->max_grains_touched >= 3) st->regime = MSC_REGIME_FUNICULAR;
    /* clusters not touching the mirror have a separate image: count them twice */
    int nl = 0;
    for (int l = 0; l < liq.count; l++)
      if (liq.volume[l] >= v_min_cluster) nl += at_mirror[l] ? 1 : 2;
    st->n_liquid = nl;
  }
  free(at_mirror);
  const char *dump = getenv("BRIDGE_DUMP");
  if (dump && *dump) { /* diagnostics: phi, pressure, liquid labels as raw doubles/int32 */
    FILE *fd = fopen(dump, "wb");
    if (fd) {
      fwrite(s->lat.n, sizeof(int), 3, fd);
      fwrite(s->phi, sizeof(double), s->cells, fd);
      fwrite(s->p, sizeof(double), s->cells, fd);
      fwrite(s->solid, 1, s->cells, fd);
      fwrite(liq.label, sizeof(int32_t), s->cells, fd);
      fclose(fd);
    }
  }
  int rc = msc_fluid_suction(&g, s->phi, s->p, &liq, &gas, &st->suction, &err);
  if (!rc) rc = msc_fluid_sharp_volume(&g, s->phi, s->lat.width_lat, &st->volume_sharp, &err);
  msc_clusters_free(&liq);
  msc_clusters_free(&gas);
  if (rc) goto fail;
  return 0;
fail:
  snprintf(msg, (size_t)msg_n, "%s", err.message);
  return -1;
}

/* Steps until the forces and the velocity are steady: the relative change of the force vector (all grains)
 * over one window below force_tol and max |u| below speed_tol, in two consecutive windows; or max_steps. */
/* A volume increment as the protocol applies it (engine/protocol/stages.c): one change_volume call moves the
 * interface by at most MSC_VOLUME_SHIFT_MAX cells, the rest follows in pieces 100 steps apart. */
static int sim_change_volume(sim *s, double dv, char *msg, int msg_n) {
  double added = 0.0;
  for (int piece = 0; piece < 1000; piece++) {
    double applied = 0.0;
    msc_error err;
    if (piece > 0 && s->ops->step(s->b, 100, &err)) {
      snprintf(msg, (size_t)msg_n, "%s", err.message);
      return -1;
    }
    if (s->ops->change_volume(s->b, dv - added, &applied, &err)) {
      snprintf(msg, (size_t)msg_n, "%s", err.message);
      return -1;
    }
    added += applied;
    if (fabs(dv - added) <= 1e-9 * fabs(dv) || fabs(applied) <= 1e-12 * fabs(dv)) return 0;
  }
  return 0;
}

static int sim_equilibrate(sim *s, const bridge_numerics *num, bridge_state *st, char *msg, int msg_n) {
  msc_error err;
  double t0 = now_s();
  double prev[9] = {0};
  int calm = 0;
  long steps = 0;
  st->converged = false;
  while (steps < num->max_steps) {
    if (s->ops->step(s->b, num->window, &err)) {
      snprintf(msg, (size_t)msg_n, "%s", err.message);
      return -1;
    }
    steps += num->window;
    double f[9], fp[9], fv[9], tq[9];
    msc_reduction red;
    memset(&red, 0, sizeof red);
    red.force = f;
    red.force_pressure = fp;
    red.force_viscous = fv;
    red.torque = tq;
    if (s->ops->reduce(s->b, &red, &err)) {
      snprintf(msg, (size_t)msg_n, "%s", err.message);
      return -1;
    }
    if (!red.finite) {
      snprintf(msg, (size_t)msg_n, "non-finite field after %ld steps", steps);
      return -1;
    }
    double dn = 0.0, fn = 0.0;
    for (int i = 0; i < 3 * s->ns; i++) {
      dn += (f[i] - prev[i]) * (f[i] - prev[i]);
      fn += f[i] * f[i];
      prev[i] = f[i];
    }
    double rel = fn > 0.0 ? sqrt(dn / fn) : 0.0;
    if (num->verbose)
      fprintf(stderr, "    step %6ld  |F| %.6g  rel.change %.3g  max|u| %.3g  V %.6g\n", steps, sqrt(fn), rel,
              red.max_speed, red.volume_liquid);
    calm = (rel < num->force_tol && red.max_speed < num->speed_tol) ? calm + 1 : 0;
    if (calm >= 2) {
      st->converged = true;
      break;
    }
    if (num->max_wall_s > 0.0 && now_s() - t0 > num->max_wall_s) break;
  }
  st->steps = steps;
  st->wall_s = now_s() - t0;
  return sim_observe(s, st, msg, msg_n);
}

int doublet_run(const doublet_case *dc, const bridge_numerics *num, doublet_result *out, char *msg,
                int msg_n) {
  memset(out, 0, sizeof *out);
  const double R = dc->radius, h = dc->gap;
  const int margin = 6;
  int n[3];
  msc_solid_sphere sph[2];
  memset(sph, 0, sizeof sph);
  double scale = 1.0;
  if (dc->octant) {
    /* sphere 0 at x = h/2 + R on the edge y = z = 0; its mirror image (water only) at x = -(h/2 + R) */
    n[0] = (int)ceil(0.5 * h + 2.0 * R) + margin;
    n[1] = n[2] = (int)ceil(R) + margin;
    for (int k = 0; k < 2; k++) {
      sph[k].center[0] = (k == 0 ? 1.0 : -1.0) * (R + 0.5 * h);
      sph[k].radius = R;
      sph[k].contact_angle_deg = dc->theta_deg;
    }
    scale = 8.0;
  } else {
    n[0] = (int)ceil(4.0 * R + h) + 2 * margin;
    n[1] = n[2] = (int)ceil(2.0 * R) + 2 * margin;
    for (int k = 0; k < 2; k++) {
      sph[k].center[0] = 0.5 * n[0] + (k == 0 ? -1.0 : 1.0) * (R + 0.5 * h);
      sph[k].center[1] = 0.5 * n[1];
      sph[k].center[2] = 0.5 * n[2];
      sph[k].radius = R;
      sph[k].contact_angle_deg = dc->theta_deg;
    }
  }
  const int pairs[1][2] = {{0, 1}};
  const double v_dom = dc->volume / scale;
  sim s;
  double t0 = now_s();
  if (sim_start(&s, n, dc->octant, sph, 2, dc->octant ? 1 : 2, pairs, &v_dom, 1, num, msg, msg_n)) {
    sim_free(&s);
    return -1;
  }
  int rc = sim_equilibrate(&s, num, &out->eq, msg, msg_n);
  if (rc == 0 && dc->octant) {
    /* the LBM's own neck: area = sum of phi over the first layer off the mid-plane wall (x = 1/2), x4 */
    double a = 0.0;
    for (int z = 0; z < n[2]; z++)
      for (int y = 0; y < n[1]; y++) {
        size_t i = ((size_t)z * n[1] + y) * n[0];
        if (!s.solid[i]) a += s.phi[i];
      }
    /* the tanh profile adds pi^3 W^2 / 48 to the area of phi over a disc (its second moment) */
    double area = 4.0 * a - M_PI * M_PI * M_PI * num->width * num->width / 48.0;
    out->neck_radius = area > 0.0 ? sqrt(area / M_PI) : 0.0;
  }
  sim_free(&s);
  if (rc) return -1;
  memcpy(out->n, n, sizeof n);
  const bridge_state *e = &out->eq;
  double fvis;
  if (dc->octant) {
    /* the quarter of sphere 0 in the box carries a quarter of its force; attraction pulls it towards -x */
    out->force = -4.0 * e->force[0];
    out->force_pressure = -4.0 * e->force_pressure[0];
    fvis = -4.0 * e->force_viscous[0];
  } else {
    /* along x: grain 0 (left) is pulled towards +x by an attractive bridge */
    out->force = 0.5 * (e->force[0] - e->force[3]);
    out->force_pressure = 0.5 * (e->force_pressure[0] - e->force_pressure[3]);
    fvis = 0.5 * (e->force_viscous[0] - e->force_viscous[3]);
  }
  out->force_tension = out->force - out->force_pressure - fvis;
  out->suction = e->suction;
  out->volume = e->volume_sharp * scale;
  out->volume_phi_sum = e->volume * scale;
  /* gorge evaluation with the LBM's own neck and suction: checks force reduction and suction against each
   * other, independently of the oracle */
  out->force_gorge = dc->octant ? 2.0 * M_PI * num->sigma * out->neck_radius +
                                      M_PI * out->neck_radius * out->neck_radius * out->suction
                                : NAN;
  msc_yl_input in = {R, h, dc->theta_deg, out->volume, num->sigma};
  msc_yl_solution yl;
  msc_error err;
  if (msc_yl_bridge_solve(&in, &yl, &err)) {
    snprintf(msg, (size_t)msg_n, "oracle: %s", err.message);
    return -1;
  }
  out->yl_force = yl.force_total;
  out->yl_force_pressure = yl.force_pressure;
  out->yl_force_tension = yl.force_tension;
  out->yl_suction = yl.suction;
  out->yl_delta_deg = yl.half_filling_angle_rad * 180.0 / M_PI;
  out->yl_neck_radius = yl.neck_radius;
  msc_yl_input in_sum = {R, h, dc->theta_deg, out->volume_phi_sum, num->sigma};
  msc_yl_solution yl_sum;
  if (msc_yl_bridge_solve(&in_sum, &yl_sum, &err) == 0) {
    out->yl_force_at_phi_sum = yl_sum.force_total;
    out->yl_suction_at_phi_sum = yl_sum.suction;
  } else {
    out->yl_force_at_phi_sum = out->yl_suction_at_phi_sum = NAN;
  }
  out->wall_s = now_s() - t0;
  return 0;
}

int triplet_run(const triplet_case *tc, const bridge_numerics *num, triplet_result *out, char *msg,
                int msg_n) {
  memset(out, 0, sizeof *out);
  const double R = tc->radius, side = 2.0 * R + tc->gap, hgt = side * sqrt(3.0) / 2.0;
  const int margin = 6;
  int n[3];
  double cx, cy, cz;
  msc_solid_sphere sph[3];
  memset(sph, 0, sizeof sph);
  int pairs[3][2];
  double vols[3];
  int n_bridges, ns_lat;
  double scale;
  if (tc->quarter) {
    /* x >= 0 (mirror through the upper grain), z >= 0 (the triangle's plane); lattice sphere 0 = bottom
     * right, 1 = top; water-only sphere 2 = bottom left (the mirror image of 0) */
    n[0] = (int)ceil(0.5 * side + R) + margin;
    n[1] = (int)ceil(hgt + 2.0 * R) + 2 * margin;
    n[2] = (int)ceil(R) + margin;
    cx = 0.0;
    cy = 0.5 * n[1];
    cz = 0.0;
    const double pos[3][2] = {
        {0.5 * side, cy - hgt / 3.0}, {0.0, cy + 2.0 * hgt / 3.0}, {-0.5 * side, cy - hgt / 3.0}};
    for (int k = 0; k < 3; k++) {
      sph[k].center[0] = pos[k][0];
      sph[k].center[1] = pos[k][1];
      sph[k].center[2] = 0.0;
      sph[k].radius = R;
      sph[k].contact_angle_deg = tc->theta_deg;
    }
    /* bottom bridge (0-2): a quarter of it in the box; right-top bridge (0-1): half of it */
    pairs[0][0] = 0, pairs[0][1] = 2, vols[0] = tc->v_bridge0 / 4.0;
    pairs[1][0] = 0, pairs[1][1] = 1, vols[1] = tc->v_bridge0 / 2.0;
    n_bridges = 2;
    ns_lat = 2;
    scale = 4.0;
  } else {
    n[0] = (int)ceil(side + 2.0 * R) + 2 * margin;
    n[1] = (int)ceil(hgt + 2.0 * R) + 2 * margin;
    n[2] = (int)ceil(2.0 * R) + 2 * margin;
    cx = 0.5 * n[0];
    cy = 0.5 * n[1];
    cz = 0.5 * n[2];
    const double pos[3][2] = {
        {cx - 0.5 * side, cy - hgt / 3.0}, {cx + 0.5 * side, cy - hgt / 3.0}, {cx, cy + 2.0 * hgt / 3.0}};
    for (int k = 0; k < 3; k++) {
      sph[k].center[0] = pos[k][0];
      sph[k].center[1] = pos[k][1];
      sph[k].center[2] = cz;
      sph[k].radius = R;
      sph[k].contact_angle_deg = tc->theta_deg;
    }
    const int pp[3][2] = {{0, 1}, {1, 2}, {0, 2}};
    memcpy(pairs, pp, sizeof pp);
    vols[0] = vols[1] = vols[2] = tc->v_bridge0;
    n_bridges = 3;
    ns_lat = 3;
    scale = 1.0;
  }
  sim s;
  double t0 = now_s();
  if (sim_start(&s, n, tc->quarter, sph, 3, ns_lat, (const int(*)[2])pairs, vols, n_bridges, num, msg,
                msg_n)) {
    sim_free(&s);
    return -1;
  }
  s.mirror_x = tc->quarter;
  int cap = 1 + tc->increments_up + tc->increments_down;
  out->pts = calloc((size_t)cap, sizeof *out->pts);
  if (!out->pts) {
    sim_free(&s);
    snprintf(msg, (size_t)msg_n, "out of memory");
    return -1;
  }
  memcpy(out->n, n, sizeof n);
  int rc = 0, split_seen = -1;
  for (int k = 0; k < cap && rc == 0; k++) {
    bool drying = k > tc->increments_up;
    if (k > 0) {
      double dv = drying ? (tc->v_min - out->pts[tc->increments_up].eq.volume) / tc->increments_down
                         : (tc->v_max - out->pts[0].eq.volume) / tc->increments_up;
      if (sim_change_volume(&s, dv / scale, msg, msg_n)) {
        rc = -1;
        break;
      }
    }
    triplet_point *tp = &out->pts[k];
    tp->drying = drying;
    rc = sim_equilibrate(&s, num, &tp->eq, msg, msg_n);
    if (rc) break;
    tp->eq.volume *= scale;
    tp->eq.volume_sharp *= scale;
    double f[3][3];
    if (tc->quarter) {
      /* bottom right: half of it in the box (z >= 0): x, y forces x2; top: a quarter: y force x4, x = 0 */
      for (int d = 0; d < 3; d++) f[1][d] = d < 2 ? 2.0 * tp->eq.force[d] : 0.0;
      f[2][0] = 0.0, f[2][1] = 4.0 * tp->eq.force[4], f[2][2] = 0.0;
      f[0][0] = -f[1][0], f[0][1] = f[1][1], f[0][2] = 0.0;
      const double c_full[3][2] = {
          {-0.5 * side, cy - hgt / 3.0}, {0.5 * side, cy - hgt / 3.0}, {0.0, cy + 2.0 * hgt / 3.0}};
      for (int g = 0; g < 3; g++) {
        sph[g].center[0] = c_full[g][0];
        sph[g].center[1] = c_full[g][1];
      }
    } else {
      for (int g = 0; g < 3; g++)
        for (int d = 0; d < 3; d++) f[g][d] = tp->eq.force[3 * g + d];
    }
    double fr = 0.0;
    for (int g = 0; g < 3; g++) {
      tp->force_mag[g] = sqrt(f[g][0] * f[g][0] + f[g][1] * f[g][1] + f[g][2] * f[g][2]);
      double d[2] = {cx - sph[g].center[0], cy - sph[g].center[1]};
      double dl = sqrt(d[0] * d[0] + d[1] * d[1]);
      fr += (f[g][0] * d[0] + f[g][1] * d[1]) / dl;
    }
    tp->force_radial = fr / 3.0;
    tp->force_top_vertical = -f[2][1];
    out->n_pts = k + 1;
    if (num->verbose)
      fprintf(stderr,
              "  triplet %s V %.1f: regime %s, %d liquid clusters (max grains %d), F_radial %.5g, s %.4g, "
              "%ld steps\n",
              drying ? "dry" : "wet", tp->eq.volume, msc_regime_name(tp->eq.regime), tp->eq.n_liquid,
              tp->eq.max_grains_touched, tp->force_radial, tp->eq.suction, tp->eq.steps);
    if (drying && tc->stop_after_split && split_seen < 0 && tp->eq.n_liquid >= 3 &&
        tp->eq.max_grains_touched <= 2)
      split_seen = k;
    if (split_seen >= 0 && k >= split_seen + 2) break;
  }
  sim_free(&s);
  out->wall_s = now_s() - t0;
  return rc;
}

void triplet_result_free(triplet_result *r) {
  free(r->pts);
  memset(r, 0, sizeof *r);
}
