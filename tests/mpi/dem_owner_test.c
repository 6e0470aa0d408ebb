/* Grains over ranks (docs/scale-out.md section 4, msc_dem_set_ranks): 128 grains colliding in a box
 * (walls on x and y, one of them servo-controlled; periodic along z, the axis the ranks split into slabs),
 * driven along z across the slab faces and the periodic wrap, with per-grain external forces as the fluid
 * would hand them. Every rank runs the DEM without ranks (the reference) and the DEM divided over the ranks
 * side by side. Checked after every advance (3 sub-steps): positions, velocities, angular velocities, contact
 * forces and torques bit-identical to the reference; at the end wall forces, stresses, energies and contact
 * counts too. Ownership: every free grain is integrated exactly once per step over all ranks (the per-rank
 * counts add up to the reference's), a rank integrates fewer than all grains when there are several ranks,
 * grains changed owner, and pairs in contact across owners were seen. */
#include <mpi.h>
#include <stdio.h>
#include <string.h>

#include "../physics/dem_common.h"
#include "check.h"
#include "dem/dem_internal.h"

enum { NX = 4, NY = 4, NZ = 8, NG = NX * NY * NZ, ADVANCES = 600, SUBSTEPS = 3 };
static const double SIDE = 1.2e-3;

typedef struct slabs {
  MPI_Comm comm;
  int size;
} slabs;

/* z slabs of equal height (the periodic axis wrapped first) */
static int slab_owner(void *user, const double x[3]) {
  const slabs *s = user;
  double z = fmod(x[2], SIDE);
  if (z < 0) z += SIDE;
  int r = (int)floor(z / SIDE * s->size);
  return r < 0 ? 0 : (r >= s->size ? s->size - 1 : r);
}

static int slab_gather(void *user, const void *mine, int n, void *all, const int *counts, const int *displs,
                       msc_error *err) {
  const slabs *s = user;
  const int rc = MPI_Allgatherv(mine, n, MPI_BYTE, all, counts, displs, MPI_BYTE, s->comm);
  return rc == MPI_SUCCESS ? 0 : msc_error_set(err, "", "MPI_Allgatherv failed (%d)", rc);
}

static unsigned long lcg(unsigned long *st) {
  *st = *st * 6364136223846793005UL + 1442695040888963407UL;
  return *st >> 33;
}
static double uniform(unsigned long *st) {
  return (double)lcg(st) / 2147483648.0;
}

static int same(const double *a, const double *b, int n) {
  return memcmp(a, b, (size_t)n * sizeof *a) == 0;
}

int main(int argc, char **argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  msc_scene s;
  dem_scene(&s, SIDE, MSC_BOUNDARY_WALL);
  s.boundary[2] = MSC_BOUNDARY_PERIODIC;
  msc_material m = dem_quartz();
  m.restitution = 0.7;
  m.young_modulus = 7e6; /* soft: a step of ~1 us, so the grains cross the slabs within the run */
  static msc_grain g[NG];
  unsigned long st = 7;
  int n = 0;
  for (int k = 0; k < NZ; k++)
    for (int j = 0; j < NY; j++)
      for (int i = 0; i < NX; i++) {
        const double h[3] = {SIDE / NX, SIDE / NY, SIDE / NZ};
        const double r = 65e-6 * (0.85 + 0.15 * uniform(&st));
        g[n] = dem_grain((i + 0.5) * h[0], (j + 0.5) * h[1], (k + 0.5) * h[2], r, &m);
        for (int a = 0; a < 3; a++) g[n].velocity[a] = 1.5 * (uniform(&st) - 0.5);
        g[n].velocity[2] += (i + j) % 2 ? 2.0 : -2.0; /* columns drift up and down through the slab faces */
        g[n].fixed = n % 37 == 5; /* a few fixed grains: never integrated, still touched */
        n++;
      }
  s.grains = g;
  s.n_grains = n;
  msc_dem *ref = NULL, *d = NULL;
  msc_error err;
  TRY(msc_dem_create(&s, &ref, &err) == 0, "%s", err.message);
  TRY(msc_dem_create(&s, &d, &err) == 0, "%s", err.message);
  slabs sl = {MPI_COMM_WORLD, size};
  const msc_dem_ranks ranks = {
      .rank = rank, .size = size, .user = &sl, .owner = slab_owner, .allgatherv = slab_gather};
  TRY(msc_dem_set_ranks(d, &ranks, &err) == 0, "%s", err.message);
  /* the domain's +y wall pushes the grains to 2 MPa (servo: its force is the sum over every rank's grains) */
  const int servo_wall = 3;
  TRY(msc_dem_set_wall_servo(ref, servo_wall, 2e6, NAN, &err) == 0, "%s", err.message);
  TRY(msc_dem_set_wall_servo(d, servo_wall, 2e6, NAN, &err) == 0, "%s", err.message);
  const double dt = 3 * MSC_DEM_SAFETY * msc_dem_critical_step(ref);
  static double fext[3 * NG], text[3 * NG], fmine[3 * NG];
  int *prev_owner = malloc((size_t)n * sizeof *prev_owner);
  memcpy(prev_owner, msc_dem_owners(d), (size_t)n * sizeof *prev_owner);
  long migrations = 0, cross_contacts = 0, mismatch_step = -1;
  for (int k = 0; k < ADVANCES; k++) {
    /* external forces (~0.3 of gravity), different every advance; a rank's DEM reads only its own grains' */
    const int *own = msc_dem_owners(d);
    for (int i = 0; i < 3 * n; i++) {
      fext[i] = 1e-8 * sin(0.37 * i + 0.011 * k);
      text[i] = 1e-13 * cos(0.23 * i + 0.017 * k);
      fmine[i] = own[i / 3] == rank ? fext[i] : NAN; /* NAN: a rank that read another's grain would show it */
    }
    TRY(msc_dem_advance(ref, dt, SUBSTEPS, fext, text, &err) == 0, "%s", err.message);
    TRY(msc_dem_advance(d, dt, SUBSTEPS, fmine, text, &err) == 0, "%s", err.message);
    const int ok = same(msc_dem_positions(ref), msc_dem_positions(d), 3 * n) &&
                   same(msc_dem_velocities(ref), msc_dem_velocities(d), 3 * n) &&
                   same(msc_dem_angular_velocities(ref), msc_dem_angular_velocities(d), 3 * n) &&
                   same(msc_dem_forces(ref), msc_dem_forces(d), 3 * n) &&
                   same(msc_dem_torques(ref), msc_dem_torques(d), 3 * n);
    if (!ok && mismatch_step < 0) mismatch_step = k;
    own = msc_dem_owners(d);
    for (int i = 0; i < n; i++) {
      migrations += own[i] != prev_owner[i];
      prev_owner[i] = own[i];
    }
    for (int p = 0; p < d->n_pairs; p++)
      cross_contacts += d->pairs[p].in_contact && own[d->pairs[p].i] != own[d->pairs[p].j];
  }
  CHECK(mismatch_step < 0, "rank %d: grain state differs from the undivided DEM from advance %ld on", rank,
        mismatch_step);
  double fw_ref[3], fw[3], off_ref, off;
  for (int w = 0; w < msc_dem_n_walls(ref); w++) {
    msc_dem_wall_state(ref, w, NULL, &off_ref, fw_ref, NULL);
    msc_dem_wall_state(d, w, NULL, &off, fw, NULL);
    CHECK(same(fw_ref, fw, 3) && off_ref == off,
          "rank %d wall %d: force %.17g vs %.17g, offset %.17g vs %.17g", rank, w, fw_ref[1], fw[1], off_ref,
          off);
  }
  double t_ref[9], c_ref[9], t_d[9], c_d[9];
  msc_dem_stress(ref, t_ref, c_ref);
  msc_dem_stress(d, t_d, c_d);
  CHECK(same(t_ref, t_d, 9) && same(c_ref, c_d, 9), "rank %d: stresses differ", rank);
  CHECK(msc_dem_kinetic_energy(ref) == msc_dem_kinetic_energy(d) &&
            msc_dem_elastic_energy(ref) == msc_dem_elastic_energy(d) &&
            msc_dem_n_contacts(ref) == msc_dem_n_contacts(d),
        "rank %d: energies or contact counts differ", rank);
  long mine = msc_dem_integrated(d), all = 0, pairs = msc_dem_pairs_computed(d), pairs_all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(&pairs, &pairs_all, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  const long want = msc_dem_integrated(ref);
  int n_free = 0;
  for (int i = 0; i < n; i++) n_free += !g[i].fixed;
  CHECK(want == (long)n_free * ADVANCES * SUBSTEPS, "reference integrated %ld grain steps, want %ld", want,
        (long)n_free * ADVANCES * SUBSTEPS);
  CHECK(all == want, "the ranks integrated %ld grain steps together, the undivided DEM %ld", all, want);
  printf("rank %d of %d: integrated %ld of %ld grain steps, %ld of %ld pair evaluations (all ranks: %ld); "
         "%ld owner changes, %ld contact-steps across owners; %d contacts at the end\n",
         rank, size, mine, want, pairs, msc_dem_pairs_computed(ref), pairs_all, migrations, cross_contacts,
         msc_dem_n_contacts(d));
  if (size > 1) {
    CHECK(mine < want, "rank %d integrated every grain (%ld of %ld)", rank, mine, want);
    CHECK(pairs < msc_dem_pairs_computed(ref), "rank %d evaluated every pair (%ld)", rank, pairs);
    CHECK(migrations > 0, "no grain changed owner on %d ranks", size);
    CHECK(cross_contacts > 0, "no contact across owners on %d ranks", size);
  }
  free(prev_owner);
  msc_dem_destroy(ref);
  msc_dem_destroy(d);
  int failed = msc_check_summary(), any = 0;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return any ? 1 : 0;
}
