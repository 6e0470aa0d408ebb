#include "config.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "util.h"

#ifndef MSC_SOURCE_DIR
#define MSC_SOURCE_DIR "."
#endif

typedef enum { OPT_STR, OPT_INT, OPT_LONG, OPT_DOUBLE, OPT_BOOL } opt_type;

typedef struct opt {
  const char *name; /* flag name without "--"; config key with '-' or '_'; env MENISCUSD_<NAME> */
  opt_type type;
  size_t offset;
  size_t size; /* for strings */
  double min, max;
  const char *arg;
  const char *help;
} opt;

#define S(field) OPT_STR, offsetof(msd_config, field), sizeof(((msd_config *)0)->field), 0, 0
#define I(field, lo, hi) OPT_INT, offsetof(msd_config, field), 0, lo, hi
#define L(field, lo, hi) OPT_LONG, offsetof(msd_config, field), 0, lo, hi
#define D(field, lo, hi) OPT_DOUBLE, offsetof(msd_config, field), 0, lo, hi
#define B(field) OPT_BOOL, offsetof(msd_config, field), 0, 0, 1

static const opt OPTIONS[] = {
    {"listen", S(listen), "HOST:PORT", "address to bind (default 127.0.0.1:8470; port 0 picks a free one)"},
    {"data-dir", S(data_dir), "DIR", "job folders live in DIR/jobs (default ./data)"},
    {"cpu-workers", I(cpu_workers, 0, 256), "N", "CPU worker threads, each runs one job (default 1)"},
    {"gpus", S(gpus), "LIST", "GPU workers: auto (every CUDA device), none, or indices 0,1 (default auto)"},
    {"tokens", S(tokens), "FILE",
     "token file, lines 'USER SHA256_HEX_OF_TOKEN [admin]'; without it the "
     "daemon serves loopback only, unauthenticated"},
    {"config", S(config), "FILE", "configuration file of 'key = value' lines (keys are these option names)"},
    {"tls-cert", S(tls_cert), "FILE", "PEM certificate: serve HTTPS (with --tls-key)"},
    {"tls-key", S(tls_key), "FILE", "PEM private key for --tls-cert"},
    {"http-threads", I(http_threads, 1, 256), "N", "libmicrohttpd thread pool size (default 4)"},
    {"max-connections", I(max_connections, 1, 100000), "N", "concurrent connections in all (default 256)"},
    {"per-ip-connections", I(per_ip_connections, 0, 100000), "N",
     "concurrent connections per client address, 0 = no limit (default 32)"},
    {"connection-timeout", I(connection_timeout_s, 1, 86400), "S",
     "idle seconds before a connection is closed (default 60)"},
    {"max-body", L(max_body_bytes, 1024, 1L << 34), "BYTES",
     "largest request body; larger is 413 (default 4 MiB)"},
    {"max-json-depth", I(max_json_depth, 2, 1000), "N", "deepest JSON nesting accepted (default 32)"},
    {"examples-dir", S(examples_dir), "DIR",
     "preset specs served by /v1/scenes (default the source api/examples)"},
    {"schema", S(schema_path), "FILE", "the job spec JSON schema served by /v1/schema"},
    {"web-dir", S(web_dir), "DIR",
     "dashboard files served at / and /static/ (default the source clients/web)"},
    {"checkpoint-every", D(checkpoint_every_s, 0, 1e9), "S",
     "wall-clock seconds between checkpoints of a running job, 0 = only at shutdown (default 60)"},
    {"shutdown-timeout", D(shutdown_timeout_s, 0.1, 3600), "S",
     "SIGTERM: how long running jobs get to checkpoint before the daemon exits (default 20)"},
    {"heartbeat", D(heartbeat_s, 0.1, 3600), "S", "seconds between stream heartbeats (default 15)"},
    {"stream-tick-ms", I(stream_tick_ms, 10, 5000), "MS",
     "how often idle (suspended) streams are checked for heartbeats and long-poll deadlines (default 250)"},
    {"max-wait", D(max_wait_s, 0, 3600), "S", "cap on series ?wait= long-polls (default 60)"},
    {"quota-jobs", I(quota_jobs, 0, 1000000), "N",
     "queued + running jobs per user, 0 = unlimited (default 20)"},
    {"quota-cells", L(quota_cells, 0, LONG_MAX), "N", "lattice cells per job, 0 = unlimited (default 0)"},
    {"quota-gpu-hours", D(quota_gpu_hours, 0, 1e9), "H", "GPU hours per user, 0 = unlimited (default 0)"},
    {"omp-threads", I(omp_threads, 0, 1024), "N", "OpenMP threads per CPU job, 0 = engine default"},
    {"memory-reserve-mb", L(memory_reserve_mb, 0, 1L << 30), "MB",
     "host memory kept free when admitting CPU jobs (default 512)"},
    {"port-file", S(port_file), "FILE", "write the bound port number here once listening"},
    {"allow-remote-unauthenticated", B(allow_remote_unauthenticated), "BOOL",
     "permit a non-loopback --listen without --tokens (default false; dangerous)"},
    {"slurm-partition", S(slurm_partition), "NAME",
     "submit jobs with \"ranks\" > 1 to this Slurm partition with sbatch (default empty: mpirun here)"},
    {"slurm-args", S(slurm_args), "ARGS",
     "extra sbatch flags, split on spaces (e.g. '--time=120 --account=x')"},
    {"slurm-bin", S(slurm_bin), "DIR", "folder of sbatch, squeue, sacct and scancel (default: from PATH)"},
    {"slurm-poll", D(slurm_poll_s, 0.1, 3600), "S",
     "seconds between squeue polls of a Slurm job (default 2)"},
};
#define N_OPTIONS (sizeof OPTIONS / sizeof OPTIONS[0])

void msd_config_defaults(msd_config *c) {
  memset(c, 0, sizeof *c);
  msd_strlcpy(c->listen, "127.0.0.1:8470", sizeof c->listen);
  msd_strlcpy(c->data_dir, "data", sizeof c->data_dir);
  c->cpu_workers = 1;
  msd_strlcpy(c->gpus, "auto", sizeof c->gpus);
  c->http_threads = 4;
  c->max_connections = 256;
  c->per_ip_connections = 32;
  c->connection_timeout_s = 60;
  c->max_body_bytes = 4L << 20;
  c->max_json_depth = 32;
  msd_fmt(c->examples_dir, sizeof c->examples_dir, "%s/api/examples", MSC_SOURCE_DIR);
  msd_fmt(c->schema_path, sizeof c->schema_path, "%s/api/schema/job-spec.schema.json", MSC_SOURCE_DIR);
  msd_fmt(c->web_dir, sizeof c->web_dir, "%s/clients/web", MSC_SOURCE_DIR);
  c->checkpoint_every_s = 60;
  c->shutdown_timeout_s = 20;
  c->heartbeat_s = 15;
  c->stream_tick_ms = 250;
  c->max_wait_s = 60;
  c->quota_jobs = 20;
  c->memory_reserve_mb = 512;
  c->slurm_poll_s = 2;
}

static const opt *find_opt(const char *name, size_t len) {
  for (size_t i = 0; i < N_OPTIONS; i++) {
    const char *o = OPTIONS[i].name;
    if (strlen(o) != len) continue;
    bool eq = true;
    for (size_t k = 0; k < len && eq; k++) {
      char a = o[k], b = (char)tolower((unsigned char)name[k]);
      if (b == '_') b = '-';
      eq = a == b;
    }
    if (eq) return &OPTIONS[i];
  }
  return NULL;
}

static int set_opt(msd_config *c, const opt *o, const char *value, const char *where) {
  char *base = (char *)c + o->offset;
  switch (o->type) {
  case OPT_STR:
    if (strlen(value) >= o->size) {
      fprintf(stderr, "meniscusd: %s: value of %s is too long\n", where, o->name);
      return -1;
    }
    msd_strlcpy(base, value, o->size);
    return 0;
  case OPT_BOOL:
    if (!strcmp(value, "true") || !strcmp(value, "1") || !strcmp(value, "yes") || !strcmp(value, "on"))
      *(bool *)base = true;
    else if (!strcmp(value, "false") || !strcmp(value, "0") || !strcmp(value, "no") || !strcmp(value, "off"))
      *(bool *)base = false;
    else {
      fprintf(stderr, "meniscusd: %s: %s expects true or false, got '%s'\n", where, o->name, value);
      return -1;
    }
    return 0;
  case OPT_INT:
  case OPT_LONG: {
    long v;
    if (!msd_parse_long(value, &v) || v < o->min || v > o->max) {
      fprintf(stderr, "meniscusd: %s: %s expects an integer in [%.0f, %.0f], got '%s'\n", where, o->name,
              o->min, o->max, value);
      return -1;
    }
    if (o->type == OPT_INT)
      *(int *)base = (int)v;
    else
      *(long *)base = v;
    return 0;
  }
  case OPT_DOUBLE: {
    double v;
    if (!msd_parse_double(value, &v) || v < o->min || v > o->max) {
      fprintf(stderr, "meniscusd: %s: %s expects a number in [%g, %g], got '%s'\n", where, o->name, o->min,
              o->max, value);
      return -1;
    }
    *(double *)base = v;
    return 0;
  }
  }
  return -1;
}

static char *trim(char *s) {
  while (isspace((unsigned char)*s)) s++;
  char *e = s + strlen(s);
  while (e > s && isspace((unsigned char)e[-1])) *--e = '\0';
  return s;
}

static int load_file(msd_config *c, const char *path) {
  FILE *f = fopen(path, "r");
  if (!f) {
    fprintf(stderr, "meniscusd: cannot read config file %s: %s\n", path, strerror(errno));
    return -1;
  }
  char line[4096];
  int lineno = 0, rc = 0;
  while (fgets(line, sizeof line, f)) {
    lineno++;
    char *s = trim(line);
    if (!*s || *s == '#') continue;
    char *eq = strchr(s, '=');
    char where[MSD_PATH + 32];
    snprintf(where, sizeof where, "%s:%d", path, lineno);
    if (!eq) {
      fprintf(stderr, "meniscusd: %s: expected 'key = value'\n", where);
      rc = -1;
      continue;
    }
    *eq = '\0';
    char *key = trim(s), *value = trim(eq + 1);
    size_t vl = strlen(value);
    if (vl >= 2 && value[0] == '"' && value[vl - 1] == '"') {
      value[vl - 1] = '\0';
      value++;
    }
    const opt *o = find_opt(key, strlen(key));
    if (!o || !strcmp(o->name, "config")) {
      fprintf(stderr, "meniscusd: %s: unknown key '%s'\n", where, key);
      rc = -1;
      continue;
    }
    if (set_opt(c, o, value, where) != 0) rc = -1;
  }
  fclose(f);
  return rc;
}

void msd_config_help(FILE *out) {
  fprintf(
      out,
      "usage: meniscusd [OPTIONS]\n\n"
      "The meniscus simulation daemon: an HTTP API (docs/api.md) that queues job specs, runs them on CPU\n"
      "and GPU workers and streams their series. Settings come from, lowest to highest precedence:\n"
      "built-in defaults, the --config file (key = value), the environment (MENISCUSD_<NAME>, e.g.\n"
      "MENISCUSD_DATA_DIR), and the flags below.\n\nOptions:\n");
  for (size_t i = 0; i < N_OPTIONS; i++) {
    char left[64];
    snprintf(left, sizeof left, "--%s %s", OPTIONS[i].name, OPTIONS[i].arg);
    fprintf(out, "  %-34s %s\n", left, OPTIONS[i].help);
  }
  fprintf(out, "  %-34s %s\n", "--print-routes", "print the HTTP route table (METHOD PATH) and exit");
  fprintf(out, "  %-34s %s\n", "--print-config", "print the effective configuration (key = value) and exit");
  fprintf(out, "  %-34s %s\n", "--help", "this text");
  fprintf(out,
          "\nSignals: SIGTERM/SIGINT checkpoint running jobs and exit; SIGHUP reloads the token file.\n");
}

/* When a default path of the source tree does not exist (an installed binary), look next to the binary:
 * <bindir>/../share/meniscus/{examples,job-spec.schema.json,web}. Explicit settings are left alone. */
static void path_fallback(char *value, size_t n, const char *dflt, const char *share_name) {
  if (strcmp(value, dflt) != 0 || access(value, F_OK) == 0) return;
  char exe[MSD_PATH];
  ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (len <= 0) return;
  exe[len] = '\0';
  char *slash = strrchr(exe, '/');
  if (!slash) return;
  *slash = '\0';
  char cand[MSD_PATH + 64];
  snprintf(cand, sizeof cand, "%s/../share/meniscus/%s", exe, share_name);
  if (access(cand, F_OK) == 0 && strlen(cand) < n) msd_strlcpy(value, cand, n);
}

static void apply_fallbacks(msd_config *c) {
  msd_config d;
  msd_config_defaults(&d);
  path_fallback(c->examples_dir, sizeof c->examples_dir, d.examples_dir, "examples");
  path_fallback(c->schema_path, sizeof c->schema_path, d.schema_path, "job-spec.schema.json");
  path_fallback(c->web_dir, sizeof c->web_dir, d.web_dir, "web");
}

void msd_config_print(const msd_config *c, FILE *out) {
  for (size_t i = 0; i < N_OPTIONS; i++) {
    const opt *o = &OPTIONS[i];
    const char *base = (const char *)c + o->offset;
    fprintf(out, "%s = ", o->name);
    switch (o->type) {
    case OPT_STR:
      fprintf(out, "%s\n", base);
      break;
    case OPT_INT:
      fprintf(out, "%d\n", *(const int *)base);
      break;
    case OPT_LONG:
      fprintf(out, "%ld\n", *(const long *)base);
      break;
    case OPT_DOUBLE:
      fprintf(out, "%g\n", *(const double *)base);
      break;
    case OPT_BOOL:
      fprintf(out, "%s\n", *(const bool *)base ? "true" : "false");
      break;
    }
  }
}

int msd_config_load(msd_config *c, int argc, char **argv, bool *print_routes) {
  *print_routes = false;
  bool print_config = false;
  /* the config file first: from the flags, else the environment */
  const char *cfgfile = getenv("MENISCUSD_CONFIG");
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
      msd_config_help(stdout);
      return 1;
    }
    if (!strcmp(argv[i], "--config") && i + 1 < argc) cfgfile = argv[i + 1];
    if (!strncmp(argv[i], "--config=", 9)) cfgfile = argv[i] + 9;
  }
  if (cfgfile && *cfgfile) {
    msd_strlcpy(c->config, cfgfile, sizeof c->config);
    if (load_file(c, cfgfile) != 0) return -1;
  }
  for (size_t i = 0; i < N_OPTIONS; i++) {
    char env[96] = "MENISCUSD_";
    size_t k = strlen(env);
    for (const char *p = OPTIONS[i].name; *p && k + 1 < sizeof env; p++)
      env[k++] = *p == '-' ? '_' : (char)toupper((unsigned char)*p);
    env[k] = '\0';
    const char *v = getenv(env);
    if (!v || !strcmp(OPTIONS[i].name, "config")) continue;
    if (set_opt(c, &OPTIONS[i], v, env) != 0) return -1;
  }
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    if (!strcmp(a, "--print-routes")) {
      *print_routes = true;
      continue;
    }
    if (!strcmp(a, "--print-config")) {
      print_config = true;
      continue;
    }
    if (strncmp(a, "--", 2) != 0) {
      fprintf(stderr, "meniscusd: unexpected argument '%s' (see --help)\n", a);
      return -1;
    }
    const char *name = a + 2, *eq = strchr(name, '='), *value;
    size_t nl = eq ? (size_t)(eq - name) : strlen(name);
    const opt *o = find_opt(name, nl);
    if (!o) {
      fprintf(stderr, "meniscusd: unknown option '%s' (see --help)\n", a);
      return -1;
    }
    if (eq)
      value = eq + 1;
    else if (o->type == OPT_BOOL && (i + 1 >= argc || strncmp(argv[i + 1], "--", 2) == 0))
      value = "true";
    else if (i + 1 < argc)
      value = argv[++i];
    else {
      fprintf(stderr, "meniscusd: %s needs a value\n", a);
      return -1;
    }
    if (set_opt(c, o, value, "command line") != 0) return -1;
  }
  if ((c->tls_cert[0] != '\0') != (c->tls_key[0] != '\0')) {
    fprintf(stderr, "meniscusd: --tls-cert and --tls-key go together\n");
    return -1;
  }
  apply_fallbacks(c);
  if (print_config) {
    msd_config_print(c, stdout);
    return 1;
  }
  return 0;
}
