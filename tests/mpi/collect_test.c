/* Per-record reductions and field gathers over 1, 2, 4 ranks (engine/mpi/collect.c): the reduced values are
 * the exact sums, maxima and minima of what every rank contributed and agree bit for bit on all ranks (or,
 * reduced to rank 0 only, are the sums there while the other ranks keep their partials); a
 * gathered field (scalar and 3-component) is the global [z][y][x] array, for slabs and pencils. */
#include <mpi.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "meniscus/decomp.h"
#include "meniscus/mpi_collect.h"

static double value(const int g[3], int k) {
  return 0.5 + g[0] + 1000.0 * g[1] + 1e6 * g[2] + 0.125 * k;
}

static long gather_case(const int n[3], const int parts[3], int ncomp, int rank, int ranks) {
  msc_decomp_request r;
  msc_decomp_request_init(&r);
  for (int a = 0; a < 3; a++) {
    r.n[a] = n[a];
    r.parts[a] = parts[a];
  }
  r.ranks = ranks;
  msc_decomp d;
  msc_error err;
  if (msc_decomp_make(&r, &d, &err)) return -1;
  msc_subdomain s;
  msc_decomp_subdomain(&d, rank, &s);
  msc_padded lay;
  msc_padded_init(&lay, s.size, d.pad);
  double *local = malloc(lay.n * (size_t)ncomp * sizeof *local);
  const size_t total = (size_t)n[0] * n[1] * n[2] * (size_t)ncomp;
  double *global = rank == 0 ? calloc(total, sizeof *global) : NULL;
  if (!local || (rank == 0 && !global)) return -1;
  for (size_t i = 0; i < lay.n * (size_t)ncomp; i++) local[i] = -1.0; /* ghosts must not leak in */
  for (int z = 0; z < s.size[2]; z++)
    for (int y = 0; y < s.size[1]; y++)
      for (int x = 0; x < s.size[0]; x++) {
        const int g[3] = {s.lo[0] + x, s.lo[1] + y, s.lo[2] + z};
        for (int k = 0; k < ncomp; k++)
          local[(size_t)ncomp * msc_padded_idx(&lay, x, y, z) + k] = value(g, k);
      }
  long bad = 0;
  if (msc_mpi_gather_field(&d, MPI_COMM_WORLD, 0, d.pad, ncomp, local, global, &err)) {
    fprintf(stderr, "rank %d: %s\n", rank, err.message);
    bad = 1000000;
  } else if (rank == 0) {
    for (int z = 0; z < n[2]; z++)
      for (int y = 0; y < n[1]; y++)
        for (int x = 0; x < n[0]; x++) {
          const int g[3] = {x, y, z};
          for (int k = 0; k < ncomp; k++)
            if (global[(size_t)ncomp * (x + (size_t)n[0] * (y + (size_t)n[1] * z)) + k] != value(g, k)) bad++;
        }
    printf("gather %d x %d x %d, %d component%s, grid %d x %d x %d: %ld wrong\n", n[0], n[1], n[2], ncomp,
           ncomp == 1 ? "" : "s", d.parts[0], d.parts[1], d.parts[2], bad);
  }
  free(local);
  free(global);
  return bad;
}

/* Rank k's partial force and torque of component i, and their sum over ranks: small integers and quarters,
 * exact in any order */
static double force_part(int k, int i) {
  return 0.25 * (k + 1) + i;
}
static double torque_part(int k, int i) {
  return -0.5 * k * i;
}
static void sums_over_ranks(int ranks, int i, double *f, double *t) {
  *f = *t = 0;
  for (int k = 0; k < ranks; k++) {
    *f += force_part(k, i);
    *t += torque_part(k, i);
  }
}

int main(int argc, char **argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);

  /* reductions: rank k contributes values that make every extreme and sum known in closed form */
  enum { NS = 3 };
  double force[3 * NS], torque[3 * NS];
  for (int i = 0; i < 3 * NS; i++) {
    force[i] = force_part(rank, i);
    torque[i] = torque_part(rank, i);
  }
  msc_reduction red;
  memset(&red, 0, sizeof red);
  red.volume_liquid = 10.0 + rank;
  red.volume_fluid = 100.0 * (rank + 1);
  red.kinetic_energy = 0.5;
  red.max_speed = 0.01 * ((rank * 7) % 5);
  red.phi_min = -0.001 * rank;
  red.phi_max = 1.0 + 0.001 * rank;
  red.finite = !(ranks > 1 && rank == ranks - 1); /* the last rank saw a NaN */
  red.force = force;
  red.torque = torque;
  msc_error err;
  int rc = msc_mpi_reduce_record(&red, NS, MPI_COMM_WORLD, &err);
  long bad = 0;
  if (rc) {
    fprintf(stderr, "rank %d: %s\n", rank, err.message);
    bad++;
  } else {
    double vl = 0, vf = 0, ms = 0;
    for (int k = 0; k < ranks; k++) {
      vl += 10.0 + k;
      vf += 100.0 * (k + 1);
      if (0.01 * ((k * 7) % 5) > ms) ms = 0.01 * ((k * 7) % 5);
    }
    bad += red.volume_liquid != vl || red.volume_fluid != vf || red.kinetic_energy != 0.5 * ranks;
    bad += red.max_speed != ms || red.phi_min != -0.001 * (ranks - 1) ||
           red.phi_max != 1.0 + 0.001 * (ranks - 1);
    bad += red.finite != (ranks == 1);
    for (int i = 0; i < 3 * NS; i++) {
      double f, t;
      sums_over_ranks(ranks, i, &f, &t);
      bad += force[i] != f || torque[i] != t;
    }
    /* identical on every rank */
    double mine[4] = {red.volume_liquid, red.max_speed, force[0], torque[3 * NS - 1]}, r0[4];
    memcpy(r0, mine, sizeof r0);
    MPI_Bcast(r0, 4, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    bad += memcmp(r0, mine, sizeof r0) != 0;
  }
  /* a rank without a force array while the others have one is refused on all ranks */
  msc_reduction odd = red;
  odd.force_pressure = rank == 0 && ranks > 1 ? force : NULL;
  if (ranks > 1) bad += msc_mpi_reduce_record(&odd, NS, MPI_COMM_WORLD, &err) == 0;
  /* to rank 0 only (the record's forces, which only the writer reads): the sums there, the other ranks keep
   * their own partials; the scalars on every rank as above */
  {
    double f2[3 * NS], t2[3 * NS];
    for (int i = 0; i < 3 * NS; i++) {
      f2[i] = force_part(rank, i);
      t2[i] = torque_part(rank, i);
    }
    msc_reduction r2;
    memset(&r2, 0, sizeof r2);
    r2.volume_liquid = 10.0 + rank;
    r2.finite = true;
    r2.force = f2;
    r2.torque = t2;
    if (msc_mpi_reduce_record_root(&r2, NS, MPI_COMM_WORLD, &err)) {
      fprintf(stderr, "rank %d: %s\n", rank, err.message);
      bad++;
    } else {
      double vl = 0;
      for (int k = 0; k < ranks; k++) vl += 10.0 + k;
      bad += r2.volume_liquid != vl;
      for (int i = 0; i < 3 * NS; i++) {
        double f, t;
        sums_over_ranks(ranks, i, &f, &t);
        if (rank == 0)
          bad += f2[i] != f || t2[i] != t;
        else
          bad += f2[i] != force_part(rank, i) || t2[i] != torque_part(rank, i);
      }
    }
  }
  long all = 0;
  MPI_Allreduce(&bad, &all, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0) CHECK(all == 0, "reductions: %ld wrong over all ranks", all);

  const int n[3] = {9, 6, 11};
  int grids[4][3] = {{0, 0, 0}, {1, 1, ranks}, {ranks, 1, 1}, {1, 1, 1}};
  int ng = 3;
  if (ranks == 4) {
    grids[3][0] = 1, grids[3][1] = 2, grids[3][2] = 2;
    ng = 4;
  }
  for (int gi = 0; gi < ng; gi++)
    for (int ncomp = 1; ncomp <= 3; ncomp += 2) {
      const long b = gather_case(n, grids[gi], ncomp, rank, ranks);
      long sum = 0;
      MPI_Allreduce(&b, &sum, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
      if (rank == 0) CHECK(sum == 0, "gather grid %d, %d components: %ld", gi, ncomp, sum);
    }
  const int status = rank == 0 ? msc_check_summary() : 0;
  int worst = status;
  MPI_Allreduce(&status, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return worst;
}
