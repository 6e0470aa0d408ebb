/* The cells the condensation operator may change (volume_mask.h, docs/model.md section 8). */
#include "lbm/volume_mask.h"

#include <string.h>

#include "lbm/cpu_state.h"

static bool fluid_at(const msc_lbm *b, int x, int y, int z) {
  return !b->kind || b->kind[msc_lbm_idx(b, x, y, z)] != MSC_CELL_SOLID;
}

/* the neighbour coordinate along an axis of n cells, wrapped when periodic; -1 outside a wall axis */
static int step_axis(int i, int d, int n, bool periodic) {
  const int j = i + d;
  if (j >= 0 && j < n) return j;
  return periodic ? (j + n) % n : -1;
}

void msc_lbm_interface_flags(const msc_lbm *b, int z_lo, int z_hi, uint8_t *flags) {
  const int n[3] = {b->nx, b->ny, b->nz};
  bool periodic[3];
  for (int d = 0; d < 3; d++) periodic[d] = b->lat.boundary[d] == MSC_BOUNDARY_PERIODIC;
  static const int dir[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  size_t o = 0;
  for (int z = z_lo; z < z_hi; z++)
    for (int y = 0; y < b->ny; y++)
      for (int x = 0; x < b->nx; x++, o++) {
        flags[o] = 0;
        if (!fluid_at(b, x, y, z)) continue;
        const bool liquid = b->phi[msc_lbm_pad(b, x, y, z)] >= 0.5;
        for (int k = 0; k < 6 && !flags[o]; k++) {
          const int c[3] = {x, y, z};
          int m[3];
          bool inside = true;
          for (int d = 0; d < 3; d++) {
            m[d] = step_axis(c[d], dir[k][d], n[d], periodic[d]);
            inside = inside && m[d] >= 0;
          }
          if (!inside || !fluid_at(b, m[0], m[1], m[2])) continue;
          if ((b->phi[msc_lbm_pad(b, m[0], m[1], m[2])] >= 0.5) != liquid) flags[o] = 1;
        }
      }
}
