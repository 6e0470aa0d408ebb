/* Daemon configuration: defaults < config file (key = value) < environment (MENISCUSD_*) < flags. */
#ifndef MSD_CONFIG_H
#define MSD_CONFIG_H

#include <stdbool.h>
#include <stdio.h>

#define MSD_PATH 1024

typedef struct msd_config {
  char listen[256];
  char data_dir[MSD_PATH];
  int cpu_workers;
  char gpus[256]; /* "auto", "none" or a list "0,1" */
  char tokens[MSD_PATH];
  char config[MSD_PATH];
  char tls_cert[MSD_PATH], tls_key[MSD_PATH];
  int http_threads;
  int max_connections;
  int per_ip_connections;
  int connection_timeout_s;
  long max_body_bytes;
  int max_json_depth;
  char examples_dir[MSD_PATH];
  char schema_path[MSD_PATH];
  char web_dir[MSD_PATH];
  double checkpoint_every_s;
  double shutdown_timeout_s;
  double heartbeat_s;
  int stream_tick_ms;
  double max_wait_s;
  int quota_jobs;         /* queued + running per user, 0 = unlimited */
  long quota_cells;       /* lattice cells per job, 0 = unlimited */
  double quota_gpu_hours; /* per user, 0 = unlimited */
  int omp_threads;        /* OpenMP threads of a CPU job, 0 = engine default */
  long memory_reserve_mb; /* host memory kept free when admitting CPU jobs */
  char port_file[MSD_PATH];
  bool allow_remote_unauthenticated;
  /* Slurm (server/slurm_job.c): jobs with "ranks" > 1 go to this partition; "" = mpirun here */
  char slurm_partition[128];
  char slurm_args[1024];    /* extra sbatch flags, split on spaces */
  char slurm_bin[MSD_PATH]; /* folder of sbatch, squeue, sacct, scancel; "" = PATH */
  double slurm_poll_s;      /* seconds between squeue polls of a job */
} msd_config;

void msd_config_defaults(msd_config *c);
/* Applies file, environment, then argv. Returns 0 to run, 1 when the command was handled (--help), -1 on
 * error (message printed). Sets *print_routes for --print-routes. */
int msd_config_load(msd_config *c, int argc, char **argv, bool *print_routes);
void msd_config_help(FILE *out);
void msd_config_print(const msd_config *c, FILE *out);

#endif
