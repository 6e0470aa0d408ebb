/* Checkpoints of a run: the backend's lattice state, the DEM state and the protocol cursor, written
 * atomically by engine/io. A restore rebuilds the run from the spec, then overwrites its state with the
 * checkpoint's, so the continuation is bit-identical on the CPU backend. */
#include <stdlib.h>
#include <string.h>

#include "protocol/run_ctx.h"

/* run-state blob: cursor | prev_force_si[3n] | wall_removed[n_walls] */
static size_t run_state_size(const msc_run_ctx *c) {
  return sizeof c->cur + sizeof(double) * 3 * (size_t)c->n_grains + sizeof(bool) * (size_t)c->scene.n_walls;
}

int msc_run_checkpoint(msc_run_ctx *c, msc_error *err) {
  if (!c->opt->checkpoint_path) return 0;
  msc_checkpoint ck;
  memset(&ck, 0, sizeof ck);
  void *lattice = NULL, *dem = NULL;
  size_t lattice_size = 0, dem_size = 0;
  if (c->backend && c->ops->save_state(c->backend, &lattice, &lattice_size, err)) return -1;
  if (c->dem && msc_dem_save_state(c->dem, &dem, &dem_size, err)) {
    free(lattice);
    return -1;
  }
  const size_t run_size = run_state_size(c);
  unsigned char *run = malloc(run_size);
  if (!run) {
    free(lattice);
    free(dem);
    return msc_error_set(err, "", "out of memory for the checkpoint");
  }
  size_t off = 0;
  memcpy(run + off, &c->cur, sizeof c->cur);
  off += sizeof c->cur;
  if (c->n_grains > 0) memcpy(run + off, c->prev_force_si, sizeof(double) * 3 * (size_t)c->n_grains);
  off += sizeof(double) * 3 * (size_t)c->n_grains;
  if (c->scene.n_walls > 0) memcpy(run + off, c->wall_removed, sizeof(bool) * (size_t)c->scene.n_walls);
  ck.lattice_state = lattice;
  ck.lattice_size = lattice_size;
  ck.dem_state = dem;
  ck.dem_size = dem_size;
  ck.run_state = run;
  ck.run_size = run_size;
  ck.step = c->cur.step;
  ck.records = c->cur.seq;
  ck.stages = c->cur.stages_written;
  ck.snapshots = c->cur.snapshots_written;
  /* the records the checkpoint counts must be on disk before it claims them */
  int rc = msc_h5_flush(c->h5, err);
  if (rc == 0) rc = msc_checkpoint_write(c->opt->checkpoint_path, &ck, err);
  free(lattice);
  free(dem);
  free(run);
  if (rc == 0) msc_run_log(c, "checkpoint at step %ld (%ld records)", c->cur.step, c->cur.seq);
  return rc;
}

int msc_run_checkpoint_usable(const char *path, msc_error *why) {
  msc_checkpoint ck;
  memset(&ck, 0, sizeof ck);
  if (msc_checkpoint_read(path, &ck, why)) return 0;
  uint32_t magic = 0;
  if (ck.run_size >= sizeof magic) memcpy(&magic, ck.run_state, sizeof magic);
  int ok = 1;
  if (magic != MSC_CURSOR_MAGIC) {
    msc_error_set(
        why, "",
        "checkpoint %s was written by another version of meniscus (layout %08x, this one reads %08x)", path,
        (unsigned)magic, (unsigned)MSC_CURSOR_MAGIC);
    ok = 0;
  }
  msc_checkpoint_release(&ck);
  return ok;
}

int msc_run_restore(msc_run_ctx *c, msc_error *err) {
  msc_checkpoint ck;
  memset(&ck, 0, sizeof ck);
  if (msc_checkpoint_read(c->opt->checkpoint_path, &ck, err)) return -1;
  int rc = 0;
  /* the layout first: a checkpoint of an older version has another cursor, whatever its size says */
  uint32_t magic = 0;
  if (ck.run_size >= sizeof magic) memcpy(&magic, ck.run_state, sizeof magic);
  if (magic != MSC_CURSOR_MAGIC) {
    rc =
        msc_error_set(err, "",
                      "checkpoint %s was written by another version of meniscus (layout %08x, this one reads "
                      "%08x): run the spec again from the start, without resume",
                      c->opt->checkpoint_path, (unsigned)magic, (unsigned)MSC_CURSOR_MAGIC);
    goto done;
  }
  if (ck.run_size != run_state_size(c)) {
    rc = msc_error_set(err, "",
                       "checkpoint %s does not belong to this spec (run state of %zu bytes, expected %zu)",
                       c->opt->checkpoint_path, ck.run_size, run_state_size(c));
    goto done;
  }
  msc_cursor cur;
  memcpy(&cur, ck.run_state, sizeof cur);
  if (cur.magic != MSC_CURSOR_MAGIC) {
    rc = msc_error_set(err, "", "checkpoint %s has an unknown layout", c->opt->checkpoint_path);
    goto done;
  }
  const unsigned char *run = ck.run_state;
  c->cur = cur;
  size_t off = sizeof cur;
  if (c->n_grains > 0) memcpy(c->prev_force_si, run + off, sizeof(double) * 3 * (size_t)c->n_grains);
  off += sizeof(double) * 3 * (size_t)c->n_grains;
  if (c->scene.n_walls > 0) memcpy(c->wall_removed, run + off, sizeof(bool) * (size_t)c->scene.n_walls);
  if (c->dem) {
    if ((rc = msc_dem_load_state(c->dem, ck.dem_state, ck.dem_size, err))) goto done;
    memcpy(c->position_si, msc_dem_positions(c->dem), sizeof(double) * 3 * (size_t)c->n_grains);
    memcpy(c->velocity_si, msc_dem_velocities(c->dem), sizeof(double) * 3 * (size_t)c->n_grains);
  }
  if (c->backend) {
    /* the lattice blob holds distributions and phi, not the solid map: put the solids where the checkpoint
     * had them first (grains may have moved, walls may be gone), then overwrite the fields */
    if ((rc = msc_run_build_solids(c, err))) goto done;
    if ((c->plan.solids || c->plan.wetting) && (rc = c->ops->set_solids(c->backend, &c->solids, err)))
      goto done;
    if ((rc = c->ops->load_state(c->backend, ck.lattice_state, ck.lattice_size, err))) goto done;
    if ((rc = msc_run_refresh_solid(c, err))) goto done;
  }
  msc_run_log(c, "restored from %s at step %ld (%ld records)", c->opt->checkpoint_path, c->cur.step,
              c->cur.seq);
done:
  msc_checkpoint_release(&ck);
  return rc;
}
