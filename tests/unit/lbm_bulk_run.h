/* The run both bulk-path tests share (unit_lbm_bulk_identity, unit_lbm_bulk_link): one scene of
 * tests/gpu/scenes.h through its protocol (moving solids re-solidified, the volume change applied) with one
 * kernel variant of the CPU step, returning the checkpoint blob to compare byte for byte. */
#ifndef MSC_TEST_LBM_BULK_RUN_H
#define MSC_TEST_LBM_BULK_RUN_H
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../gpu/scenes.h"
#include "lbm/cpu_state.h"
#include "lbm/kernel_params.h"
#include "lbm/step_bulk.h"

#define STEPS                                                                                                \
  30 /* every population streams through several blocks, row ends and (moving scene) re-solidings */

/* the SIMD variants compared with the generic path; avx512s: the streaming stores of large lattices
 * (step_bulk.h), forced on these small ones */
#define MSC_BULK_VARIANTS 4
static const int msc_bulk_variants[MSC_BULK_VARIANTS] = {MSC_LBM_KERNEL_SSE2, MSC_LBM_KERNEL_AVX2,
                                                         MSC_LBM_KERNEL_AVX512, MSC_LBM_KERNEL_AVX512_STREAM};
static const char *const msc_bulk_variant_names[MSC_BULK_VARIANTS] = {"sse2", "avx2", "avx512", "avx512s"};

/* runs scene s (its protocol, at most STEPS steps) with one kernel variant; returns the checkpoint blob */
static void *run_variant(const gpu_scene *s0, const double *pressure, int variant, size_t *size, int *bulk_on,
                         int *link_force) {
  gpu_scene s = *s0;
  const msc_backend_ops *ops = &msc_backend_cpu;
  msc_backend *b = NULL;
  msc_error err;
  void *blob = NULL;
  const long steps = s.steps < STEPS ? s.steps : STEPS;
  if (ops->create(&s.lat, &s.plan, 0, &b, &err)) {
    fprintf(stderr, "%s: create: %s\n", s.name, err.message);
    return NULL;
  }
  b->kernel_variant = variant;
  msc_solids sol;
  scene_solids(&s, &sol);
  if (ops->set_solids(b, &sol, &err) || ops->init_fields(b, s.phi, pressure, &err)) goto fail;
  msc_bulk bk;
  *bulk_on = msc_lbm_bulk_prepare(b, &bk);
  msc_kparams k;
  msc_kparams_make(b, &k);
  *link_force = k.link_force;
  long done = 0;
  int vc = 0;
  while (done < steps) {
    long chunk = steps - done;
    if (s.moving && chunk > s.resolid) chunk = s.resolid;
    if (s.volume_change && vc < 2) {
      const long at = (vc + 1) * steps / 3;
      if (chunk > at - done) chunk = at - done;
    }
    if (ops->step(b, chunk, &err)) goto fail;
    done += chunk;
    if (s.moving && done < steps) {
      for (int i = 0; i < s.n_spheres; i++)
        for (int d = 0; d < 3; d++) s.spheres[i].center[d] += s.spheres[i].velocity[d] * chunk;
      scene_solids(&s, &sol);
      if (ops->set_solids(b, &sol, &err)) goto fail;
    }
    if (s.volume_change && vc < 2 && done == (vc + 1) * steps / 3) {
      double applied;
      if (ops->change_volume(b, vc == 0 ? s.dv : -0.5 * s.dv, &applied, &err)) goto fail;
      vc++;
    }
  }
  if (ops->save_state(b, &blob, size, &err)) goto fail;
  ops->destroy(b);
  return blob;
fail:
  fprintf(stderr, "%s: %s\n", s.name, err.message);
  ops->destroy(b);
  free(blob);
  return NULL;
}

/* number of the first differing double of the blobs (header included), -1 if equal */
static long first_difference(const void *a, const void *b, size_t size) {
  const unsigned char *x = a, *y = b;
  for (size_t i = 0; i < size; i++)
    if (x[i] != y[i]) return (long)(i / sizeof(double));
  return -1;
}

#endif
