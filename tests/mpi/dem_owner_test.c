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

/* the distance from z to slab r (periodic: the shorter way round) */
static double slab_distance(const slabs *s, double z, int r) {
  const double h = SIDE / s->size, lo = r * h, hi = (r + 1) * h;
  z = fmod(z, SIDE);
  if (z < 0) z += SIDE;
  if (z >= lo && z <= hi) return 0.0;
  const double below = z < lo ? lo - z : lo + SIDE - z, above = z > hi ? z - hi : z + SIDE - hi;
  return below < above ? below : above;
}

static int slab_reaches(void *user, const double x[3], double reach, int r) {
  return slab_distance(user, x[2], r) < reach;
}

static int slab_peers_of(const slabs *s, int me, double reach, int *out, int max) {
  const double h = SIDE / s->size;
  int n = 0;
  for (int r = 0; r < s->size; r++) {
    if (r == me) continue;
    const double a = slab_distance(s, r * h, me), b = slab_distance(s, (r + 1) * h, me);
    if ((a < b ? a : b) < reach) {
      if (n >= max) return -1;
      out[n++] = r;
    }
  }
  return n;
}

static int slab_peers(void *user, double reach, int *out, int max) {
  const slabs *s = user;
  int me = 0;
  MPI_Comm_rank(s->comm, &me);
  return slab_peers_of(s, me, reach, out, max);
}

static int slab_exchange(void *user, int np, const int *peers, const void *const *send, const int *n_send,
                         void **recv, int *n_recv, msc_error *err) {
  const slabs *s = user;
  MPI_Request req[256];
  if (np > 128) return msc_error_set(err, "", "too many peers (%d)", np);
  int nr = 0;
  for (int k = 0; k < np; k++) MPI_Irecv(&n_recv[k], 1, MPI_INT, peers[k], 91, s->comm, &req[nr++]);
  for (int k = 0; k < np; k++) MPI_Isend(&n_send[k], 1, MPI_INT, peers[k], 91, s->comm, &req[nr++]);
  MPI_Waitall(nr, req, MPI_STATUSES_IGNORE);
  nr = 0;
  for (int k = 0; k < np; k++) {
    recv[k] = malloc(n_recv[k] > 0 ? (size_t)n_recv[k] : 1);
    MPI_Irecv(recv[k], n_recv[k], MPI_BYTE, peers[k], 92, s->comm, &req[nr++]);
  }
  for (int k = 0; k < np; k++) MPI_Isend(send[k], n_send[k], MPI_BYTE, peers[k], 92, s->comm, &req[nr++]);
  const int rc = MPI_Waitall(nr, req, MPI_STATUSES_IGNORE);
  return rc == MPI_SUCCESS ? 0 : msc_error_set(err, "", "ghost exchange failed (%d)", rc);
}

static int slab_max(void *user, double *v, int n, msc_error *err) {
  const slabs *s = user;
  const int rc = MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_DOUBLE, MPI_MAX, s->comm);
  return rc == MPI_SUCCESS ? 0 : msc_error_set(err, "", "MPI_Allreduce failed (%d)", rc);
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
  msc_dem *ref = NULL, *d = NULL, *gd = NULL;
  msc_error err;
  TRY(msc_dem_create(&s, &ref, &err) == 0, "%s", err.message);
  TRY(msc_dem_create(&s, &d, &err) == 0, "%s", err.message);
  TRY(msc_dem_create(&s, &gd, &err) == 0, "%s", err.message);
  slabs sl = {MPI_COMM_WORLD, size};
  /* d: the whole state gathered over all ranks every sub-step; gd: ghost copies within an advance */
  const msc_dem_ranks ranks = {
      .rank = rank, .size = size, .user = &sl, .owner = slab_owner, .allgatherv = slab_gather};
  TRY(msc_dem_set_ranks(d, &ranks, &err) == 0, "%s", err.message);
  msc_dem_ranks granks = ranks;
  granks.reaches = slab_reaches;
  granks.peers = slab_peers;
  granks.exchange = slab_exchange;
  granks.allreduce_max = slab_max;
  TRY(msc_dem_set_ranks(gd, &granks, &err) == 0, "%s", err.message);
  /* the domain's +y wall pushes the grains to 2 MPa (servo: its force is the sum over every rank's grains) */
  const int servo_wall = 3;
  TRY(msc_dem_set_wall_servo(ref, servo_wall, 2e6, NAN, &err) == 0, "%s", err.message);
  TRY(msc_dem_set_wall_servo(d, servo_wall, 2e6, NAN, &err) == 0, "%s", err.message);
  TRY(msc_dem_set_wall_servo(gd, servo_wall, 2e6, NAN, &err) == 0, "%s", err.message);
  const double dt = 3 * MSC_DEM_SAFETY * msc_dem_critical_step(ref);
  static double fext[3 * NG], text[3 * NG], fmine[3 * NG];
  int *prev_owner = malloc((size_t)n * sizeof *prev_owner);
  memcpy(prev_owner, msc_dem_owners(d), (size_t)n * sizeof *prev_owner);
  long migrations = 0, cross_contacts = 0, mismatch_step = -1, gmismatch_step = -1;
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
    TRY(msc_dem_advance(gd, dt, SUBSTEPS, fmine, text, &err) == 0, "%s", err.message);
    const int ok = same(msc_dem_positions(ref), msc_dem_positions(d), 3 * n) &&
                   same(msc_dem_velocities(ref), msc_dem_velocities(d), 3 * n) &&
                   same(msc_dem_angular_velocities(ref), msc_dem_angular_velocities(d), 3 * n) &&
                   same(msc_dem_forces(ref), msc_dem_forces(d), 3 * n) &&
                   same(msc_dem_torques(ref), msc_dem_torques(d), 3 * n);
    if (!ok && mismatch_step < 0) mismatch_step = k;
    const int gok = same(msc_dem_positions(ref), msc_dem_positions(gd), 3 * n) &&
                    same(msc_dem_velocities(ref), msc_dem_velocities(gd), 3 * n) &&
                    same(msc_dem_angular_velocities(ref), msc_dem_angular_velocities(gd), 3 * n) &&
                    same(msc_dem_forces(ref), msc_dem_forces(gd), 3 * n) &&
                    same(msc_dem_torques(ref), msc_dem_torques(gd), 3 * n) &&
                    memcmp(msc_dem_owners(d), msc_dem_owners(gd), (size_t)n * sizeof(int)) == 0;
    if (!gok && gmismatch_step < 0) gmismatch_step = k;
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
  CHECK(gmismatch_step < 0,
        "rank %d: with ghost copies the grain state differs from the undivided DEM from "
        "advance %ld on",
        rank, gmismatch_step);
  msc_dem *divided[2] = {d, gd};
  for (int v = 0; v < 2; v++) {
    msc_dem *dv = divided[v];
    double fw_ref[3], fw[3], off_ref, off;
    for (int w = 0; w < msc_dem_n_walls(ref); w++) {
      msc_dem_wall_state(ref, w, NULL, &off_ref, fw_ref, NULL);
      msc_dem_wall_state(dv, w, NULL, &off, fw, NULL);
      CHECK(same(fw_ref, fw, 3) && off_ref == off,
            "rank %d wall %d (%s): force %.17g vs %.17g, offset %.17g vs %.17g", rank, w,
            v ? "ghosts" : "gathers", fw_ref[1], fw[1], off_ref, off);
    }
    double t_ref[9], c_ref[9], t_d[9], c_d[9];
    msc_dem_stress(ref, t_ref, c_ref);
    msc_dem_stress(dv, t_d, c_d);
    CHECK(same(t_ref, t_d, 9) && same(c_ref, c_d, 9), "rank %d (%s): stresses differ", rank,
          v ? "ghosts" : "gathers");
    CHECK(msc_dem_kinetic_energy(ref) == msc_dem_kinetic_energy(dv) &&
              msc_dem_elastic_energy(ref) == msc_dem_elastic_energy(dv) &&
              msc_dem_n_contacts(ref) == msc_dem_n_contacts(dv) && ref->n_pairs == dv->n_pairs,
          "rank %d (%s): energies, contact or pair counts differ", rank, v ? "ghosts" : "gathers");
    CHECK(msc_dem_integrated(dv) == msc_dem_integrated(d) &&
              msc_dem_pairs_computed(dv) == msc_dem_pairs_computed(d),
          "rank %d: the ghost copies changed the work done", rank);
  }
  /* the bytes each scheme sent (a gather's part counts once per receiver), summed over the ranks */
  long long gb[2], nb[2], gb_all[2], nb_all[2];
  long gsteps = 0;
  msc_dem_message_bytes(d, &gb[0], &nb[0], NULL);
  msc_dem_message_bytes(gd, &gb[1], &nb[1], &gsteps);
  MPI_Allreduce(gb, gb_all, 2, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(nb, nb_all, 2, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0)
    printf("all ranks, %d sub-steps: gathers every sub-step %lld bytes (%.0f per sub-step); ghost copies "
           "within an advance: gathers %lld + neighbour messages %lld bytes (%.0f per sub-step), %ld of %d "
           "sub-steps on rank 0 by neighbour messages\n",
           ADVANCES * SUBSTEPS, gb_all[0], (double)gb_all[0] / (ADVANCES * SUBSTEPS), gb_all[1], nb_all[1],
           (double)(gb_all[1] + nb_all[1]) / (ADVANCES * SUBSTEPS), gsteps, ADVANCES * SUBSTEPS);
  if (size > 1) {
    CHECK(gsteps > 0, "no sub-step used the ghost messages");
    CHECK(gb_all[1] + nb_all[1] < gb_all[0], "ghost copies sent %lld bytes, the gathers %lld",
          gb_all[1] + nb_all[1], gb_all[0]);
  }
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
  msc_dem_destroy(gd);
  int failed = msc_check_summary(), any = 0;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return any ? 1 : 0;
}
