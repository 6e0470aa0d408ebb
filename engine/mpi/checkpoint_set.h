/* The manifest of a checkpoint set over ranks (docs/scale-out.md section 7). With `--checkpoint PATH` on N >
 * 1 ranks, PATH is a small text file naming the set that a resume reads:
 *
 *   meniscus-checkpoint-set 1
 *   ranks N
 *   generation G
 *   step S
 *   rank 0 NAME0
 *   rank k NAMEk          (one line per rank; names in PATH's folder)
 *
 * Generation G's files are PATH.g<G> (rank 0) and PATH.g<G>.rank<k>. A new set is written as generation G+1
 * next to G; once every rank's file of it is complete, rank 0 replaces PATH (a .tmp, fsync'd, renamed), and
 * only then does each rank remove its file of G. A stop or a crash at any point leaves PATH naming a complete
 * set. The daemon reads the same text (server/mpi_job.c) to decide whether a job can resume. Private to
 * engine/mpi (run_mpi.c). */
#ifndef MSC_MPI_CHECKPOINT_SET_H
#define MSC_MPI_CHECKPOINT_SET_H

#include <stdbool.h>
#include <stddef.h>

#include "meniscus/error.h"

#define MSC_CKSET_MAGIC "meniscus-checkpoint-set"
#define MSC_CKSET_VERSION 1
#define MSC_CKSET_MAX_BYTES (1 << 20) /* a manifest of ~50000 ranks; anything larger is not one */

typedef enum {
  MSC_CKSET_NONE,     /* no file at PATH */
  MSC_CKSET_MANIFEST, /* a manifest: ranks, generation, step, names */
  MSC_CKSET_LEGACY,   /* an HDF5 checkpoint at PATH: the set of an earlier meniscus, PATH and PATH.rank<k> */
  MSC_CKSET_INVALID   /* something else (why says what) */
} msc_ckset_kind;

typedef struct msc_ckset {
  msc_ckset_kind kind;
  int ranks;       /* MANIFEST: the rank count that wrote the set */
  long generation; /* MANIFEST: G; -1 otherwise */
  long step;       /* MANIFEST: the step of the set (for messages) */
} msc_ckset;

/* Classifies the bytes of PATH (text of len bytes; exists false: no file). Fills set; for INVALID, why. */
void msc_ckset_parse(const char *text, size_t len, bool exists, msc_ckset *set, char *why, size_t why_len);

/* The file of rank for the set in set at PATH: a MANIFEST's line for rank, joined to PATH's folder; a
 * LEGACY set's PATH or PATH.rank<k>. Returns false when the manifest has no line for rank. */
bool msc_ckset_member(const char *path, const char *text, size_t len, const msc_ckset *set, int rank,
                      char *out, size_t n);

/* The file rank writes for generation gen: PATH.g<gen> or PATH.g<gen>.rank<k>. */
void msc_ckset_generation_file(const char *path, long gen, int rank, char *out, size_t n);

/* Writes the manifest of generation gen over ranks (names by msc_ckset_generation_file) atomically. */
int msc_ckset_write(const char *path, int ranks, long gen, long step, msc_error *err);

#endif
