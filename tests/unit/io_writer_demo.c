/* A driver for the results writer, used by the io_*.py tests.
 *   io_writer_demo layout OUT.h5
 *     3 grains, 50 records, 3 stages, 2 snapshots, then close.
 *   io_writer_demo forever OUT.h5 SLEEP_MS [N_GRAINS]
 *     appends records until killed, printing "flushed SEQ" after each flush (3 grains by default).
 *   io_writer_demo resume OUT.h5 KEEP N
 *     reopens OUT.h5 for a resume keeping KEEP records, appends records KEEP .. N-1, closes.
 *   io_writer_demo checkpoints PATH BYTES
 *     writes checkpoint generations 0, 1, ... until killed, printing "checkpoint G" after each.
 * Every value is a formula of (record, grain, component) that the scripts recompute (io_common.py), the
 * /clusters rows too (fill_clusters). */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "meniscus/h5io.h"

enum { NG = 3 };

static double grain_value(int set, long i, int g, int c) {
  return set * 1000.0 + (double)i + 0.01 * g + 0.001 * c;
}
static double stress_value(int kind, long i, int a, int b) {
  return kind * 100.0 + (double)i + 0.1 * a + 0.01 * b;
}

/* Record i's clusters (io_common.cluster_rows): i % 5 liquid clusters, liquid cluster l of volume 10 (l + 1)
 * + i cells touching grains 0 .. l % 3, spans l & 3, on a wall face when l is odd; one gas cluster of 1000 +
 * i cells touching every grain, spanning x, y and z. One cell is 1e-12 m^3. The arrays are static: the writer
 * copies them at the append. */
static void fill_clusters(msc_record *r, long i) {
  static double lv[5], gv[1];
  static int lcount[5], loff[6], lgrains[15], goff[2] = {0, 3}, ggrains[3] = {0, 1, 2}, gcount[1] = {3};
  static bool ltouch[5], gtouch[1];
  static uint8_t lspans[5], gspans[1] = {7};
  static msc_clusters liquid, gas;
  int nl = (int)(i % 5), at = 0;
  for (int l = 0; l < nl; l++) {
    lv[l] = 10.0 * (l + 1) + (double)i;
    loff[l] = at;
    for (int g = 0; g <= l % 3; g++) lgrains[at++] = g;
    lcount[l] = l % 3 + 1;
    ltouch[l] = l % 2 == 1;
    lspans[l] = (uint8_t)(l & 3);
  }
  loff[nl] = at;
  liquid = (msc_clusters){.count = nl,
                          .volume = lv,
                          .n_grains_touched = lcount,
                          .grains = lgrains,
                          .grains_offset = loff,
                          .touches_boundary = ltouch,
                          .spans = lspans,
                          .largest = -1};
  gv[0] = 1000.0 + (double)i;
  gas = (msc_clusters){.count = 1,
                       .volume = gv,
                       .n_grains_touched = gcount,
                       .grains = ggrains,
                       .grains_offset = goff,
                       .touches_boundary = gtouch,
                       .spans = gspans,
                       .largest = 0};
  r->liquid_clusters = &liquid;
  r->gas_clusters = &gas;
  r->cluster_cell_volume = 1e-12;
}

static void fill_record(msc_record *r, long i, double buf[7][NG * 3], int n_grains) {
  memset(r, 0, sizeof *r);
  fill_clusters(r, i);
  r->seq = i;
  r->step = 200 * i;
  r->time = 1e-3 * (double)i;
  r->stage_index = (int)(i / 17);
  snprintf(r->stage_name, sizeof r->stage_name, "stage%d", r->stage_index);
  r->volume_liquid = 1e-11 * (double)(i + 1);
  r->saturation = (double)i / 100.0;
  r->water_content = (double)i / 200.0;
  r->suction = 100.0 + (double)i;
  r->p_cap = 50.0 + (double)i;
  r->chi = r->p_cap / r->suction;
  r->residual = 1.0 / (double)(i + 1);
  r->max_velocity = 1e-4 * (double)i;
  r->mlups = 10.0 + (double)i;
  r->n_liquid_clusters = (int)(i % 5);
  r->n_gas_clusters = 1;
  r->regime = (msc_regime)(i % 5);
  r->n_grains = n_grains;
  for (int g = 0; g < n_grains; g++) {
    buf[6][g] = 1e-3 * (g + 1);
    for (int s = 0; s < 6; s++)
      for (int c = 0; c < 3; c++) buf[s][3 * g + c] = grain_value(s, i, g, c);
  }
  if (n_grains) {
    r->radius = buf[6];
    r->position = buf[0];
    r->velocity = buf[1];
    r->force = buf[2];
    r->force_suction = buf[3];
    r->force_tension = buf[4];
    r->torque = buf[5];
  }
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      r->stress_total[3 * a + b] = stress_value(0, i, a, b);
      r->stress_contact[3 * a + b] = stress_value(1, i, a, b);
      r->stress_capillary[3 * a + b] = stress_value(2, i, a, b);
    }
}

static void fill_meta(msc_h5_meta *m, const double *radius, int n_grains) {
  memset(m, 0, sizeof *m);
  m->spec_json = "{\"name\": \"io-demo\", \"scene\": {}}";
  m->lattice_json = "{\"lattice\": \"D3Q19\", \"tau\": 0.8}";
  m->plan_text = "plan: demo";
  m->stability_text = "stable";
  m->version = "0.1.0";
  m->commit = "demo";
  m->device = "cpu";
  m->n_grains = n_grains;
  m->grain_radius = radius;
  m->grid[0] = 8;
  m->grid[1] = 6;
  m->grid[2] = 4;
  m->dx = 1e-4;
}

static void sleep_ms(long ms) {
  struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
  nanosleep(&ts, NULL);
}

static int fail(const char *what, const msc_error *e) {
  fprintf(stderr, "io_writer_demo: %s: %s\n", what, e->message);
  return 1;
}

static int layout(const char *path) {
  double radius[NG] = {1e-3, 2e-3, 3e-3};
  msc_h5_meta m;
  fill_meta(&m, radius, NG);
  msc_error e;
  msc_h5_writer *w;
  if (msc_h5_open(path, &m, false, 0, 0, 0, &w, &e)) return fail("open", &e);
  double buf[7][NG * 3];
  enum { NX = 8, NY = 6, NZ = 4, CELLS = NX * NY * NZ };
  static double phi[CELLS], pressure[CELLS], velocity[3 * CELLS];
  static uint8_t solid[CELLS];
  for (long i = 0; i < 50; i++) {
    msc_record r;
    fill_record(&r, i, buf, NG);
    if (i == 7) r.suction = NAN;
    if (i == 9) buf[2][3 * 1 + 2] = INFINITY;
    if (msc_h5_append_record(w, &r, &e)) return fail("append", &e);
    if (i % 17 == 16 || i == 49) {
      int k = (int)(i / 17);
      double f[3][NG * 3];
      for (int s = 0; s < 3; s++)
        for (int g = 0; g < NG; g++)
          for (int c = 0; c < 3; c++) f[s][3 * g + c] = s * 100.0 + k + 0.01 * g + 0.001 * c;
      static const char *const names[3] = {"equilibrate", "condense", "evaporate"};
      msc_stage_result st = {.index = k,
                             .step = 1000L * (k + 1),
                             .time = 0.5 * (k + 1),
                             .volume_liquid = 1e-11 * (k + 1),
                             .saturation = 0.1 * (k + 1),
                             .suction = 10.0 * (k + 1),
                             .regime = (msc_regime)(k + 1),
                             .n_grains = NG,
                             .force = f[0],
                             .force_suction = f[1],
                             .force_tension = f[2]};
      snprintf(st.name, sizeof st.name, "%s", names[k]);
      if (msc_h5_append_stage(w, &st, &e)) return fail("stage", &e);
    }
    if (i == 20 || i == 40) {
      int k = i == 20 ? 0 : 1;
      for (int z = 0; z < NZ; z++)
        for (int y = 0; y < NY; y++)
          for (int x = 0; x < NX; x++) {
            int c = x + NX * (y + NY * z);
            phi[c] = x + 10.0 * y + 100.0 * z + 1000.0 * k;
            pressure[c] = -phi[c];
            for (int d = 0; d < 3; d++) velocity[3 * c + d] = phi[c] + 0.25 * d;
            solid[c] = (uint8_t)((x + y + z) % 2);
          }
      msc_snapshot s = {.step = 200 * i,
                        .time = 1e-3 * (double)i,
                        .n = {NX, NY, NZ},
                        .dx = 1e-4,
                        .origin = {1e-3, 2e-3, 3e-3},
                        .phi = phi,
                        .pressure = pressure,
                        .velocity = velocity,
                        .solid = solid};
      if (msc_h5_write_snapshot(w, &s, &e)) return fail("snapshot", &e);
    }
  }
  if (msc_h5_close(w, &e)) return fail("close", &e);
  return 0;
}

static int forever(const char *path, long ms) {
  double radius[NG] = {1e-3, 2e-3, 3e-3};
  msc_h5_meta m;
  fill_meta(&m, radius, NG);
  msc_error e;
  msc_h5_writer *w;
  if (msc_h5_open(path, &m, false, 0, 0, 0, &w, &e)) return fail("open", &e);
  double buf[7][NG * 3];
  for (long i = 0;; i++) {
    msc_record r;
    fill_record(&r, i, buf, NG);
    if (msc_h5_append_record(w, &r, &e) || msc_h5_flush(w, &e)) return fail("append", &e);
    printf("flushed %ld\n", i);
    fflush(stdout);
    if (ms > 0) sleep_ms(ms);
  }
}

/* forever with n grains (heavier records: the chunk index of /grains grows by one chunk per few records) */
static int forever_many(const char *path, long ms, int n) {
  double *radius = malloc((size_t)n * sizeof *radius), *sets = malloc((size_t)n * 18 * sizeof *sets);
  if (!radius || !sets) {
    free(radius);
    free(sets);
    return 1;
  }
  for (int g = 0; g < n; g++) radius[g] = 1e-4;
  msc_h5_meta m;
  fill_meta(&m, radius, n);
  msc_error e;
  msc_h5_writer *w;
  if (msc_h5_open(path, &m, false, 0, 0, 0, &w, &e)) return fail("open", &e);
  double buf[7][NG * 3];
  for (long i = 0;; i++) {
    msc_record r;
    fill_record(&r, i, buf, 0);
    for (int s = 0; s < 6; s++)
      for (int g = 0; g < n; g++)
        for (int c = 0; c < 3; c++) sets[(size_t)s * 3 * n + 3 * g + c] = grain_value(s, i, g, c);
    r.n_grains = n;
    r.radius = radius;
    r.position = sets;
    r.velocity = sets + 3 * n;
    r.force = sets + 6 * n;
    r.force_suction = sets + 9 * n;
    r.force_tension = sets + 12 * n;
    r.torque = sets + 15 * n;
    if (msc_h5_append_record(w, &r, &e) || msc_h5_flush(w, &e)) return fail("append", &e);
    printf("flushed %ld\n", i);
    fflush(stdout);
    if (ms > 0) sleep_ms(ms);
  }
}

/* resume: reopen a file, keep its first `keep` records (and every stage and snapshot), append up to n */
static int resume(const char *path, long keep, long n) {
  msc_error e;
  msc_h5_writer *w;
  if (msc_h5_open(path, NULL, true, keep, -1, -1, &w, &e)) return fail("resume", &e);
  double buf[7][NG * 3];
  for (long i = keep; i < n; i++) {
    msc_record r;
    fill_record(&r, i, buf, NG);
    if (msc_h5_append_record(w, &r, &e)) return fail("append", &e);
  }
  if (msc_h5_close(w, &e)) return fail("close", &e);
  return 0;
}

static int checkpoints(const char *path, size_t bytes) {
  unsigned char *blob = malloc(bytes ? bytes : 1);
  if (!blob) return 1;
  for (long g = 0;; g++) {
    for (size_t i = 0; i < bytes; i++) blob[i] = (unsigned char)((i * 7 + (size_t)g) & 0xff);
    char run[64];
    int len = snprintf(run, sizeof run, "generation %ld", g);
    msc_checkpoint ck = {.lattice_state = blob,
                         .lattice_size = bytes,
                         .run_state = run,
                         .run_size = (size_t)len,
                         .step = g,
                         .records = 10 * g,
                         .stages = (int)g,
                         .snapshots = 1};
    msc_error e;
    if (msc_checkpoint_write(path, &ck, &e)) {
      free(blob);
      return fail("checkpoint", &e);
    }
    printf("checkpoint %ld\n", g);
    fflush(stdout);
  }
}

int main(int argc, char **argv) {
  if (argc >= 3 && strcmp(argv[1], "layout") == 0) return layout(argv[2]);
  if (argc >= 5 && strcmp(argv[1], "forever") == 0 && atoi(argv[4]) != NG)
    return forever_many(argv[2], atol(argv[3]), atoi(argv[4]) > 0 ? atoi(argv[4]) : 1);
  if (argc >= 4 && strcmp(argv[1], "forever") == 0) return forever(argv[2], atol(argv[3]));
  if (argc >= 5 && strcmp(argv[1], "resume") == 0) return resume(argv[2], atol(argv[3]), atol(argv[4]));
  if (argc >= 4 && strcmp(argv[1], "checkpoints") == 0) return checkpoints(argv[2], (size_t)atol(argv[3]));
  fprintf(stderr,
          "usage: io_writer_demo layout OUT.h5 | forever OUT.h5 SLEEP_MS [N_GRAINS] | resume OUT.h5 KEEP N | "
          "checkpoints PATH BYTES\n");
  return 2;
}
