/* The CPU backend over ranks (engine/mpi/backend_mpi.c) against the CPU backend on the whole lattice, scene
 * by scene (tests/gpu/scenes.h: periodic drops with D3Q19+D3Q7, D3Q27+D3Q15 and BGK; a sessile drop on a wall
 * face of the split axis; a doublet with a bridge and wetting ghosts cut by the slab faces; the volume
 * change operator; one fluid with a sphere, a plane and a wall face; a moving sphere with re-solidings; the
 * link force). The same calls go to both, with a reduce in the middle (the step after it reads the phi the
 * reduce exchanged) and at the end. Checked, after every scene:
 *  - phi, pressure and velocity over the whole lattice: identical bits (each owned cell goes through the same
 *    operations as on one rank; an exchange that misses a population or a plane changes them by >= 1e-6);
 *  - the record's cell sums: identical (chained over the ranks in z order);
 *  - the force, pressure/viscous parts and torque of every sphere: within 1e-11 of the largest force (of
 *    the largest force times R + 1 for torques, whose terms are r x force terms): each rank adds its own
 *    links, then the partials are added in rank order: (n - 1) eps sum|terms| with ~2000 links of terms
 *    <~ 10 |F| (tests/mpi/mpi.cmake);
 *  - the bytes a rank sends per step: exactly one plane of the crossing populations of g and h plus
 *    depth_phi planes of phi per face that has a neighbour (the minimal exchange, docs/scale-out.md 2);
 *  - a slab thinner than the ghost planes is refused on every rank, with no hang. */
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../gpu/scenes.h"
#include "check.h"
#include "meniscus/backend_mpi.h"

#define MAX_STEPS 24

typedef struct outcome {
  double *phi, *pressure, *velocity;
  msc_reduction r;
  double force[4][3], fp[4][3], fv[4][3], torque[4][3];
  double
      region_fluid_by_hand; /* fluid volume of r's sample region (cells), summed on the fetched solid map */
} outcome;

static void outcome_free(outcome *o) {
  free(o->phi);
  free(o->pressure);
  free(o->velocity);
}

/* the scene's calls on one backend; 0 on success */
static int run_scene(const msc_backend_ops *ops, const gpu_scene *s0, outcome *o, msc_mpi_halo_stats *st,
                     msc_error *err) {
  gpu_scene s = *s0;
  memset(o, 0, sizeof *o);
  msc_backend *b = NULL;
  if (ops->create(&s.lat, &s.plan, 0, &b, err)) return -1;
  const long steps = s.steps < MAX_STEPS ? s.steps : MAX_STEPS;
  const size_t n = scene_cells(&s);
  msc_solids sol;
  scene_solids(&s, &sol);
  int rc = -1;
  if (ops->set_solids(b, &sol, err) || ops->init_fields(b, s.phi, NULL, err)) goto done;
  long done = 0;
  int vc = 0, reduced = 0;
  while (done < steps) {
    long chunk = steps - done;
    if (s.moving && chunk > s.resolid) chunk = s.resolid;
    if (!reduced && chunk > steps / 2 - done && steps / 2 > done) chunk = steps / 2 - done;
    if (s.volume_change && vc < 2) {
      const long at = (vc + 1) * steps / 3;
      if (chunk > at - done) chunk = at - done;
    }
    if (ops->step(b, chunk, err)) goto done;
    done += chunk;
    if (!reduced && done >= steps / 2) {
      msc_reduction mid;
      memset(&mid, 0, sizeof mid);
      double f[12];
      mid.force = f;
      if (ops->reduce(b, &mid, err)) goto done;
      reduced = 1;
    }
    if (s.moving && done < steps) {
      for (int i = 0; i < s.n_spheres; i++)
        for (int d = 0; d < 3; d++) s.spheres[i].center[d] += s.spheres[i].velocity[d] * chunk;
      scene_solids(&s, &sol);
      if (ops->set_solids(b, &sol, err)) goto done;
    }
    if (s.volume_change && vc < 2 && done == (vc + 1) * steps / 3) {
      double applied;
      if (ops->change_volume(b, vc == 0 ? s.dv : -0.5 * s.dv, &applied, err)) goto done;
      vc++;
    }
  }
  /* two plain steps: the second one's exchange is the per-step cost */
  if (ops->step(b, 2, err)) goto done;
  if (st) msc_backend_mpi_halo_stats(b, st);
  o->r.force = &o->force[0][0];
  o->r.force_pressure = &o->fp[0][0];
  o->r.force_viscous = &o->fv[0][0];
  o->r.torque = &o->torque[0][0];
  /* a sample region (docs/observables.md) that crosses the ranks' slabs and cuts cells on every face */
  for (int d = 0; d < 3; d++) {
    o->r.region_lo[d] = s.lat.n[d] / 4 + 0.3;
    o->r.region_hi[d] = s.lat.n[d] - s.lat.n[d] / 5 - 0.6;
  }
  if (ops->reduce(b, &o->r, err)) goto done;
  o->pressure = malloc(n * sizeof(double));
  o->velocity = malloc(3 * n * sizeof(double));
  if (s.plan.phase_field) o->phi = malloc(n * sizeof(double));
  if (!o->pressure || !o->velocity || (s.plan.phase_field && !o->phi)) {
    msc_error_set(err, "", "out of memory");
    goto done;
  }
  if (ops->fetch_field(b, MSC_FIELD_PRESSURE, o->pressure, err) ||
      ops->fetch_field(b, MSC_FIELD_VELOCITY, o->velocity, err) ||
      (o->phi && ops->fetch_field(b, MSC_FIELD_PHI, o->phi, err)))
    goto done;
  if (ops->fetch_field(b, MSC_FIELD_SOLID, o->pressure, err)) goto done; /* the pressure is compared: reuse */
  o->region_fluid_by_hand = 0;
  for (int z = 0; z < s.lat.n[2]; z++)
    for (int y = 0; y < s.lat.n[1]; y++)
      for (int x = 0; x < s.lat.n[0]; x++)
        if (o->pressure[(size_t)x + (size_t)s.lat.n[0] * ((size_t)y + (size_t)s.lat.n[1] * z)] == 0.0)
          o->region_fluid_by_hand += msc_reduction_region_weight(&o->r, x, y, z);
  if (ops->fetch_field(b, MSC_FIELD_PRESSURE, o->pressure, err)) goto done;
  rc = 0;
done:
  ops->destroy(b);
  return rc;
}

static double max_abs3(const double (*v)[3], int n) {
  double m = 0;
  for (int i = 0; i < n; i++)
    for (int d = 0; d < 3; d++) m = fmax(m, fabs(v[i][d]));
  return m;
}

static double max_diff3(const double (*a)[3], const double (*b)[3], int n) {
  double m = 0;
  for (int i = 0; i < n; i++)
    for (int d = 0; d < 3; d++) m = fmax(m, fabs(a[i][d] - b[i][d]));
  return m;
}

int main(int argc, char **argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  /* --moving: only the scenes with moving solids (their own test, docs/stability.md item 19); default: the
   * others */
  const bool moving_only = argc > 1 && strcmp(argv[1], "--moving") == 0;
  for (int k = 0;; k++) {
    gpu_scene s;
    if (scene_make(k, &s)) break;
    if ((s.moving != 0) != moving_only) {
      free(s.phi);
      continue;
    }
    const int G = MSC_MPI_GHOST_PLANES;
    const bool thick = size == 1 || s.lat.n[2] / size >= G;
    msc_error err;
    msc_error_clear(&err);
    outcome mo, ro;
    msc_mpi_halo_stats st;
    memset(&st, 0, sizeof st);
    const int mrc = run_scene(&msc_backend_mpi_cpu, &s, &mo, &st, &err);
    if (!thick) {
      /* refused on every rank (each returns, none waits for the others) */
      CHECK(mrc != 0 && strstr(err.message, "planes") != NULL,
            "%s on %d ranks: a %d-plane slab was not refused", s.name, size, s.lat.n[2] / size);
      if (rank == 0) printf("%-24s %d ranks: refused (%s)\n", s.name, size, err.message);
      outcome_free(&mo);
      free(s.phi);
      continue;
    }
    CHECK(mrc == 0, "%s on %d ranks: %s", s.name, size, err.message);
    if (mrc != 0) { /* the backend agrees on failures: every rank skips the scene */
      outcome_free(&mo);
      free(s.phi);
      continue;
    }
    /* the exchange of one step: per face with a neighbour, 1 plane of the crossing populations and depth_phi
     * planes of phi */
    const bool periodic_z = s.lat.boundary[2] == MSC_BOUNDARY_PERIODIC;
    const int faces = size == 1 ? 0 : (periodic_z ? 2 : (rank == 0 || rank == size - 1 ? 1 : 2));
    const int cross_g = s.lat.lattice == MSC_LATTICE_D3Q27 ? 9 : 5;
    const int cross_h = !s.plan.phase_field ? 0 : s.lat.phase_lattice == MSC_LATTICE_D3Q15 ? 5 : 1;
    const size_t plane = (size_t)s.lat.n[0] * (size_t)s.lat.n[1];
    const size_t want = (size_t)faces * plane * sizeof(double) *
                        (size_t)(cross_g + cross_h + (s.plan.phase_field ? st.depth_phi : 0));
    CHECK(st.bytes_sent_step == want, "%s rank %d: %zu bytes sent in a step, the minimal exchange is %zu",
          s.name, rank, st.bytes_sent_step, want);
    if (size > 1 && s.plan.phase_field)
      CHECK(st.depth_phi >= 1 && st.depth_phi <= G, "%s: phi depth %d", s.name, st.depth_phi);
    if (size > 1 && s.volume_change) {
      /* the volume operator's interface flags: r = ceil(2 W) planes to each face neighbour (slabs at least r
       * thick, the windows not covering the ring), never more than the whole-lattice gather of session 6 */
      const int r = (int)ceil(2.0 * s.lat.width_lat), own = s.lat.n[2] / size; /* msc_volume_mask_radius */
      const size_t gather = (size_t)own * plane * (size_t)(size - 1);
      if (own >= r && (!periodic_z || own + 2 * r < s.lat.n[2]) && s.lat.n[2] % size == 0)
        CHECK(st.mask_bytes_sent == (size_t)faces * (size_t)r * plane,
              "%s rank %d: %zu bytes of interface flags sent, want %d faces x %d planes", s.name, rank,
              st.mask_bytes_sent, faces, r);
      CHECK(st.mask_bytes_sent <= gather, "%s rank %d: %zu bytes of interface flags, the gather sent %zu",
            s.name, rank, st.mask_bytes_sent, gather);
      if (rank == 0)
        printf("%-24s %d ranks: interface mask %zu bytes sent by rank 0 (r = %d planes), the gather of every "
               "rank's flags %zu\n",
               s.name, size, st.mask_bytes_sent, r, gather);
    }
    size_t bytes_max = 0;
    MPI_Allreduce(&st.bytes_sent_step, &bytes_max, 1, MPI_UNSIGNED_LONG, MPI_MAX, MPI_COMM_WORLD);
    int ok;
    if (rank == 0) {
      const int rrc = run_scene(&msc_backend_cpu, &s, &ro, NULL, &err);
      CHECK(rrc == 0, "%s: reference: %s", s.name, err.message);
      if (rrc != 0) {
        outcome_free(&ro);
        outcome_free(&mo);
        free(s.phi);
        continue;
      }
      const size_t n = scene_cells(&s);
      int same_p = memcmp(mo.pressure, ro.pressure, n * sizeof(double)) == 0;
      int same_u = memcmp(mo.velocity, ro.velocity, 3 * n * sizeof(double)) == 0;
      int same_phi = !mo.phi || memcmp(mo.phi, ro.phi, n * sizeof(double)) == 0;
      double dp = 0;
      for (size_t c = 0; c < n; c++) dp = fmax(dp, fabs(mo.pressure[c] - ro.pressure[c]));
      CHECK(same_p, "%s on %d ranks: pressure differs (max %.3g)", s.name, size, dp);
      CHECK(same_u, "%s on %d ranks: velocity differs", s.name, size);
      CHECK(same_phi, "%s on %d ranks: phi differs", s.name, size);
      CHECK(mo.r.volume_liquid == ro.r.volume_liquid && mo.r.volume_fluid == ro.r.volume_fluid &&
                mo.r.kinetic_energy == ro.r.kinetic_energy && mo.r.max_speed == ro.r.max_speed &&
                mo.r.phi_min == ro.r.phi_min && mo.r.phi_max == ro.r.phi_max && mo.r.finite == ro.r.finite,
            "%s on %d ranks: cell sums differ (volume %.17g vs %.17g, energy %.17g vs %.17g)", s.name, size,
            mo.r.volume_liquid, ro.r.volume_liquid, mo.r.kinetic_energy, ro.r.kinetic_energy);
      CHECK(mo.r.volume_fluid_region == ro.r.volume_fluid_region &&
                fabs(ro.r.volume_fluid_region - ro.region_fluid_by_hand) <= 1e-12 * ro.region_fluid_by_hand &&
                ro.region_fluid_by_hand > 0,
            "%s on %d ranks: fluid cells of the sample region %.17g, reference %.17g, by hand %.17g", s.name,
            size, mo.r.volume_fluid_region, ro.r.volume_fluid_region, ro.region_fluid_by_hand);
      const int ns = s.n_spheres;
      const double fmax_ = max_abs3((const double(*)[3])ro.force, ns) + 1e-300;
      /* a torque term is r x (force term) with |r| <= R + 1: its bound scales with the force's times R */
      double rmax = 0;
      for (int i = 0; i < ns; i++) rmax = fmax(rmax, s.spheres[i].radius + 1);
      const double tmax = fmax(max_abs3((const double(*)[3])ro.torque, ns), fmax_ * rmax) + 1e-300;
      const double df = fmax(max_diff3((const double(*)[3])mo.force, (const double(*)[3])ro.force, ns),
                             fmax(max_diff3((const double(*)[3])mo.fp, (const double(*)[3])ro.fp, ns),
                                  max_diff3((const double(*)[3])mo.fv, (const double(*)[3])ro.fv, ns)));
      const double dt = max_diff3((const double(*)[3])mo.torque, (const double(*)[3])ro.torque, ns);
      CHECK(df <= 1e-11 * fmax_ && dt <= 1e-11 * tmax,
            "%s on %d ranks: forces differ by %.3g of the largest, "
            "torques by %.3g",
            s.name, size, df / fmax_, dt / tmax);
      ok = same_p && same_u && same_phi;
      printf(
          "%-24s %d ranks: phi depth %d, halo %zu B/step (max over ranks), fields %s, forces within %.2g\n",
          s.name, size, st.depth_phi, bytes_max, ok ? "identical" : "DIFFER", ns ? df / fmax_ : 0.0);
      outcome_free(&ro);
    }
    outcome_free(&mo);
    free(s.phi);
  }
  const int rc = msc_check_summary();
  int any = rc, all = 0;
  MPI_Allreduce(&any, &all, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return all;
}
