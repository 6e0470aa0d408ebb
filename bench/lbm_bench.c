/* Throughput of the CPU backend (issue 3 benchmark): MLUPS of the single- and two-phase steps at 64^3 and
 * 128^3, the machine's copy bandwidth measured in the same run (STREAM-like copy, bytes read + written), and
 * the share of the bandwidth bound: MLUPS_bound = bandwidth / (bytes each cell must move per step).
 * The last columns count the memory traffic with the write-allocate reads of ordinary stores, against the
 * copy's (1.5 x its counted bytes), since large lattices write their populations with streaming stores.
 * Both are also measured per CPU second of the process (cell updates / CPU s, bytes / CPU s): on a machine
 * shared with other work the wall-clock numbers measure the contention, the per-CPU-second ones the kernel.
 * A second table compares the kernel variants of engine/lbm/step_bulk.h (generic path of step.c, SSE2, AVX2,
 * AVX-512 bulk path; all bit-identical) at 64^3.
 * Usage: lbm_bench [seconds_per_case] (default 3). Prints markdown tables. */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "lbm/cpu_state.h"
#include "lbm/step_bulk.h"
#include "meniscus/backend.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* CPU seconds of the whole process (all threads) */
static double cpu_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static void load_average(char *out, size_t size) {
  FILE *f = fopen("/proc/loadavg", "r");
  double l1 = NAN, l5 = NAN, l15 = NAN;
  if (f) {
    if (fscanf(f, "%lf %lf %lf", &l1, &l5, &l15) != 3) l1 = l5 = l15 = NAN;
    fclose(f);
  }
  snprintf(out, size, "%.2f %.2f %.2f", l1, l5, l15);
}

/* best of 5 copies of 2 x 256 MiB (far beyond the caches); bytes = read + written (the write-allocate read
 * is not counted, as in the LBM's bytes per cell: both use ordinary stores). Returns bytes per wall second;
 * *per_cpu_s: bytes per CPU second of the same best copy (per core). */
static double copy_bandwidth(double *per_cpu_s) {
  const size_t n = (size_t)32 << 20;
  double *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
  *per_cpu_s = NAN;
  if (!a || !b) {
    free(a);
    free(b);
    return NAN;
  }
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) a[i] = (double)i, b[i] = 0;
  double best = INFINITY, best_cpu = INFINITY;
  for (int r = 0; r < 5; r++) {
    const double t0 = now(), c0 = cpu_now();
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; i++) b[i] = a[i];
    best = fmin(best, now() - t0);
    best_cpu = fmin(best_cpu, cpu_now() - c0);
    a[r] = b[n - 1 - r]; /* keep the copy observable */
  }
  free(a);
  free(b);
  *per_cpu_s = 2.0 * n * sizeof(double) / best_cpu;
  return 2.0 * n * sizeof(double) / best;
}

static void fill_lat(msc_lattice_params *l, int N, int two_phase) {
  memset(l, 0, sizeof *l);
  l->n[0] = l->n[1] = l->n[2] = N;
  l->n_fluids = two_phase ? 2 : 1;
  l->rho_liquid_lat = 1;
  l->rho_gas_lat = two_phase ? 1e-3 : 1;
  l->nu_liquid_lat = 0.1;
  l->nu_gas_lat = two_phase ? 0.15 : 0.1;
  l->tau_liquid = 0.8;
  l->sigma_lat = 0.01;
  l->width_lat = 4;
  l->mobility_lat = 0.05;
  l->tau_phase = 0.7;
  l->beta_lat = 12 * 0.01 / 4;
  l->kappa_lat = 1.5 * 0.01 * 4;
  l->lattice = MSC_LATTICE_D3Q19;
  l->phase_lattice = MSC_LATTICE_D3Q7;
}

/* steps for about `seconds` of stepping with kernel variant `variant`; returns MLUPS (wall); *stream: whether
 * the bulk path writes the populations with streaming stores (no write-allocate read, step_bulk.h) */
static double measure(int N, int two_phase, int variant, double seconds, double *mlups_per_cpu_s,
                      int *stream) {
  msc_lattice_params l;
  fill_lat(&l, N, two_phase);
  msc_plan p;
  memset(&p, 0, sizeof p);
  p.lattice = true;
  p.phase_field = two_phase;
  msc_backend *b;
  msc_error err;
  *mlups_per_cpu_s = NAN;
  if (msc_backend_cpu.create(&l, &p, 0, &b, &err)) {
    fprintf(stderr, "create: %s\n", err.message);
    return NAN;
  }
  b->kernel_variant = variant;
  msc_bulk bk;
  *stream = msc_lbm_bulk_prepare(b, &bk) && bk.stream;
  const size_t n = (size_t)N * N * N;
  double *phi = two_phase ? malloc(n * sizeof *phi) : NULL;
  if (phi)
    for (int z = 0; z < N; z++)
      for (int y = 0; y < N; y++)
        for (int x = 0; x < N; x++) {
          const double r = sqrt(pow(x + .5 - N / 2., 2) + pow(y + .5 - N / 2., 2) + pow(z + .5 - N / 2., 2));
          phi[x + (size_t)N * (y + (size_t)N * z)] = 0.5 * (1 + tanh(2 * (N / 4.0 - r) / 4));
        }
  if ((two_phase && !phi) || msc_backend_cpu.init_fields(b, phi, NULL, &err) ||
      msc_backend_cpu.step(b, 2, &err)) { /* warm-up: first touch */
    fprintf(stderr, "setup failed\n");
    free(phi);
    msc_backend_cpu.destroy(b);
    return NAN;
  }
  long steps = 0;
  const double t0 = now(), c0 = cpu_now();
  double t = t0;
  while (t - t0 < seconds) {
    msc_backend_cpu.step(b, 5, &err);
    steps += 5;
    t = now();
  }
  *mlups_per_cpu_s = (double)n * steps / (cpu_now() - c0) / 1e6;
  free(phi);
  msc_backend_cpu.destroy(b);
  return (double)n * steps / (t - t0) / 1e6;
}

int main(int argc, char **argv) {
  const double seconds = argc > 1 ? atof(argv[1]) : 3.0;
  char load0[64], load1[64];
  load_average(load0, sizeof load0);
  double bw_cpu;
  const double bw = copy_bandwidth(&bw_cpu);
  /* bytes each cell must move per step: every population read once and written once (D3Q19: 2 x 19 x 8),
   * two-phase adds h (D3Q7: 2 x 7 x 8) and phi written once and read once (2 x 8). The implementation also
   * re-reads h once to form phi (+7 x 8): counted in the "moved" column (docs/model.md section 12). */
  const double need[2] = {2 * 19 * 8, 2 * 19 * 8 + 2 * 7 * 8 + 2 * 8};
  const double moved[2] = {2 * 19 * 8, 2 * 19 * 8 + 3 * 7 * 8 + 2 * 8};
  /* the memory traffic, write-allocate reads included: the copy reads a line before it overwrites it (8 of
   * every 16 bytes counted: x 1.5); the LBM's ordinary stores do the same for every byte written (g, h, phi),
   * its streaming stores (large lattices) do not (phi is always stored ordinarily) */
  const double written[2] = {19 * 8, 19 * 8 + 7 * 8 + 8}, written_ordinary_streamed[2] = {0, 8};
  const int best = msc_lbm_bulk_best_variant();
  const char *vname[5] = {"auto", "generic", "sse2", "avx2", "avx512"};
  printf("threads %d, kernel %s; copy bandwidth %.2f GB/s (read + write), %.2f GB/s per CPU second; load "
         "average at start %s\n\n",
         omp_get_max_threads(), vname[best], bw / 1e9, bw_cpu / 1e9, load0);
  printf("| case | cells | MLUPS | bytes/cell needed | bound MLUPS | share of bound | bytes/cell moved | "
         "MLUPS per CPU s | bound per CPU s | share per CPU s | stores | traffic/cell incl. write-allocate | "
         "traffic share per CPU s |\n");
  printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  const int sizes[2] = {64, 128};
  for (int tp = 0; tp < 2; tp++)
    for (int s = 0; s < 2; s++) {
      double per_cpu;
      int stream;
      const double m = measure(sizes[s], tp, MSC_LBM_KERNEL_AUTO, seconds, &per_cpu, &stream);
      const double bound = bw / need[tp] / 1e6, bound_cpu = bw_cpu / need[tp] / 1e6;
      const double traffic = moved[tp] + (stream ? written_ordinary_streamed[tp] : written[tp]);
      printf(
          "| %s D3Q19%s | %d^3 | %.2f | %.0f | %.2f | %.1f %% | %.0f | %.2f | %.2f | %.1f %% | %s | %.0f | "
          "%.1f %% |\n",
          tp ? "two-phase" : "single-phase", tp ? "+D3Q7" : "", sizes[s], m, need[tp], bound, 100 * m / bound,
          moved[tp], per_cpu, bound_cpu, 100 * per_cpu / bound_cpu, stream ? "streaming" : "ordinary",
          traffic, 100 * per_cpu * 1e6 * traffic / (1.5 * bw_cpu));
      fflush(stdout);
    }
  printf("\nKernel variants at 64^3 (bit-identical results; MLUPS per CPU second, %.1f s each):\n\n",
         seconds / 2);
  printf("| case | generic (step.c) | sse2 | avx2 | avx512 |\n|---|---|---|---|---|\n");
  for (int tp = 0; tp < 2; tp++) {
    printf("| %s |", tp ? "two-phase D3Q19+D3Q7" : "single-phase D3Q19");
    double base = NAN;
    for (int v = MSC_LBM_KERNEL_GENERIC; v <= MSC_LBM_KERNEL_AVX512; v++) {
      if (v != MSC_LBM_KERNEL_GENERIC && !msc_lbm_bulk_supported(v)) {
        printf(" not on this CPU |");
        continue;
      }
      double per_cpu;
      int stream;
      measure(64, tp, v, seconds / 2, &per_cpu, &stream);
      if (v == MSC_LBM_KERNEL_GENERIC) {
        base = per_cpu;
        printf(" %.2f |", per_cpu);
      } else {
        printf(" %.2f (x%.1f) |", per_cpu, per_cpu / base);
      }
      fflush(stdout);
    }
    printf("\n");
  }
  load_average(load1, sizeof load1);
  printf("\nload average at end %s\n", load1);
  return 0;
}
