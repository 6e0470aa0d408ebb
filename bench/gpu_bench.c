/* GPU benchmark of the two-phase step (D3Q19 hydro + D3Q7 phase field, double precision) on the CUDA
 * backend: GLUPS at 128^3, 256^3 and 512^3 (when the card holds it), without and with a few thousand fixed
 * grains; the device's copy bandwidth measured in the same run (cudaMemcpy D2D, bytes read + written); the
 * bytes per cell per step counted from the kernels; achieved bandwidth over the copy bandwidth; memory per
 * cell. Prints a table and, with --markdown FILE, appends the rows to FILE (bench/RESULTS.md format).
 * Bytes per lattice cell weight fluid cells by the full count and solid cells by their map bytes. Also: the
 * 128 x 1 launch shape (the default is 32 x 4) and the link-force option at 256^3 (unless --no-variants), and
 * per case the time of gather, ghosts + halo and sweep per step (device events). Streaming: in place (one
 * copy of each population set, the default) with A/B buffers as a variant at 256^3 (the same counted bytes
 * per step, twice the population memory), and 640^3 in place (does not fit 80 GB with A/B).
 * gpu_bench [--markdown FILE]
 * [--commit ID] [--sizes 128,256,512] [--grains 3000] [--no-variants]
 *             [--only-grains] */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cuda/cuda_info.h"
#include "meniscus/backend.h"

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double urand(void) {
  rng_state ^= rng_state << 13;
  rng_state ^= rng_state >> 7;
  rng_state ^= rng_state << 17;
  return (double)(rng_state >> 11) / 9007199254740992.0;
}

static void lattice(msc_lattice_params *l, int n) {
  memset(l, 0, sizeof *l);
  l->n[0] = l->n[1] = l->n[2] = n;
  l->dx_si = l->dt_si = 1;
  l->n_fluids = 2;
  l->rho_liquid_lat = 1.0, l->rho_gas_lat = 1e-3;
  l->nu_liquid_lat = l->nu_gas_lat = 0.1;
  l->tau_liquid = l->tau_gas = 0.8;
  l->sigma_lat = 0.01, l->width_lat = 4, l->mobility_lat = 0.05;
  l->tau_phase = 0.05 / 0.25 + 0.5;
  l->beta_lat = 12 * 0.01 / 4, l->kappa_lat = 1.5 * 0.01 * 4;
  l->lattice = MSC_LATTICE_D3Q19, l->phase_lattice = MSC_LATTICE_D3Q7;
  l->collision = MSC_COLLISION_MRT;
}

/* random non-overlapping spheres of radius r filling the box (periodic), rejection sampling */
static int place_grains(int n, int count, double r, msc_solid_sphere *s) {
  int k = 0;
  for (long tries = 0; k < count && tries < 200L * count; tries++) {
    double c[3] = {urand() * n, urand() * n, urand() * n};
    int ok = 1;
    for (int j = 0; j < k && ok; j++) {
      double d2 = 0;
      for (int d = 0; d < 3; d++) {
        double dd = c[d] - s[j].center[d];
        dd -= n * round(dd / n);
        d2 += dd * dd;
      }
      ok = d2 > (2 * r + 1) * (2 * r + 1);
    }
    if (!ok) continue;
    memset(&s[k], 0, sizeof s[k]);
    memcpy(s[k].center, c, sizeof c);
    s[k].radius = r;
    s[k].contact_angle_deg = 60;
    k++;
  }
  return k;
}

typedef struct result {
  int n, grains, two_phase, rows, link, inplace;
  double glups, bytes_cell, mem_cell, gbs, ratio, solid_fraction;
  double ms_gather, ms_ghosts, ms_sweep; /* per step, from msc_cuda_step_breakdown */
  long steps;
} result;

/* rows: block rows of the per-cell kernels (1 or 4); link: the density-weighting link-force option;
 * inplace: one copy of each population set (1) or A/B buffers (0) */
static int run_case(const msc_backend_ops *ops, int n, int grains, int two_phase, int rows, int link,
                    int inplace, double free_bytes, result *res) {
  msc_lattice_params l;
  lattice(&l, n);
  l.density_link_force = link && two_phase;
  if (!two_phase) l.n_fluids = 1, l.rho_gas_lat = 1.0;
  msc_plan p;
  memset(&p, 0, sizeof p);
  p.lattice = true;
  p.phase_field = two_phase;
  p.solids = grains > 0;
  p.wetting = two_phase && grains > 0;
  p.grain_forces = grains > 0;
  p.q_hydro = 19, p.q_phase = two_phase ? 7 : 0;
  const size_t cells = (size_t)n * n * n;
  p.cells = cells;
  const double copies = inplace ? 1 : 2;
  /* + 16 bytes per cell of init_fields' input scratch (in place; freed after) */
  const double need =
      (double)cells *
      (copies * 19 * 8 + (two_phase ? copies * 7 * 8 + 8 : 0) + (grains ? 9 : 0) + (inplace ? 16 : 0)) * 1.02;
  memset(res, 0, sizeof *res);
  res->n = n, res->grains = grains, res->two_phase = two_phase, res->link = l.density_link_force;
  res->inplace = inplace;
  if (need > 0.92 * free_bytes) {
    printf("%4d^3 %5d grains: skipped, needs %.1f GiB of %.1f GiB free\n", n, grains, need / 1073741824.0,
           free_bytes / 1073741824.0);
    return 1;
  }
  msc_error err;
  msc_backend *b;
  if (ops->create(&l, &p, 0, &b, &err)) {
    printf("%4d^3: create failed: %s\n", n, err.message);
    return -1;
  }
  res->rows = msc_cuda_set_block_rows(b, rows);
  if (msc_cuda_set_streaming(b, inplace, &err)) {
    printf("%4d^3: %s\n", n, err.message);
    ops->destroy(b);
    return -1;
  }
  res->inplace = msc_cuda_streaming_inplace(b);
  msc_solid_sphere *sp = grains ? calloc((size_t)grains, sizeof *sp) : NULL;
  int placed = grains ? place_grains(n, grains, n / 40.0, sp) : 0;
  msc_solids sol;
  memset(&sol, 0, sizeof sol);
  sol.spheres = sp, sol.n_spheres = placed;
  double *phi = NULL;
  int rc = -1;
  if (ops->set_solids(b, &sol, &err)) goto out;
  if (two_phase) {
    phi = malloc(cells * sizeof *phi);
    if (!phi) goto out;
    /* a drop of radius n/4 (real data: a non-trivial phi everywhere near the interface) */
    for (int z = 0; z < n; z++)
      for (int y = 0; y < n; y++)
        for (int x = 0; x < n; x++) {
          const double r =
              sqrt((x + .5 - n / 2.) * (x + .5 - n / 2.) + (y + .5 - n / 2.) * (y + .5 - n / 2.) +
                   (z + .5 - n / 2.) * (z + .5 - n / 2.));
          phi[x + (size_t)n * (y + (size_t)n * z)] = 0.5 * (1 + tanh(2 * (n / 4. - r) / 4.));
        }
  }
  if (ops->init_fields(b, phi, NULL, &err) || ops->step(b, 10, &err)) goto out;
  const long steps = n <= 128 ? 400 : n <= 256 ? 80 : n <= 512 ? 16 : 8;
  double t[3];
  for (int rep = 0; rep < 3; rep++) {
    const double t0 = now();
    if (ops->step(b, steps, &err)) goto out;
    t[rep] = now() - t0;
  }
  /* median of three */
  double med = t[0] + t[1] + t[2] - fmin(t[0], fmin(t[1], t[2])) - fmax(t[0], fmax(t[1], t[2]));
  msc_reduction r;
  memset(&r, 0, sizeof r);
  double *f = placed ? calloc((size_t)placed * 3, sizeof *f) : NULL;
  r.force = f;
  if (ops->reduce(b, &r, &err)) {
    free(f);
    goto out;
  }
  free(f);
  if (!r.finite) printf("%4d^3: WARNING: non-finite state after the benchmark\n", n);
  double ms[3];
  if (msc_cuda_step_breakdown(b, steps < 40 ? steps : 40, ms, &err)) goto out;
  res->ms_gather = ms[0], res->ms_ghosts = ms[1], res->ms_sweep = ms[2];
  res->steps = steps;
  res->glups = (double)cells * steps / med / 1e9;
  /* per lattice cell: fluid cells move the full count, solid cells only their map bytes */
  const double sf = 1.0 - r.volume_fluid / (double)cells;
  res->bytes_cell = (1.0 - sf) * (double)msc_cuda_bytes_per_cell_step(b) +
                    sf * (double)msc_cuda_bytes_per_solid_cell_step(b);
  res->mem_cell = (double)msc_cuda_bytes_per_cell_memory(b);
  res->gbs = res->glups * res->bytes_cell;
  res->solid_fraction = 1.0 - r.volume_fluid / (double)cells;
  res->grains = placed;
  rc = 0;
out:
  if (rc && err.message[0]) printf("%4d^3: %s\n", n, err.message);
  ops->destroy(b);
  free(sp);
  free(phi);
  return rc;
}

int main(int argc, char **argv) {
  const char *md = NULL, *commit = "unknown";
  int sizes[4] = {128, 256, 512, 0}, nsizes = 3, grains = 3000, variants = 1, only_grains = 0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
      printf("usage: gpu_bench [--markdown FILE] [--commit ID] [--sizes 128,256,512] [--grains 3000]\n"
             "                 [--no-variants] [--only-grains]\n"
             "GLUPS of the CUDA two-phase step at each size, without and with fixed grains (--only-grains: "
             "with\n"
             "grains only), against the card's copy bandwidth measured in the same run; --no-variants leaves "
             "out\n"
             "the A/B, 128 x 1, link-force and 640^3 rows; --markdown appends the table to FILE.\n");
      return 0;
    }
    if (!strcmp(argv[i], "--markdown") && i + 1 < argc)
      md = argv[++i];
    else if (!strcmp(argv[i], "--commit") && i + 1 < argc)
      commit = argv[++i];
    else if (!strcmp(argv[i], "--no-variants"))
      variants = 0;
    else if (!strcmp(argv[i], "--only-grains"))
      only_grains = 1;
    else if (!strcmp(argv[i], "--grains") && i + 1 < argc)
      grains = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--sizes") && i + 1 < argc) {
      nsizes = 0;
      for (char *t = strtok(argv[++i], ","); t && nsizes < 4; t = strtok(NULL, ","))
        sizes[nsizes++] = atoi(t);
    }
  }
  const msc_backend_ops *ops = msc_backend_cuda();
  msc_device_info dev[1];
  if (!ops || msc_cuda_devices(dev, 1) < 1) {
    printf("SKIP: no CUDA backend or no GPU\n");
    return 77;
  }
  msc_error err;
  double copy_gbs;
  if (msc_cuda_copy_bandwidth(0, (size_t)2 << 30, 21, &copy_gbs, &err)) {
    printf("copy bandwidth failed: %s\n", err.message);
    return 1;
  }
  printf(
      "device: %s (%.1f GiB)\ncopy bandwidth (cudaMemcpy D2D 2 GiB, read+write, median of 21): %.1f GB/s\n",
      dev[0].name, dev[0].memory_total / 1073741824.0, copy_gbs);
  result res[32];
  int nres = 0;
  for (int i = 0; i < nsizes; i++)
    for (int g = only_grains; g < 2; g++) {
      msc_cuda_devices(dev, 1);
      if (run_case(ops, sizes[i], g ? grains : 0, 1, 4, 0, 1, (double)dev[0].memory_free, &res[nres]) == 0)
        nres++;
    }
  msc_cuda_devices(dev, 1);
  if (!only_grains && run_case(ops, 256, 0, 0, 4, 0, 1, (double)dev[0].memory_free, &res[nres]) == 0)
    nres++; /* one fluid, reference */
  if (variants && !only_grains) {
    /* A/B streaming (size, grains?, rows, link, in place), rows of 128 (the default is 32 x 4 tiles), the
     * link-force option, and 640^3 in place */
    const int vs[8][5] = {{256, 0, 4, 0, 0}, {256, 1, 4, 0, 0}, {256, 0, 1, 0, 1}, {256, 1, 1, 0, 1},
                          {256, 0, 4, 1, 1}, {256, 1, 4, 1, 1}, {640, 0, 4, 0, 1}, {640, 0, 4, 0, 0}};
    for (int i = 0; i < 8; i++) {
      msc_cuda_devices(dev, 1);
      if (run_case(ops, vs[i][0], vs[i][1] ? grains : 0, 1, vs[i][2], vs[i][3], vs[i][4],
                   (double)dev[0].memory_free, &res[nres]) == 0)
        nres++;
    }
  }
  printf("\n%-8s %-6s %6s %7s %4s %4s %-6s %8s %7s %8s %7s %7s %7s %7s %8s\n", "size", "phases", "grains",
         "solid", "rows", "link", "stream", "GLUPS", "B/cell", "GB/s", "ratio", "mem B/c", "gath ms",
         "ghst ms", "sweep ms");
  for (int i = 0; i < nres; i++) {
    result *r = &res[i];
    r->ratio = r->gbs / copy_gbs;
    printf("%4d^3   %-6s %6d %6.1f%% %4d %4d %-6s %8.3f %7.0f %8.1f %7.3f %7.0f %7.3f %7.3f %8.3f\n", r->n,
           r->two_phase ? "two" : "one", r->grains, 100 * r->solid_fraction, r->rows, r->link,
           r->inplace ? "inpl" : "A/B", r->glups, r->bytes_cell, r->gbs, r->ratio, r->mem_cell, r->ms_gather,
           r->ms_ghosts, r->ms_sweep);
  }
  if (md) {
    FILE *f = fopen(md, "a");
    if (!f) {
      printf("cannot append to %s\n", md);
      return 1;
    }
    time_t tt = time(NULL);
    char date[32];
    strftime(date, sizeof date, "%Y-%m-%d", gmtime(&tt));
    fprintf(f, "\n### CUDA two-phase step: %s, %s, commit %s\n\n", dev[0].name, date, commit);
    fprintf(f,
            "Copy bandwidth (cudaMemcpy D2D, 2 GiB, read + write, median of 21): %.1f GB/s. Streaming: in "
            "place (AA pattern, one copy) unless the row says A/B; double precision, D3Q19 + D3Q7, MRT.\n\n",
            copy_gbs);
    fprintf(
        f,
        "| size | phases | grains | solid | block rows | link force | streaming | GLUPS | bytes/cell/step "
        "(counted) | GB/s | ratio to copy | memory bytes/cell | gather / ghosts+halo / sweep ms per step |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < nres; i++) {
      result *r = &res[i];
      fprintf(f,
              "| %d^3 | %s | %d | %.1f %% | %d | %s | %s | %.3f | %.0f | %.1f | %.3f | %.0f | %.3f / %.3f / "
              "%.3f |\n",
              r->n, r->two_phase ? "two" : "one", r->grains, 100 * r->solid_fraction, r->rows,
              r->link ? "on" : "off", r->inplace ? "in place" : "A/B", r->glups, r->bytes_cell, r->gbs,
              r->ratio, r->mem_cell, r->ms_gather, r->ms_ghosts, r->ms_sweep);
    }
    fclose(f);
  }
  return 0;
}
