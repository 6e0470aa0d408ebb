/* meniscus: the offline runner and spec checker (DESIGN section 5a).
 *   meniscus run SPEC.json -o RESULT.h5   runs a spec with the daemon's engine and results file
 *   meniscus validate SPEC.json           prints the plan and the stability report without running
 * Exit status 0 on success, 1 when the run failed, diverged or was refused, 2 for usage errors. */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "meniscus/decomp.h"
#include "meniscus/run.h"
#include "meniscus/version.h"
#include "meniscus_api/spec.h"

static const char *usage_text =
    "usage: meniscus COMMAND [options]\n"
    "\n"
    "commands:\n"
    "  run SPEC.json -o RESULT.h5   run a job spec offline (same engine and results file as meniscusd)\n"
    "      --threads N              OpenMP threads (default: all cores)\n"
    "      --device cpu|cuda|cuda:N override the spec's device\n"
    "      --checkpoint PATH        write checkpoints to PATH (and on SIGINT/SIGTERM)\n"
    "      --checkpoint-every S     seconds between checkpoints (default 300 with --checkpoint)\n"
    "      --resume                 continue from --checkpoint PATH, appending to RESULT.h5\n"
    "      --quiet                  no progress on stderr\n"
    "  validate SPEC.json           parse and check a spec; print its lattice, plan and stability report\n"
    "  version                      print the version and commit\n"
    "\n"
    "client commands (meniscusd over HTTP; --url URL or $MENISCUS_URL, --token T or $MENISCUS_TOKEN):\n"
    "  submit SPEC.json [--watch]   submit a job, print its id; --watch follows it to the end\n"
    "  jobs                         list your jobs\n"
    "  status ID                    the job object as JSON\n"
    "  watch ID                     progress, stage and ETA until the job finishes\n"
    "  result ID -o FILE            download the HDF5 result\n"
    "  cancel ID                    cancel a job (keeps what it recorded)\n"
    "\n"
    "Progress goes to stderr; the exit status is 0 on success, 1 when the run failed, diverged, was refused\n"
    "or cancelled, 2 for usage errors. Specs are described in docs/spec.md.\n";

/* Signal flag for this process's one run: the engine polls it through the control callback. */
static volatile sig_atomic_t g_signal_count = 0;
static void on_signal(int sig) {
  (void)sig;
  g_signal_count++;
}

typedef struct cli_state {
  bool quiet;
  bool tty;
  bool checkpointing;
  double last_print;
} cli_state;

static msc_control cli_control(void *user) {
  cli_state *st = user;
  if (g_signal_count == 0) return MSC_CONTROL_CONTINUE;
  /* first signal: checkpoint and stop (resumable) when checkpoints are on; second: cancel at once */
  if (g_signal_count == 1 && st->checkpointing) return MSC_CONTROL_CHECKPOINT_AND_STOP;
  return MSC_CONTROL_CANCEL;
}

static void cli_progress(void *user, const msc_progress *p) {
  cli_state *st = user;
  if (st->quiet) return;
  char eta[32];
  if (isfinite(p->eta_s))
    snprintf(eta, sizeof eta, "%.0f s", p->eta_s);
  else
    snprintf(eta, sizeof eta, "?");
  fprintf(stderr, "%s[stage %d/%d %-14.14s] %5.1f%%  step %-8ld  ETA %-8s  %6.2f MLUPS  residual %.2e%s",
          st->tty ? "\r" : "", p->stage_index + 1, p->n_stages, p->stage_name, 100.0 * p->fraction, p->step,
          eta, p->mlups, p->residual, st->tty ? "   " : "\n");
  fflush(stderr);
}

static void cli_log(void *user, const char *line) {
  cli_state *st = user;
  if (st->quiet) return;
  fprintf(stderr, "%smeniscus: %s\n", st->tty ? "\r\033[K" : "", line);
}

static int load_spec(const char *path, msc_scene *scene) {
  msc_spec_errors errs;
  msc_spec_errors_clear(&errs);
  if (msc_spec_load_file(path, scene, &errs) == 0) return 0;
  char buf[8192];
  msc_spec_errors_format(&errs, buf, sizeof buf);
  fprintf(stderr, "meniscus: %s is not a valid spec:\n%s", path, buf);
  return -1;
}

static void print_report(const msc_run_report *r) {
  const msc_lattice_params *l = &r->lattice;
  printf("backend: %s\n", r->backend);
  if (r->plan.lattice) {
    printf("lattice: %d x %d x %d cells, dx = %.4g m, dt = %.4g s\n", l->n[0], l->n[1], l->n[2], l->dx_si,
           l->dt_si);
    printf("units: force %.4g N, pressure %.4g Pa, velocity %.4g m/s per lattice unit\n", l->force_scale_si,
           l->pressure_scale_si, l->velocity_scale_si);
  } else {
    printf("lattice: none (dry scene: DEM alone)\n");
  }
  char plan[4096];
  msc_plan_describe(&r->plan, plan, sizeof plan);
  printf("plan:\n%s", plan);
  printf("stability report:\n");
  for (int i = 0; i < r->stability.n_items; i++) {
    const msc_stability_item *it = &r->stability.items[i];
    printf("  %-24s %12.5g  %-2s %-10.5g %-8s %s\n", it->quantity, it->value, it->relation, it->limit,
           it->relation[0] ? (it->ok ? "ok" : "REFUSED") : "info", it->note);
  }
  printf("estimated steps: at most %ld\n", r->steps_estimate);
  /* S_r and theta_w are over this box (docs/observables.md) */
  const char *rule = msc_region_rule_name(r->saturation_rule);
  if (!r->saturation_known)
    printf("saturation region: %s (the box the packing's walls enclose when compaction ends; known once the "
           "packing is generated)\n",
           rule);
  else if (!r->plan.lattice)
    printf("saturation region: %s [%.4g, %.4g] x [%.4g, %.4g] x [%.4g, %.4g] m\n", rule, r->saturation_lo[0],
           r->saturation_hi[0], r->saturation_lo[1], r->saturation_hi[1], r->saturation_lo[2],
           r->saturation_hi[2]);
  else
    printf("saturation region: %s [%.4g, %.4g] x [%.4g, %.4g] x [%.4g, %.4g] m, cells [%.4g, %.4g) x [%.4g, "
           "%.4g) x [%.4g, %.4g)\n",
           rule, r->saturation_lo[0], r->saturation_hi[0], r->saturation_lo[1], r->saturation_hi[1],
           r->saturation_lo[2], r->saturation_hi[2], r->saturation_cells_lo[0], r->saturation_cells_hi[0],
           r->saturation_cells_lo[1], r->saturation_cells_hi[1], r->saturation_cells_lo[2],
           r->saturation_cells_hi[2]);
}

/* With "ranks" > 1: the domain decomposition, halo bytes per step and memory per rank (docs/scale-out.md). */
static int print_decomposition(const msc_scene *scene, const msc_run_report *r) {
  if (scene->ranks <= 1 || !r->plan.lattice) return 0;
  msc_decomp_request req;
  msc_decomp_request_from_plan(&r->lattice, &r->plan, scene->ranks, &req);
  /* mpi (issue 10): what meniscus-mpi runs, the CPU backend over ranks (z slabs, its storage) */
  msc_decomp_request_cpu_ranks(&r->plan, &req);
  msc_decomp d;
  msc_error err;
  msc_error_clear(&err);
  if (msc_decomp_make(&req, &d, &err)) {
    printf("decomposition over %d ranks: refused: %s\n", scene->ranks, err.message);
    return -1;
  }
  char text[8192];
  msc_decomp_describe(&d, text, sizeof text);
  printf("decomposition over %d ranks (mpirun -np %d meniscus-mpi; halo bytes received per step, the\n"
         "crossing populations and phi 2 layers deep next to solids; docs/scale-out.md section 2):\n%s",
         scene->ranks, scene->ranks, text);
  return 0;
}

static int cmd_validate(int argc, char **argv) {
  if (argc < 1) {
    fputs(usage_text, stderr);
    return 2;
  }
  msc_scene scene;
  if (load_spec(argv[0], &scene)) return 1;
  msc_run_report report;
  msc_error err;
  msc_error_clear(&err);
  int rc = msc_run_prepare(&scene, &report, &err);
  if (rc) {
    fprintf(stderr, "meniscus: %s%s%s\n", err.path, err.path[0] ? ": " : "", err.message);
    msc_scene_free(&scene);
    return 1;
  }
  printf("spec %s (\"%s\"): valid\n", argv[0], scene.name);
  print_report(&report);
  print_decomposition(&scene, &report);
  msc_scene_free(&scene);
  if (msc_stability_check(&report.stability, &err)) {
    printf("refused: %s\n", err.message);
    return 1;
  }
  printf("stable: the spec would run\n");
  return 0;
}

static int parse_device(const char *text, msc_device *dev) {
  if (strcmp(text, "cpu") == 0) {
    dev->kind = MSC_DEVICE_CPU;
  } else if (strcmp(text, "cuda") == 0) {
    dev->kind = MSC_DEVICE_CUDA;
  } else if (strncmp(text, "cuda:", 5) == 0 && text[5] >= '0' && text[5] <= '9') {
    dev->kind = MSC_DEVICE_CUDA;
    dev->index = atoi(text + 5);
  } else if (strcmp(text, "auto") == 0) {
    dev->kind = MSC_DEVICE_AUTO;
  } else {
    return -1;
  }
  return 0;
}

static int cmd_run(int argc, char **argv) {
  const char *spec_path = NULL, *out_path = NULL, *device = NULL;
  msc_run_options opt;
  memset(&opt, 0, sizeof opt);
  opt.device_index = -1;
  cli_state st = {.quiet = false, .tty = isatty(STDERR_FILENO) != 0};
  for (int i = 0; i < argc; i++) {
    const char *a = argv[i];
    const bool has_value = i + 1 < argc;
    if ((strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) && has_value) {
      out_path = argv[++i];
    } else if (strcmp(a, "--threads") == 0 && has_value) {
      opt.threads = atoi(argv[++i]);
    } else if (strcmp(a, "--device") == 0 && has_value) {
      device = argv[++i];
    } else if (strcmp(a, "--checkpoint") == 0 && has_value) {
      opt.checkpoint_path = argv[++i];
    } else if (strcmp(a, "--checkpoint-every") == 0 && has_value) {
      opt.checkpoint_every_s = atof(argv[++i]);
    } else if (strcmp(a, "--resume") == 0) {
      opt.resume = true;
    } else if (strcmp(a, "--quiet") == 0) {
      st.quiet = true;
    } else if (a[0] == '-') {
      fprintf(stderr, "meniscus run: unknown option %s\n\n%s", a, usage_text);
      return 2;
    } else if (!spec_path) {
      spec_path = a;
    } else {
      fprintf(stderr, "meniscus run: unexpected argument %s\n", a);
      return 2;
    }
  }
  if (!spec_path || !out_path) {
    fprintf(stderr, "meniscus run: needs SPEC.json and -o RESULT.h5\n\n%s", usage_text);
    return 2;
  }
  if (opt.resume && !opt.checkpoint_path) {
    fprintf(stderr, "meniscus run: --resume needs --checkpoint PATH\n");
    return 2;
  }
  if (opt.checkpoint_path && opt.checkpoint_every_s <= 0) opt.checkpoint_every_s = 300.0;
  msc_scene scene;
  if (load_spec(spec_path, &scene)) return 1;
  if (device && parse_device(device, &scene.device)) {
    fprintf(stderr, "meniscus run: --device must be cpu, cuda, cuda:N or auto (got %s)\n", device);
    msc_scene_free(&scene);
    return 2;
  }
  st.checkpointing = opt.checkpoint_path != NULL;
  opt.result_path = out_path;
  opt.cb.user = &st;
  opt.cb.on_progress = cli_progress;
  opt.cb.on_log = cli_log;
  opt.cb.control = cli_control;
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);

  msc_run_status status = MSC_RUN_FAILED;
  msc_error err;
  msc_error_clear(&err);
  int rc = msc_run_execute(&scene, &opt, &status, &err);
  msc_scene_free(&scene);
  if (st.tty && !st.quiet) fputc('\n', stderr);
  if (rc != 0 || status != MSC_RUN_SUCCEEDED) {
    fprintf(stderr, "meniscus: run %s: %s%s%s\n", msc_run_status_name(status), err.path,
            err.path[0] ? ": " : "", err.message[0] ? err.message : "(no message)");
    if (status == MSC_RUN_SUSPENDED)
      fprintf(stderr, "meniscus: resume with --checkpoint %s --resume\n", opt.checkpoint_path);
    fprintf(stderr, "meniscus: what was recorded so far is in %s\n", out_path);
    return 1;
  }
  if (!st.quiet) fprintf(stderr, "meniscus: run succeeded; results in %s\n", out_path);
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
      strcmp(argv[1], "help") == 0) {
    fputs(usage_text, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  static const char *client_commands[] = {"submit", "jobs", "status", "watch", "result", "cancel"};
  bool known = strcmp(argv[1], "run") == 0 || strcmp(argv[1], "validate") == 0;
  for (size_t i = 0; i < sizeof client_commands / sizeof *client_commands; i++)
    known = known || strcmp(argv[1], client_commands[i]) == 0;
  /* `meniscus COMMAND --help` (a known command): the usage on stdout, exit 0, nothing run or sent */
  for (int i = 2; known && i < argc; i++)
    if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
      fputs(usage_text, stdout);
      return 0;
    }
  if (strcmp(argv[1], "run") == 0) return cmd_run(argc - 2, argv + 2);
  if (strcmp(argv[1], "validate") == 0) return cmd_validate(argc - 2, argv + 2);
  if (strcmp(argv[1], "version") == 0 || strcmp(argv[1], "--version") == 0) {
    printf("meniscus %s (commit %s)\n", MSC_VERSION, MSC_GIT_COMMIT);
    return 0;
  }
  for (size_t i = 0; i < sizeof client_commands / sizeof *client_commands; i++)
    if (strcmp(argv[1], client_commands[i]) == 0) return cli_http_command(argv[1], argc - 2, argv + 2);
  fprintf(stderr, "meniscus: unknown command '%s'\n\n%s", argv[1], usage_text);
  return 2;
}
