/* GPU-only physics sanity: Laplace drops at density ratio 1000 on the CUDA backend. Checks the liquid volume
 * is conserved to rounding (the phase-field scheme is conservative: sum of h is invariant), the pressure jump
 * matches 2 sigma / R within 10 % (W = 4, R = 8..16: the model's own discretisation error is a few per cent,
 * docs/model.md 11), and spurious currents stay small. As in tests/physics/lbm_laplace.c the pressure starts
 * at the Laplace jump (the run only relaxes spurious modes) and p_in, p_out are averages over r < R/2 and
 * r > R + 2W. (The first GPU run, 2026-12-12, started from p = 0 and read single cells: R = 8 and 12 were
 * within 2.7 % and 3.7 %, R = 16 was 20 % off after 4000 steps, not yet relaxed.) Exits 77 without a GPU. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scenes.h"

/* engine/cuda/cuda_info.h (not on this test's include path) */
int msc_cuda_set_streaming(msc_backend *b, int inplace, msc_error *err);
size_t msc_cuda_bytes_per_cell_memory(const msc_backend *b);

/* Device memory a two-phase 128^3 backend takes (the driver's free memory before and after create +
 * init_fields), per cell: in place (the default) one copy of g and h, 216 B/cell counted; A/B two copies,
 * 424. The measured in-place figure must be within 10 % of the counted one (the rest: reduction buffers, the
 * halo of phi, the allocator's granularity) and below 0.6 of the A/B one. Measured after a warm-up pass. */
static int memory_check(const msc_backend_ops *gpu) {
  double per[2] = {0, 0};
  size_t counted[2] = {0, 0};
  /* pass 0 warms up (kernel modules load on first launch and take device memory): not counted */
  for (int pass = 0; pass < 3; pass++) {
    const int inplace = pass < 2;
    gpu_scene t;
    memset(&t, 0, sizeof t);
    scene_lat(&t.lat, 128, 128, 128, 2, 1000, 0.1, 0.1);
    scene_plan(&t);
    const size_t n = scene_cells(&t);
    double *phi = calloc(n, sizeof *phi);
    msc_device_info d0, d1;
    msc_error err;
    msc_backend *b = NULL;
    if (!phi || msc_cuda_devices(&d0, 1) < 1 || gpu->create(&t.lat, &t.plan, 0, &b, &err) ||
        msc_cuda_set_streaming(b, inplace, &err) || gpu->init_fields(b, phi, NULL, &err) ||
        msc_cuda_devices(&d1, 1) < 1) {
      printf("memory check: FAIL (%s)\n", phi ? err.message : "out of memory");
      if (b) gpu->destroy(b);
      free(phi);
      return 1;
    }
    if (pass == 0) {
      gpu->destroy(b);
      free(phi);
      continue;
    }
    per[inplace] = ((double)d0.memory_free - (double)d1.memory_free) / (double)n;
    counted[inplace] = msc_cuda_bytes_per_cell_memory(b);
    gpu->destroy(b);
    free(phi);
  }
  const int ok = counted[1] == 19 * 8 + 7 * 8 + 8 && counted[0] == 2 * (19 + 7) * 8 + 8 &&
                 fabs(per[1] - (double)counted[1]) <= 0.1 * (double)counted[1] && per[1] < 0.6 * per[0];
  printf("memory per cell, 128^3 two-phase: in place %.1f B measured (%zu counted), A/B %.1f B measured (%zu "
         "counted) %s\n",
         per[1], counted[1], per[0], counted[0], ok ? "ok" : "FAIL");
  return ok ? 0 : 1;
}

int main(void) {
  const msc_backend_ops *gpu = msc_backend_cuda();
  msc_device_info dev[1];
  if (!gpu || msc_cuda_devices(dev, 1) < 1) {
    printf("SKIP: no CUDA backend or no GPU here\n");
    return 77;
  }
  int failures = 0;
  /* device discovery (what meniscusd --gpus auto places workers on, server/worker.c): every listed device has
   * a name, free <= total memory, and a backend can be created on it; an index past the list is refused */
  msc_device_info all[16];
  const int nd = msc_cuda_devices(all, 16);
  for (int i = 0; i < nd; i++) {
    gpu_scene t;
    memset(&t, 0, sizeof t);
    scene_lat(&t.lat, 8, 8, 8, 1, 1, 0.1, 0.1);
    scene_plan(&t);
    msc_error err;
    msc_backend *b = NULL;
    const int made = gpu->create(&t.lat, &t.plan, all[i].index, &b, &err) == 0;
    const int ok =
        made && all[i].name[0] && all[i].memory_free <= all[i].memory_total && all[i].memory_total > 0;
    printf("device %d: %s, %.1f of %.1f GiB free, backend %s %s\n", all[i].index, all[i].name,
           all[i].memory_free / 1073741824.0, all[i].memory_total / 1073741824.0,
           made ? "created" : err.message, ok ? "ok" : "FAIL");
    failures += !ok;
    if (made) gpu->destroy(b);
  }
  {
    gpu_scene t;
    memset(&t, 0, sizeof t);
    scene_lat(&t.lat, 8, 8, 8, 1, 1, 0.1, 0.1);
    scene_plan(&t);
    msc_error err;
    msc_backend *b = NULL;
    const int refused = gpu->create(&t.lat, &t.plan, nd, &b, &err) != 0;
    printf("device %d (past the list): %s %s\n", nd, refused ? err.message : "created",
           refused ? "ok" : "FAIL");
    failures += !refused;
    if (!refused) gpu->destroy(b);
  }
  failures += memory_check(gpu);
  const double radii[3] = {8, 12, 16};
  const int L = 64;
  printf("%-10s %6s %12s %12s %9s %12s %10s\n", "R", "steps", "dp", "2 sigma/R", "rel.err", "vol drift",
         "max|u|");
  for (int i = 0; i < 3; i++) {
    gpu_scene s;
    memset(&s, 0, sizeof s);
    scene_lat(&s.lat, L, L, L, 2, 1000, 0.1, 0.1);
    s.dv = radii[i];
    s.phi = scene_fill_phi(&s, sdf_drop_centre);
    scene_plan(&s);
    const size_t n = scene_cells(&s);
    const double ref = 2 * s.lat.sigma_lat / radii[i];
    double *p = malloc(n * sizeof *p);
    if (!s.phi || !p) return 1;
    for (size_t c = 0; c < n; c++) p[c] = ref * s.phi[c]; /* lattice pressure: the Laplace jump */
    msc_error err;
    msc_backend *b;
    if (gpu->create(&s.lat, &s.plan, 0, &b, &err) || gpu->init_fields(b, s.phi, p, &err)) {
      printf("FAIL: %s\n", err.message);
      return 1;
    }
    msc_reduction r0 = {0}, r1 = {0};
    const long steps = 4000;
    if (gpu->reduce(b, &r0, &err) || gpu->step(b, steps, &err) || gpu->reduce(b, &r1, &err) ||
        gpu->fetch_field(b, MSC_FIELD_PRESSURE, p, &err)) {
      printf("FAIL: %s\n", err.message);
      return 1;
    }
    double pin = 0, pout = 0, nin = 0, nout = 0;
    for (int z = 0; z < L; z++)
      for (int y = 0; y < L; y++)
        for (int x = 0; x < L; x++) {
          const double dx = x + .5 - L / 2., dy = y + .5 - L / 2., dz = z + .5 - L / 2.;
          const double r = sqrt(dx * dx + dy * dy + dz * dz);
          const size_t c = x + (size_t)L * (y + (size_t)L * z);
          if (r < radii[i] / 2) pin += p[c], nin++;
          if (r > radii[i] + 2 * s.lat.width_lat) pout += p[c], nout++;
        }
    const double dp = pin / nin - pout / nout;
    const double rel = fabs(dp - ref) / ref,
                 drift = fabs(r1.volume_liquid - r0.volume_liquid) / r0.volume_liquid;
    const int ok = r1.finite && rel < 0.10 && drift < 1e-10 && r1.max_speed < 1e-3;
    failures += !ok;
    printf("%-10.0f %6ld %12.5e %12.5e %9.3f %12.3e %10.3e %s\n", radii[i], steps, dp, ref, rel, drift,
           r1.max_speed, ok ? "ok" : "FAIL");
    gpu->destroy(b);
    free(p);
    free(s.phi);
  }
  printf("%s\n", failures ? "FAIL" : "PASS");
  return failures ? 1 : 0;
}
