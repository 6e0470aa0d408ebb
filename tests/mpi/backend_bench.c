/* Wall time per step of the CPU backend over ranks and how much of it is spent waiting for the halo
 * (docs/scale-out.md section 3a; not a test, bench/RESULTS.md):
 *   mpiexec -n N mpi_backend_bench [NX NY NZ STEPS]
 * A fixed doublet with a liquid bridge (D3Q19 + D3Q7, MRT, wetting ghosts at the slab faces), one OpenMP
 * thread per rank (set OMP_NUM_THREADS). Prints, over the ranks: the largest time per step, the largest
 * share of it spent in MPI_Waitall of the step's two messages (what the interior did not hide), and the
 * bytes a rank sends per step. */
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../gpu/scenes.h"
#include "meniscus/backend_mpi.h"

int main(int argc, char **argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int nx = argc > 4 ? atoi(argv[1]) : 64, ny = argc > 4 ? atoi(argv[2]) : 64,
            nz = argc > 4 ? atoi(argv[3]) : 64;
  const long steps = argc > 4 ? atol(argv[4]) : 100;
  gpu_scene s;
  scene_make(5, &s); /* the doublet, resized */
  free(s.phi);
  scene_lat(&s.lat, nx, ny, nz, 2, 1000, 0.1, 0.1);
  for (int i = 0; i < 2; i++) {
    s.spheres[i].center[0] = nx * (i ? 0.7 : 0.3);
    s.spheres[i].center[1] = ny / 2.0;
    s.spheres[i].center[2] = nz / 2.0;
    s.spheres[i].radius = nx * 0.18;
  }
  s.phi = scene_fill_phi(&s, sdf_bridge);
  scene_plan(&s);
  msc_error err;
  msc_error_clear(&err);
  msc_backend *b = NULL;
  const msc_backend_ops *ops = &msc_backend_mpi_cpu;
  msc_solids sol;
  scene_solids(&s, &sol);
  if (ops->create(&s.lat, &s.plan, 0, &b, &err) || ops->set_solids(b, &sol, &err) ||
      ops->init_fields(b, s.phi, NULL, &err) || ops->step(b, 5, &err)) {
    if (rank == 0) fprintf(stderr, "mpi_backend_bench: %s\n", err.message);
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  msc_mpi_halo_stats a, z;
  msc_backend_mpi_halo_stats(b, &a);
  MPI_Barrier(MPI_COMM_WORLD);
  const double t0 = MPI_Wtime();
  if (ops->step(b, steps, &err)) MPI_Abort(MPI_COMM_WORLD, 1);
  const double t = MPI_Wtime() - t0;
  msc_backend_mpi_halo_stats(b, &z);
  const double wait = size > 1 ? (z.wait_seconds - a.wait_seconds) / (z.step_seconds - a.step_seconds) : 0;
  double tmax = 0, wmax = 0;
  unsigned long bytes = z.bytes_sent_step, bmax = 0;
  MPI_Reduce(&t, &tmax, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  MPI_Reduce(&wait, &wmax, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  MPI_Reduce(&bytes, &bmax, 1, MPI_UNSIGNED_LONG, MPI_MAX, 0, MPI_COMM_WORLD);
  if (rank == 0)
    printf("%d x %d x %d, %d rank%s: %.2f ms/step, %.1f MLUPS, waiting %.1f %% of the step, phi depth %d, "
           "%lu B/step sent per rank\n",
           nx, ny, nz, size, size == 1 ? "" : "s", 1e3 * tmax / steps,
           (double)nx * ny * nz * steps / tmax * 1e-6, 100 * wmax, z.depth_phi, bmax);
  ops->destroy(b);
  free(s.phi);
  MPI_Finalize();
  return 0;
}
