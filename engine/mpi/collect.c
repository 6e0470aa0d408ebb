/* Reductions and gathers of a decomposed run (meniscus/mpi_collect.h). */
#include "meniscus/mpi_collect.h"

#include <limits.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

static int mpi_fail(msc_error *err, const char *what, int rc) {
  char s[MPI_MAX_ERROR_STRING];
  int len = 0;
  if (MPI_Error_string(rc, s, &len) != MPI_SUCCESS) len = 0;
  s[len < MPI_MAX_ERROR_STRING ? len : MPI_MAX_ERROR_STRING - 1] = '\0';
  return msc_error_set(err, "", "%s failed: %s (code %d)", what, s, rc);
}

enum { NSCALAR = 8 };

static int reduce_record(msc_reduction *r, int n_spheres, MPI_Comm comm, bool root_only, msc_error *err) {
  int ranks = 0, me = 0, rc;
  if ((rc = MPI_Comm_size(comm, &ranks)) != MPI_SUCCESS) return mpi_fail(err, "MPI_Comm_size", rc);
  if ((rc = MPI_Comm_rank(comm, &me)) != MPI_SUCCESS) return mpi_fail(err, "MPI_Comm_rank", rc);
  const double mine[NSCALAR] = {
      r->volume_liquid, r->volume_fluid, r->kinetic_energy,     r->max_speed,
      r->phi_min,       r->phi_max,      r->finite ? 1.0 : 0.0, r->kinetic_energy_liquid};
  double *all = malloc((size_t)ranks * NSCALAR * sizeof *all);
  if (!all) return msc_error_set(err, "", "out of memory gathering reductions of %d ranks", ranks);
  rc = MPI_Allgather(mine, NSCALAR, MPI_DOUBLE, all, NSCALAR, MPI_DOUBLE, comm);
  if (rc != MPI_SUCCESS) {
    free(all);
    return mpi_fail(err, "MPI_Allgather", rc);
  }
  /* rank order: the same additions on every rank */
  double s[NSCALAR];
  memcpy(s, all, sizeof s);
  for (int k = 1; k < ranks; k++) {
    const double *v = all + (size_t)k * NSCALAR;
    s[0] += v[0];
    s[1] += v[1];
    s[2] += v[2];
    if (v[3] > s[3]) s[3] = v[3];
    if (v[4] < s[4]) s[4] = v[4];
    if (v[5] > s[5]) s[5] = v[5];
    if (v[6] < s[6]) s[6] = v[6];
    s[7] += v[7];
  }
  free(all);
  r->volume_liquid = s[0];
  r->volume_fluid = s[1];
  r->kinetic_energy = s[2];
  r->kinetic_energy_liquid = s[7];
  r->max_speed = s[3];
  r->phi_min = s[4];
  r->phi_max = s[5];
  r->finite = s[6] > 0.5;

  if (n_spheres <= 0) return 0;
  double *arrays[6] = {r->force,  r->force_pressure, r->force_viscous,
                       r->torque, r->force_coupling, r->torque_coupling};
  int present[6], n_present = 0;
  for (int k = 0; k < 6; k++) {
    present[k] = arrays[k] != NULL;
    n_present += present[k];
  }
  /* all ranks must agree on which arrays take part: the minimum of present and of -present (the maximum)
   * tell every rank the same thing, so all refuse together rather than some waiting in MPI_Reduce */
  int flags[12], agree[12];
  for (int k = 0; k < 6; k++) {
    flags[k] = present[k];
    flags[6 + k] = -present[k];
  }
  if ((rc = MPI_Allreduce(flags, agree, 12, MPI_INT, MPI_MIN, comm)) != MPI_SUCCESS)
    return mpi_fail(err, "MPI_Allreduce", rc);
  for (int k = 0; k < 6; k++)
    if (agree[k] != -agree[6 + k])
      return msc_error_set(err, "", "force array %d is present on some ranks only", k);
  if (!n_present) return 0;
  const size_t per = 3 * (size_t)n_spheres, total = per * (size_t)n_present;
  if (total > INT_MAX) return msc_error_set(err, "", "%zu force values exceed MPI's int count", total);
  double *buf = malloc(2 * total * sizeof *buf);
  if (!buf) return msc_error_set(err, "", "out of memory for %zu force values", total);
  double *packed = buf, *sum = buf + total;
  size_t o = 0;
  for (int k = 0; k < 6; k++)
    if (present[k]) {
      memcpy(packed + o, arrays[k], per * sizeof *packed);
      o += per;
    }
  rc = MPI_Reduce(packed, sum, (int)total, MPI_DOUBLE, MPI_SUM, 0, comm);
  if (rc == MPI_SUCCESS && !root_only) rc = MPI_Bcast(sum, (int)total, MPI_DOUBLE, 0, comm);
  if (rc != MPI_SUCCESS) {
    free(buf);
    return mpi_fail(err, "MPI_Reduce/MPI_Bcast of forces", rc);
  }
  if (root_only && me != 0) { /* the arrays keep this rank's own partials */
    free(buf);
    return 0;
  }
  o = 0;
  for (int k = 0; k < 6; k++)
    if (present[k]) {
      memcpy(arrays[k], sum + o, per * sizeof *sum);
      o += per;
    }
  free(buf);
  return 0;
}

int msc_mpi_reduce_record(msc_reduction *r, int n_spheres, MPI_Comm comm, msc_error *err) {
  return reduce_record(r, n_spheres, comm, false, err);
}

int msc_mpi_reduce_record_root(msc_reduction *r, int n_spheres, MPI_Comm comm, msc_error *err) {
  return reduce_record(r, n_spheres, comm, true, err);
}

int msc_mpi_gather_field(const msc_decomp *d, MPI_Comm comm, int root, int pad, int ncomp,
                         const double *local, double *global, msc_error *err) {
  int ranks = 0, me = 0, rc;
  if ((rc = MPI_Comm_size(comm, &ranks)) != MPI_SUCCESS) return mpi_fail(err, "MPI_Comm_size", rc);
  if ((rc = MPI_Comm_rank(comm, &me)) != MPI_SUCCESS) return mpi_fail(err, "MPI_Comm_rank", rc);
  if (ranks != d->parts[0] * d->parts[1] * d->parts[2] || root < 0 || root >= ranks || ncomp < 1 || pad < 0)
    return msc_error_set(err, "",
                         "gather: communicator of %d ranks, decomposition of %d, root %d, %d components",
                         ranks, d->parts[0] * d->parts[1] * d->parts[2], root, ncomp);
  msc_subdomain s;
  msc_decomp_subdomain(d, me, &s);
  msc_padded lay;
  msc_padded_init(&lay, s.size, pad);
  const size_t nc = (size_t)ncomp;
  if (s.cells * nc > INT_MAX) return msc_error_set(err, "", "gather: %zu values on one rank", s.cells * nc);
  double *mine = malloc((s.cells ? s.cells : 1) * nc * sizeof *mine);
  if (!mine) return msc_error_set(err, "", "gather: out of memory for %zu values", s.cells * nc);
  size_t k = 0;
  for (int z = 0; z < s.size[2]; z++)
    for (int y = 0; y < s.size[1]; y++) {
      memcpy(mine + k, local + nc * msc_padded_idx(&lay, 0, y, z), (size_t)s.size[0] * nc * sizeof *mine);
      k += (size_t)s.size[0] * nc;
    }
  int *counts = NULL, *displs = NULL;
  double *all = NULL;
  size_t total = (size_t)d->req.n[0] * (size_t)d->req.n[1] * (size_t)d->req.n[2] * nc;
  if (me == root) {
    if (total > INT_MAX) {
      free(mine);
      return msc_error_set(err, "", "gather: %zu values exceed MPI's int count", total);
    }
    counts = malloc((size_t)ranks * sizeof *counts);
    displs = malloc((size_t)ranks * sizeof *displs);
    all = malloc(total * sizeof *all);
    if (!counts || !displs || !all) {
      free(mine);
      free(counts);
      free(displs);
      free(all);
      return msc_error_set(err, "", "gather: out of memory for %zu values", total);
    }
    int off = 0;
    for (int r = 0; r < ranks; r++) {
      msc_subdomain t;
      msc_decomp_subdomain(d, r, &t);
      counts[r] = (int)(t.cells * nc);
      displs[r] = off;
      off += counts[r];
    }
  }
  rc = MPI_Gatherv(mine, (int)(s.cells * nc), MPI_DOUBLE, all, counts, displs, MPI_DOUBLE, root, comm);
  free(mine);
  if (rc != MPI_SUCCESS) {
    free(counts);
    free(displs);
    free(all);
    return mpi_fail(err, "MPI_Gatherv", rc);
  }
  if (me == root) {
    const size_t nx = (size_t)d->req.n[0], ny = (size_t)d->req.n[1];
    for (int r = 0; r < ranks; r++) {
      msc_subdomain t;
      msc_decomp_subdomain(d, r, &t);
      const double *in = all + displs[r];
      for (int z = t.lo[2]; z < t.hi[2]; z++)
        for (int y = t.lo[1]; y < t.hi[1]; y++) {
          const size_t run = (size_t)t.size[0] * nc;
          memcpy(global + nc * ((size_t)t.lo[0] + nx * ((size_t)y + ny * (size_t)z)), in, run * sizeof *in);
          in += run;
        }
    }
  }
  free(counts);
  free(displs);
  free(all);
  return 0;
}
