/* Checkpoint-and-stop at every window of a run, then resume: the records and stage results of the two parts
 * together must equal those of the uninterrupted run bit for bit (everything but the wall-clock MLUPS). The
 * stop points include the ends of stages, where the next stage starts from the state restored (a condense or
 * evaporate step reads the liquid volume observed before it: CI found a resume there that condensed from a
 * stale volume, tests/mpi/ranks_checkpoint.sh). Timer-free: the stop is asked through the control callback
 * after the k-th record, for k = 1 .. records - 1.
 *   run_resume_windows SPEC.json */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "meniscus/h5io.h"
#include "meniscus/run.h"
#include "meniscus_api/spec.h"

enum { MAX_ROWS = 256, MAX_GRAINS = 4, ROW_DOUBLES = 12 + 9 * 3 * MAX_GRAINS };

/* what a record or stage result says, as raw doubles (wall-clock MLUPS left out) */
typedef struct digest {
  long seq, step;
  int kind; /* 0 record, 1 stage result */
  int stage_index, n_liquid, n_gas, regime;
  char name[64];
  double v[ROW_DOUBLES];
} digest;

typedef struct collector {
  digest rows[MAX_ROWS];
  int n;
  int records;    /* records seen in this part */
  int stop_after; /* ask for checkpoint-and-stop once this many records were seen; 0 = never */
} collector;

static void put3(double *v, int *k, const double *a, int n) {
  for (int i = 0; i < 3 * n && i < 3 * MAX_GRAINS; i++) v[(*k)++] = a ? a[i] : 0.0;
}

static void on_record(void *u, const msc_record *r) {
  collector *c = u;
  c->records++;
  if (c->n >= MAX_ROWS) return;
  digest *d = &c->rows[c->n++];
  memset(d, 0, sizeof *d);
  d->kind = 0;
  d->seq = r->seq;
  d->step = r->step;
  d->stage_index = r->stage_index;
  d->n_liquid = r->n_liquid_clusters;
  d->n_gas = r->n_gas_clusters;
  d->regime = (int)r->regime;
  snprintf(d->name, sizeof d->name, "%s", r->stage_name);
  int k = 0;
  const double s[] = {r->time,     r->volume_liquid, r->saturation, r->water_content, r->suction, r->p_cap,
                      r->residual, r->max_velocity,  r->chi};
  for (size_t i = 0; i < sizeof s / sizeof *s; i++) d->v[k++] = s[i];
  put3(d->v, &k, r->position, r->n_grains);
  put3(d->v, &k, r->velocity, r->n_grains);
  put3(d->v, &k, r->force, r->n_grains);
  put3(d->v, &k, r->force_suction, r->n_grains);
  put3(d->v, &k, r->force_tension, r->n_grains);
  put3(d->v, &k, r->torque, r->n_grains);
}

static void on_stage(void *u, const msc_stage_result *r) {
  collector *c = u;
  if (c->n >= MAX_ROWS) return;
  digest *d = &c->rows[c->n++];
  memset(d, 0, sizeof *d);
  d->kind = 1;
  d->seq = r->index;
  d->step = r->step;
  d->regime = (int)r->regime;
  snprintf(d->name, sizeof d->name, "%s", r->name);
  int k = 0;
  d->v[k++] = r->time;
  d->v[k++] = r->volume_liquid;
  d->v[k++] = r->saturation;
  d->v[k++] = r->suction;
  put3(d->v, &k, r->force, r->n_grains);
  put3(d->v, &k, r->force_suction, r->n_grains);
  put3(d->v, &k, r->force_tension, r->n_grains);
  put3(d->v, &k, r->torque, r->n_grains);
}

static void on_progress(void *u, const msc_progress *p) {
  (void)u;
  (void)p;
}
static void on_log(void *u, const char *line) {
  (void)u;
  (void)line;
}

static msc_control control(void *u) {
  const collector *c = u;
  return c->stop_after > 0 && c->records >= c->stop_after ? MSC_CONTROL_CHECKPOINT_AND_STOP
                                                          : MSC_CONTROL_CONTINUE;
}

static int run(const msc_scene *scene, const char *result, const char *ck, bool resume, collector *col,
               msc_run_status *status) {
  msc_run_options opt;
  memset(&opt, 0, sizeof opt);
  opt.result_path = result;
  opt.checkpoint_path = ck;
  opt.resume = resume;
  opt.device_index = -1;
  opt.threads = 1;
  opt.cb = (msc_run_callbacks){.user = col,
                               .on_record = on_record,
                               .on_stage = on_stage,
                               .on_progress = on_progress,
                               .control = control,
                               .on_log = on_log};
  msc_error err;
  msc_error_clear(&err);
  if (msc_run_execute(scene, &opt, status, &err)) {
    fprintf(stderr, "run: %s\n", err.message);
    return -1;
  }
  if (*status != MSC_RUN_SUCCEEDED && *status != MSC_RUN_SUSPENDED)
    fprintf(stderr, "run ended %s: %s\n", msc_run_status_name(*status), err.message);
  return 0;
}

static bool same_row(const digest *a, const digest *b) {
  return a->kind == b->kind && a->seq == b->seq && a->step == b->step && a->stage_index == b->stage_index &&
         a->n_liquid == b->n_liquid && a->n_gas == b->n_gas && a->regime == b->regime &&
         strcmp(a->name, b->name) == 0 && memcmp(a->v, b->v, sizeof a->v) == 0;
}

/* the first value that differs, for the log */
static void explain(const digest *got, const digest *want) {
  for (int i = 0; i < ROW_DOUBLES; i++)
    if (memcmp(&got->v[i], &want->v[i], sizeof got->v[i]) != 0) {
      fprintf(stderr, "  value %d of the row: %.17g resumed vs %.17g uninterrupted\n", i, got->v[i],
              want->v[i]);
      return;
    }
  fprintf(stderr, "  step %ld vs %ld, clusters %d/%d vs %d/%d, regime %d vs %d\n", got->step, want->step,
          got->n_liquid, got->n_gas, want->n_liquid, want->n_gas, got->regime, want->regime);
}

int main(int argc, char **argv) {
  REQUIRE(argc == 2, "usage: run_resume_windows SPEC.json");
  msc_scene scene;
  msc_spec_errors errs;
  REQUIRE(msc_spec_load_file(argv[1], &scene, &errs) == 0, "spec %s: %s", argv[1],
          errs.count ? errs.items[0].message : "?");
  REQUIRE(scene.n_grains <= MAX_GRAINS, "at most %d grains", MAX_GRAINS);
  char dir[] = "/tmp/msc-resume-XXXXXX";
  REQUIRE(mkdtemp(dir) != NULL, "scratch folder");
  char full_h5[256], part_h5[256], ck_h5[256];
  snprintf(full_h5, sizeof full_h5, "%s/full.h5", dir);
  snprintf(part_h5, sizeof part_h5, "%s/part.h5", dir);
  snprintf(ck_h5, sizeof ck_h5, "%s/ck.h5", dir);

  static collector full, a, b;
  msc_run_status st;
  memset(&full, 0, sizeof full);
  REQUIRE(run(&scene, full_h5, NULL, false, &full, &st) == 0 && st == MSC_RUN_SUCCEEDED,
          "the uninterrupted run succeeds");
  REQUIRE(full.n < MAX_ROWS, "%d rows fit", full.n);
  printf("uninterrupted: %d records, %d rows with the stage results\n", full.records, full.n);
  int stopped = 0;
  for (int k = 1; k < full.records; k++) {
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    a.stop_after = k;
    unlink(part_h5);
    unlink(ck_h5);
    if (run(&scene, part_h5, ck_h5, false, &a, &st) || st != MSC_RUN_SUSPENDED) {
      CHECK(st == MSC_RUN_SUCCEEDED && a.records == full.records,
            "stop after record %d: neither suspended nor run to the end (%s)", k, msc_run_status_name(st));
      continue;
    }
    stopped++;
    const bool resumed = run(&scene, part_h5, ck_h5, true, &b, &st) == 0 && st == MSC_RUN_SUCCEEDED;
    CHECK(resumed, "stop after record %d: the resume succeeds (%s)", k, msc_run_status_name(st));
    if (!resumed) continue;
    int i = 0, first_bad = -1;
    for (int j = 0; j < a.n && i < full.n; j++, i++)
      if (first_bad < 0 && !same_row(&a.rows[j], &full.rows[i])) first_bad = i;
    for (int j = 0; j < b.n && i < full.n; j++, i++)
      if (first_bad < 0 && !same_row(&b.rows[j], &full.rows[i])) first_bad = i;
    const bool same = first_bad < 0 && a.n + b.n == full.n;
    if (first_bad >= 0)
      explain(first_bad < a.n ? &a.rows[first_bad] : &b.rows[first_bad - a.n], &full.rows[first_bad]);
    CHECK(
        same,
        "stop after record %d (step %ld): resumed rows differ from row %d (%s %ld '%s'), %d + %d rows vs %d",
        k, a.n > 0 ? a.rows[a.n - 1].step : -1L, first_bad,
        first_bad >= 0 && full.rows[first_bad].kind ? "stage" : "record",
        first_bad >= 0 ? full.rows[first_bad].step : -1L, first_bad >= 0 ? full.rows[first_bad].name : "",
        a.n, b.n, full.n);
    if (same)
      printf("stop after record %2d (step %5ld, stage %d): resumed = uninterrupted\n", k,
             a.rows[a.n - 1].step, a.rows[a.n - 1].stage_index);
  }
  CHECK(stopped == full.records - 1, "every window was a stop point (%d of %d)", stopped, full.records - 1);

  /* a checkpoint of another version (the cursor's layout word changed) is recognised before a resume, so the
   * daemon can start such a job over (server/worker.c) instead of failing it */
  memset(&a, 0, sizeof a);
  a.stop_after = 1;
  unlink(part_h5);
  unlink(ck_h5);
  REQUIRE(run(&scene, part_h5, ck_h5, false, &a, &st) == 0 && st == MSC_RUN_SUSPENDED,
          "a stop after record 1");
  msc_error why;
  msc_error_clear(&why);
  CHECK(msc_run_checkpoint_usable(ck_h5, &why) == 1, "this version's checkpoint is usable (%s)", why.message);
  msc_checkpoint ck;
  memset(&ck, 0, sizeof ck);
  REQUIRE(msc_checkpoint_read(ck_h5, &ck, &why) == 0, "read the checkpoint: %s", why.message);
  unsigned char *run_state = malloc(ck.run_size);
  REQUIRE(run_state && ck.run_size >= 4, "run state of %zu bytes", ck.run_size);
  memcpy(run_state, ck.run_state, ck.run_size);
  const uint32_t older = 0x4d534331u; /* "MSC1", the layout before the liquid bodies of the residual */
  memcpy(run_state, &older, sizeof older);
  const void *read_state = ck.run_state;
  ck.run_state = run_state;
  REQUIRE(msc_checkpoint_write(ck_h5, &ck, &why) == 0, "rewrite the checkpoint: %s", why.message);
  free(run_state);
  ck.run_state = read_state;
  msc_checkpoint_release(&ck);
  msc_error_clear(&why);
  CHECK(msc_run_checkpoint_usable(ck_h5, &why) == 0 && strstr(why.message, "another version"),
        "another version's checkpoint is not usable, and says why (%s)", why.message);
  printf("older layout: %s\n", why.message);
  memset(&b, 0, sizeof b);
  CHECK(run(&scene, part_h5, ck_h5, true, &b, &st) != 0 || st != MSC_RUN_SUCCEEDED,
        "a resume from it is refused");
  unlink(part_h5);
  unlink(ck_h5);
  unlink(full_h5);
  rmdir(dir);
  msc_scene_free(&scene);
  return msc_check_summary();
}
