/* The manifest of a checkpoint set over ranks (checkpoint_set.h). No MPI here: run_mpi.c calls it on the
 * rank that reads or writes. */
#include "checkpoint_set.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "meniscus/h5io.h"

static const unsigned char hdf5_signature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};

/* The next line of text[*pos..len) into line (cut to n - 1 bytes); false at the end. */
static bool next_line(const char *text, size_t len, size_t *pos, char *line, size_t n) {
  if (*pos >= len) return false;
  size_t k = 0;
  while (*pos < len && text[*pos] != '\n') {
    if (k + 1 < n) line[k++] = text[*pos];
    (*pos)++;
  }
  if (*pos < len) (*pos)++; /* the newline */
  line[k] = '\0';
  return true;
}

void msc_ckset_parse(const char *text, size_t len, bool exists, msc_ckset *set, char *why, size_t why_len) {
  memset(set, 0, sizeof *set);
  set->generation = -1;
  set->step = -1;
  if (why_len) why[0] = '\0';
  if (!exists) {
    set->kind = MSC_CKSET_NONE;
    return;
  }
  if (len >= sizeof hdf5_signature && memcmp(text, hdf5_signature, sizeof hdf5_signature) == 0) {
    set->kind = MSC_CKSET_LEGACY;
    return;
  }
  set->kind = MSC_CKSET_INVALID;
  size_t pos = 0;
  char line[4200];
  int version = 0;
  if (!next_line(text, len, &pos, line, sizeof line) || sscanf(line, MSC_CKSET_MAGIC " %d", &version) != 1) {
    snprintf(why, why_len, "neither a checkpoint set manifest nor a checkpoint");
    return;
  }
  if (version != MSC_CKSET_VERSION) {
    snprintf(why, why_len, "a checkpoint set manifest of version %d (this meniscus reads %d)", version,
             MSC_CKSET_VERSION);
    return;
  }
  int ranks = 0, named = 0;
  long gen = -1, step = -1;
  while (next_line(text, len, &pos, line, sizeof line)) {
    int r;
    if (sscanf(line, "ranks %d", &ranks) == 1 || sscanf(line, "generation %ld", &gen) == 1 ||
        sscanf(line, "step %ld", &step) == 1)
      continue;
    if (sscanf(line, "rank %d", &r) == 1) named++;
  }
  if (ranks < 1 || gen < 0 || named != ranks) {
    snprintf(why, why_len, "a damaged checkpoint set manifest (ranks %d, generation %ld, %d rank lines)",
             ranks, gen, named);
    return;
  }
  set->kind = MSC_CKSET_MANIFEST;
  set->ranks = ranks;
  set->generation = gen;
  set->step = step;
}

/* PATH's folder with a trailing slash ("" for a bare name) */
static void folder_of(const char *path, char *out, size_t n) {
  const char *slash = strrchr(path, '/');
  size_t k = slash ? (size_t)(slash - path) + 1 : 0;
  if (k >= n) k = n - 1;
  memcpy(out, path, k);
  out[k] = '\0';
}

bool msc_ckset_member(const char *path, const char *text, size_t len, const msc_ckset *set, int rank,
                      char *out, size_t n) {
  if (set->kind == MSC_CKSET_LEGACY) {
    if (rank == 0)
      snprintf(out, n, "%s", path);
    else
      snprintf(out, n, "%s.rank%d", path, rank);
    return true;
  }
  if (set->kind != MSC_CKSET_MANIFEST) return false;
  size_t pos = 0;
  char line[4200], name[4096], dir[4096];
  while (next_line(text, len, &pos, line, sizeof line)) {
    int r;
    if (sscanf(line, "rank %d %4095s", &r, name) == 2 && r == rank) {
      folder_of(path, dir, sizeof dir);
      snprintf(out, n, "%s%s", dir, name);
      return true;
    }
  }
  return false;
}

void msc_ckset_generation_file(const char *path, long gen, int rank, char *out, size_t n) {
  if (rank == 0)
    snprintf(out, n, "%s.g%ld", path, gen);
  else
    snprintf(out, n, "%s.g%ld.rank%d", path, gen, rank);
}

int msc_ckset_write(const char *path, int ranks, long gen, long step, msc_error *err) {
  char tmp[4200], file[4200], dir[4096];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  FILE *f = fopen(tmp, "w");
  if (!f) return msc_error_set(err, "", "checkpoint set %s: cannot write %s: %s", path, tmp, strerror(errno));
  fprintf(f, "%s %d\nranks %d\ngeneration %ld\nstep %ld\n", MSC_CKSET_MAGIC, MSC_CKSET_VERSION, ranks, gen,
          step);
  for (int k = 0; k < ranks; k++) {
    msc_ckset_generation_file(path, gen, k, file, sizeof file);
    const char *slash = strrchr(file, '/');
    fprintf(f, "rank %d %s\n", k, slash ? slash + 1 : file);
  }
  const bool wrote = fflush(f) == 0 && !ferror(f);
  const bool synced = wrote && fsync(fileno(f)) == 0;
  if (fclose(f) != 0 || !synced) {
    unlink(tmp);
    return msc_error_set(err, "", "checkpoint set %s: writing %s failed", path, tmp);
  }
  if (rename(tmp, path) != 0) {
    const int e = errno;
    unlink(tmp);
    return msc_error_set(err, "", "checkpoint set %s: renaming %s failed: %s", path, tmp, strerror(e));
  }
  folder_of(path, dir, sizeof dir);
  msc_fsync_path(dir[0] ? dir : ".", O_RDONLY | O_DIRECTORY); /* best effort: the rename is already visible */
  return 0;
}
