/* meniscus-mpi: `meniscus run` over MPI ranks (docs/scale-out.md section 8). Started by mpirun (or srun),
 * one process per rank:
 *
 *   mpirun -np N meniscus-mpi SPEC.json -o RESULT.h5 [--threads T] [--events EVENTS.ndjson] [--quiet]
 *                             [--checkpoint PATH [--checkpoint-every S] [--resume]]
 *
 * Rank 0 writes the results file (the same layout as one rank) and, with --events, one JSON line per log
 * line, progress, record (the keys of the daemon's records) and stage end, and a last line with how the run
 * ended, flushed as they come, for a caller that watches the run from outside (the daemon, server/mpi_job.c).
 * SIGTERM or SIGINT on rank 0 (mpirun forwards them) cancels the run at the next poll on every rank; with
 * --checkpoint the first one writes a checkpoint on every rank at the end of the window and stops (exit 4,
 * resumable with --resume on the same rank count), a second one cancels. Open MPI's mpirun kills the ranks
 * odls_base_sigkill_timeout seconds (default 1) after it forwards SIGTERM, which may come before the window
 * ends: SIGUSR1, which mpirun forwards and nothing else, asks for the same checkpoint-and-stop without that
 * deadline (`kill -USR1 <mpirun pid>`). */
#include <math.h>
#include <mpi.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "meniscus/run_mpi.h"
#include <jansson.h>

#include "meniscus_api/spec.h"

static volatile sig_atomic_t g_signals = 0, g_suspend = 0;

static void on_signal(int sig) {
  (void)sig;
  g_signals++;
}

static void on_suspend(int sig) {
  (void)sig;
  g_suspend = 1;
}

typedef struct tool_state {
  FILE *events;
  bool quiet;
  bool checkpointing;
} tool_state;

static msc_control tool_control(void *u) {
  const tool_state *st = u;
  if (g_signals == 0 && g_suspend && st->checkpointing) return MSC_CONTROL_CHECKPOINT_AND_STOP;
  if (g_signals == 0) return MSC_CONTROL_CONTINUE;
  /* as `meniscus run`: the first signal checkpoints and stops when checkpoints are on */
  if (g_signals == 1 && st->checkpointing) return MSC_CONTROL_CHECKPOINT_AND_STOP;
  return MSC_CONTROL_CANCEL;
}

/* JSON string body: quotes, backslashes and control characters escaped */
static void json_text(FILE *f, const char *s) {
  for (; *s; s++) {
    const unsigned char ch = (unsigned char)*s;
    if (ch == '"' || ch == '\\')
      fprintf(f, "\\%c", ch);
    else if (ch < 0x20)
      fprintf(f, "\\u%04x", ch);
    else
      fputc(ch, f);
  }
}

static void json_num(FILE *f, double v) {
  if (isfinite(v))
    fprintf(f, "%.17g", v);
  else
    fputs("null", f);
}

static void tool_log(void *u, const char *line) {
  tool_state *st = u;
  if (!st->quiet) fprintf(stderr, "meniscus-mpi: %s\n", line);
  if (!st->events) return;
  fputs("{\"event\":\"log\",\"line\":\"", st->events);
  json_text(st->events, line);
  fputs("\"}\n", st->events);
  fflush(st->events);
}

static void tool_progress(void *u, const msc_progress *p) {
  tool_state *st = u;
  if (!st->events) return;
  fprintf(st->events, "{\"event\":\"progress\",\"stage_index\":%d,\"n_stages\":%d,\"stage\":\"",
          p->stage_index, p->n_stages);
  json_text(st->events, p->stage_name);
  fprintf(st->events, "\",\"step\":%ld,\"fraction\":", p->step);
  json_num(st->events, p->fraction);
  fputs(",\"eta_s\":", st->events);
  json_num(st->events, p->eta_s);
  fputs(",\"mlups\":", st->events);
  json_num(st->events, p->mlups);
  fputs(",\"residual\":", st->events);
  json_num(st->events, p->residual);
  fputs("}\n", st->events);
  fflush(st->events);
}

static json_t *num(double v) {
  return isfinite(v) ? json_real(v) : json_null();
}

static json_t *vec3s(const double *v, int n) {
  json_t *a = json_array();
  for (int i = 0; i < n && a; i++) {
    json_t *t = json_array();
    for (int k = 0; k < 3; k++) json_array_append_new(t, num(v[3 * i + k]));
    json_array_append_new(a, t);
  }
  return a;
}

static json_t *mat9(const double *m) {
  json_t *a = json_array();
  for (int k = 0; k < 9 && a; k++) json_array_append_new(a, num(m[k]));
  return a;
}

static void emit(tool_state *st, const char *event, const char *key, json_t *o) {
  json_t *line = json_object();
  if (!line || !o) {
    json_decref(line);
    json_decref(o);
    return;
  }
  json_object_set_new(line, "event", json_string(event));
  json_object_set_new(line, key, o);
  char *text = json_dumps(line, JSON_COMPACT);
  if (text) {
    fputs(text, st->events);
    fputc('\n', st->events);
    fflush(st->events);
    free(text);
  }
  json_decref(line);
}

/* The record as the daemon stores it (server/worker.c record_json): the same keys, so series and streams of a
 * job over ranks look like those of any other job. */
#define MSC_EVENT_GRAIN_ARRAYS_MAX 64
static void tool_record(void *u, const msc_record *r) {
  tool_state *st = u;
  if (!st->events) return;
  json_t *o = json_object();
  if (!o) return;
  json_object_set_new(o, "seq", json_integer(r->seq));
  json_object_set_new(o, "step", json_integer(r->step));
  json_object_set_new(o, "time", num(r->time));
  json_object_set_new(o, "stage_index", json_integer(r->stage_index));
  json_object_set_new(o, "stage", json_string(r->stage_name));
  json_object_set_new(o, "volume_liquid", num(r->volume_liquid));
  json_object_set_new(o, "saturation", num(r->saturation));
  json_object_set_new(o, "water_content", num(r->water_content));
  json_object_set_new(o, "suction", num(r->suction));
  json_object_set_new(o, "p_cap", num(r->p_cap));
  json_object_set_new(o, "chi", num(r->chi));
  json_object_set_new(o, "residual", num(r->residual));
  json_object_set_new(o, "max_velocity", num(r->max_velocity));
  json_object_set_new(o, "mlups", num(r->mlups));
  json_object_set_new(o, "n_liquid_clusters", json_integer(r->n_liquid_clusters));
  json_object_set_new(o, "n_gas_clusters", json_integer(r->n_gas_clusters));
  json_object_set_new(o, "regime", json_string(msc_regime_name(r->regime)));
  json_object_set_new(o, "nonfinite", json_boolean(r->flags & MSC_RECORD_NONFINITE));
  json_object_set_new(o, "n_grains", json_integer(r->n_grains));
  if (r->n_grains > 0 && r->n_grains <= MSC_EVENT_GRAIN_ARRAYS_MAX) {
    if (r->force) json_object_set_new(o, "force", vec3s(r->force, r->n_grains));
    if (r->force_suction) json_object_set_new(o, "force_suction", vec3s(r->force_suction, r->n_grains));
    if (r->force_tension) json_object_set_new(o, "force_tension", vec3s(r->force_tension, r->n_grains));
    if (r->position) json_object_set_new(o, "position", vec3s(r->position, r->n_grains));
  }
  if (r->n_grains > 0) {
    json_object_set_new(o, "stress_total", mat9(r->stress_total));
    json_object_set_new(o, "stress_contact", mat9(r->stress_contact));
    json_object_set_new(o, "stress_capillary", mat9(r->stress_capillary));
  }
  emit(st, "record", "record", o);
}

static void tool_stage(void *u, const msc_stage_result *res) {
  tool_state *st = u;
  if (!st->events) return;
  json_t *o = json_object();
  if (!o) return;
  json_object_set_new(o, "index", json_integer(res->index));
  json_object_set_new(o, "name", json_string(res->name));
  json_object_set_new(o, "step", json_integer(res->step));
  json_object_set_new(o, "time", num(res->time));
  json_object_set_new(o, "volume_liquid", num(res->volume_liquid));
  json_object_set_new(o, "saturation", num(res->saturation));
  json_object_set_new(o, "suction", num(res->suction));
  json_object_set_new(o, "regime", json_string(msc_regime_name(res->regime)));
  if (res->n_grains > 0 && res->n_grains <= MSC_EVENT_GRAIN_ARRAYS_MAX && res->force)
    json_object_set_new(o, "force", vec3s(res->force, res->n_grains));
  emit(st, "stage", "stage", o);
}

static int run(int argc, char **argv, int rank) {
  const char *spec_path = NULL, *out_path = NULL, *events_path = NULL;
  msc_run_options opt;
  memset(&opt, 0, sizeof opt);
  opt.device_index = -1;
  tool_state st = {NULL, false, false};
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    const bool has_value = i + 1 < argc;
    if ((strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) && has_value) {
      out_path = argv[++i];
    } else if (strcmp(a, "--threads") == 0 && has_value) {
      opt.threads = atoi(argv[++i]);
    } else if (strcmp(a, "--events") == 0 && has_value) {
      events_path = argv[++i];
    } else if (strcmp(a, "--quiet") == 0) {
      st.quiet = true;
    } else if (strcmp(a, "--checkpoint") == 0 && has_value) {
      opt.checkpoint_path = argv[++i];
    } else if (strcmp(a, "--checkpoint-every") == 0 && has_value) {
      opt.checkpoint_every_s = atof(argv[++i]);
    } else if (strcmp(a, "--resume") == 0) {
      opt.resume = true;
    } else if (a[0] != '-' && !spec_path) {
      spec_path = a;
    } else {
      if (rank == 0) fprintf(stderr, "meniscus-mpi: unexpected argument %s\n", a);
      return 2;
    }
  }
  if (!spec_path || !out_path) {
    if (rank == 0)
      fprintf(stderr, "usage: mpirun -np N meniscus-mpi SPEC.json -o RESULT.h5 [--threads T] "
                      "[--events EVENTS.ndjson] [--quiet] [--checkpoint PATH [--checkpoint-every S] "
                      "[--resume]]\n");
    return 2;
  }
  if (opt.resume && !opt.checkpoint_path) {
    if (rank == 0) fprintf(stderr, "meniscus-mpi: --resume needs --checkpoint PATH\n");
    return 2;
  }
  if (opt.checkpoint_path && opt.checkpoint_every_s <= 0) opt.checkpoint_every_s = 300.0;
  st.checkpointing = opt.checkpoint_path != NULL;
  msc_scene scene;
  msc_spec_errors errs;
  msc_spec_errors_clear(&errs);
  if (msc_spec_load_file(spec_path, &scene, &errs) != 0) {
    if (rank == 0) {
      char buf[8192];
      msc_spec_errors_format(&errs, buf, sizeof buf);
      fprintf(stderr, "meniscus-mpi: %s is not a valid spec:\n%s", spec_path, buf);
    }
    return 1;
  }
  if (rank == 0 && events_path) {
    st.events = fopen(events_path, "a");
    if (!st.events) fprintf(stderr, "meniscus-mpi: cannot open %s; no events are written\n", events_path);
  }
  opt.result_path = out_path;
  opt.cb.user = &st;
  opt.cb.on_log = tool_log;
  opt.cb.on_progress = tool_progress;
  opt.cb.on_record = tool_record;
  opt.cb.on_stage = tool_stage;
  opt.cb.control = tool_control;
  msc_run_status status = MSC_RUN_FAILED;
  msc_error err;
  msc_error_clear(&err);
  const int rc = msc_run_execute_mpi(&scene, &opt, &status, &err);
  msc_scene_free(&scene);
  const bool ok = rc == 0 && status == MSC_RUN_SUCCEEDED;
  if (st.events) {
    fprintf(st.events, "{\"event\":\"end\",\"status\":\"%s\",\"message\":\"", msc_run_status_name(status));
    json_text(st.events, err.message);
    fputs("\"}\n", st.events);
    fclose(st.events);
  }
  if (rank == 0) {
    if (ok) {
      if (!st.quiet) fprintf(stderr, "meniscus-mpi: run succeeded; results in %s\n", out_path);
    } else {
      fprintf(stderr, "meniscus-mpi: run %s: %s%s%s\n", msc_run_status_name(status), err.path,
              err.path[0] ? ": " : "", err.message[0] ? err.message : "(no message)");
      if (status == MSC_RUN_SUSPENDED)
        fprintf(stderr, "meniscus-mpi: resume on the same rank count with --checkpoint %s --resume\n",
                opt.checkpoint_path);
    }
  }
  if (status == MSC_RUN_CANCELLED) return 3;
  if (rc == 0 && status == MSC_RUN_SUSPENDED) return 4; /* every rank wrote its checkpoint */
  return ok ? 0 : 1;
}

int main(int argc, char **argv) {
  if (MPI_Init(&argc, &argv) != MPI_SUCCESS) {
    fprintf(stderr, "meniscus-mpi: MPI_Init failed\n");
    return 1;
  }
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGUSR1, on_suspend);
  const int rc = run(argc, argv, rank);
  /* a failure seen by one rank alone (an I/O error of the writer) leaves the others in a collective:
   * take the whole job down rather than hang */
  if (rc == 1) MPI_Abort(MPI_COMM_WORLD, 1);
  MPI_Finalize();
  return rc;
}
