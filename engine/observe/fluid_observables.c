/* Liquid volume, saturation, water content and suction from host fields (see fluid_observables.h). */
#include "observe/fluid_observables.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "observe/dilate.h"

/* 1 where a solid cell lies within the clearance (Chebyshev distance) of the cell, periodic where the grid is
 */
static uint8_t *near_solid_map(const msc_cluster_grid *g, msc_error *err) {
  const size_t n = (size_t)g->n[0] * g->n[1] * g->n[2];
  uint8_t *near = calloc(n, 1), *flags = calloc(n, 1), *tmp = malloc(n);
  if (!near || !flags || !tmp) {
    free(near);
    free(flags);
    free(tmp);
    msc_error_set(err, "", "out of memory for the near-solid map (%zu cells)", n);
    return NULL;
  }
  if (g->solid) {
    for (size_t i = 0; i < n; i++) flags[i] = g->solid[i] != 0;
    msc_dilate_chebyshev(flags, tmp, g->n, g->periodic, MSC_BULK_SOLID_CLEARANCE, 0, g->n[2], near);
  }
  free(flags);
  free(tmp);
  return near;
}

void msc_cluster_sums_free(msc_cluster_sums *s) {
  if (!s) return;
  free(s->pressure);
  free(s->cells);
  memset(s, 0, sizeof *s);
}

int msc_fluid_cluster_sums(const msc_cluster_grid *grid, const double *phi, const double *pressure,
                           const msc_clusters *clusters, bool liquid, msc_cluster_sums *out, msc_error *err) {
  if (out) memset(out, 0, sizeof *out);
  if (!grid || !phi || !pressure || !clusters || !out)
    return msc_error_set(err, "", "msc_fluid_cluster_sums: NULL argument");
  const int m = clusters->count;
  if (m == 0) return 0;
  if (!clusters->label)
    return msc_error_set(err, "", "msc_fluid_cluster_sums: a cluster table without labels");
  const size_t n = (size_t)grid->n[0] * grid->n[1] * grid->n[2];
  uint8_t *near = near_solid_map(grid, err);
  double *sum = calloc((size_t)m * MSC_PRESSURE_TIERS, sizeof *sum);
  long *cnt = calloc((size_t)m * MSC_PRESSURE_TIERS, sizeof *cnt);
  if (!near || !sum || !cnt) {
    free(near);
    free(sum);
    free(cnt);
    return msc_error_set(err, "", "out of memory for cluster pressures (%d clusters)", m);
  }
  for (size_t i = 0; i < n; i++) {
    int32_t l = clusters->label[i];
    if (l < 0) continue;
    bool bulk = msc_bulk_phi(phi[i], liquid);
    /* tier 0: strict bulk, tier 1: bulk near solids, tier 2: any cell of the cluster */
    if (bulk && !near[i]) {
      sum[MSC_PRESSURE_TIERS * l] += pressure[i];
      cnt[MSC_PRESSURE_TIERS * l]++;
    }
    if (bulk) {
      sum[MSC_PRESSURE_TIERS * l + 1] += pressure[i];
      cnt[MSC_PRESSURE_TIERS * l + 1]++;
    }
    sum[MSC_PRESSURE_TIERS * l + 2] += pressure[i];
    cnt[MSC_PRESSURE_TIERS * l + 2]++;
  }
  free(near);
  out->count = m;
  out->pressure = sum;
  out->cells = cnt;
  return 0;
}

void msc_fluid_pressures_from_sums(const msc_cluster_sums *sums, msc_cluster_pressure *out) {
  const double *sum = sums->pressure;
  const long *cnt = sums->cells;
  for (int l = 0; l < sums->count; l++) {
    out[l].pressure = NAN;
    out[l].cells = 0;
    out[l].rule = MSC_BULK_NONE;
    for (int t = 0; t < MSC_PRESSURE_TIERS; t++)
      if (cnt[MSC_PRESSURE_TIERS * l + t] > 0) {
        out[l].pressure = sum[MSC_PRESSURE_TIERS * l + t] / cnt[MSC_PRESSURE_TIERS * l + t];
        out[l].cells = cnt[MSC_PRESSURE_TIERS * l + t];
        out[l].rule = (msc_bulk_rule)(MSC_BULK_STRICT + t);
        break;
      }
  }
}

int msc_fluid_cluster_pressures(const msc_cluster_grid *grid, const double *phi, const double *pressure,
                                const msc_clusters *clusters, bool liquid, msc_cluster_pressure *out,
                                msc_error *err) {
  if (!grid || !phi || !pressure || !clusters || (!out && clusters->count > 0))
    return msc_error_set(err, "", "msc_fluid_cluster_pressures: NULL argument");
  msc_cluster_sums s;
  if (msc_fluid_cluster_sums(grid, phi, pressure, clusters, liquid, &s, err)) return -1;
  msc_fluid_pressures_from_sums(&s, out);
  msc_cluster_sums_free(&s);
  return 0;
}

int msc_fluid_suction_from_sums(const msc_clusters *liquid, const msc_clusters *gas,
                                const msc_cluster_sums *liquid_sums, const msc_cluster_sums *gas_sums,
                                double *suction_lat, msc_error *err) {
  if (!suction_lat) return msc_error_set(err, "", "msc_fluid_suction: NULL result");
  *suction_lat = NAN;
  if (!liquid || !gas || liquid->count == 0 || gas->count == 0 || gas->largest < 0) return 0;
  if (!liquid_sums || !gas_sums || liquid_sums->count != liquid->count || gas_sums->count != gas->count)
    return msc_error_set(err, "", "msc_fluid_suction: %d/%d pressure sums for %d liquid/%d gas clusters",
                         liquid_sums ? liquid_sums->count : -1, gas_sums ? gas_sums->count : -1,
                         liquid->count, gas->count);
  msc_cluster_pressure *pl = malloc((size_t)liquid->count * sizeof *pl);
  msc_cluster_pressure *pg = malloc((size_t)gas->count * sizeof *pg);
  if (!pl || !pg) {
    free(pl);
    free(pg);
    return msc_error_set(err, "", "out of memory for cluster pressures");
  }
  msc_fluid_pressures_from_sums(liquid_sums, pl);
  msc_fluid_pressures_from_sums(gas_sums, pg);
  double p_gas = pg[gas->largest].pressure, wsum = 0.0, acc = 0.0;
  for (int l = 0; l < liquid->count; l++) {
    if (!isfinite(pl[l].pressure)) continue;
    acc += liquid->volume[l] * (p_gas - pl[l].pressure);
    wsum += liquid->volume[l];
  }
  if (wsum > 0.0 && isfinite(p_gas)) *suction_lat = acc / wsum;
  free(pl);
  free(pg);
  return 0;
}

int msc_fluid_suction(const msc_cluster_grid *grid, const double *phi, const double *pressure,
                      const msc_clusters *liquid, const msc_clusters *gas, double *suction_lat,
                      msc_error *err) {
  if (!suction_lat) return msc_error_set(err, "", "msc_fluid_suction: NULL result");
  *suction_lat = NAN;
  if (!liquid || !gas || liquid->count == 0 || gas->count == 0 || gas->largest < 0) return 0;
  msc_cluster_sums ls, gs;
  memset(&gs, 0, sizeof gs);
  int rc = msc_fluid_cluster_sums(grid, phi, pressure, liquid, true, &ls, err);
  if (!rc) rc = msc_fluid_cluster_sums(grid, phi, pressure, gas, false, &gs, err);
  if (!rc) rc = msc_fluid_suction_from_sums(liquid, gas, &ls, &gs, suction_lat, err);
  msc_cluster_sums_free(&ls);
  msc_cluster_sums_free(&gs);
  return rc;
}

int msc_fluid_sharp_volume(const msc_cluster_grid *grid, const double *phi, double width_lat,
                           double *volume_cells, msc_error *err) {
  if (!grid || !phi || !volume_cells) return msc_error_set(err, "", "msc_fluid_sharp_volume: NULL argument");
  if (!(width_lat > 0.0)) return msc_error_set(err, "", "msc_fluid_sharp_volume: width %g <= 0", width_lat);
  const size_t n = (size_t)grid->n[0] * grid->n[1] * grid->n[2];
  /* phi within 1e-12 of 0 or 1 is a bulk cell (|d| > 6.9 W): clamped so artanh stays finite */
  const double eps = 1e-12;
  double v = 0.0;
  for (size_t i = 0; i < n; i++) {
    if (grid->solid && grid->solid[i]) continue;
    const double p = fmin(fmax(phi[i], eps), 1.0 - eps);
    const double d = 0.5 * width_lat * atanh(1.0 - 2.0 * p);
    v += fmin(fmax(0.5 - d, 0.0), 1.0);
  }
  *volume_cells = v;
  return 0;
}

int msc_fluid_observe(const msc_cluster_grid *grid, const double *phi, const double *pressure,
                      const msc_lattice_params *lat, msc_fluid_obs *out, msc_error *err) {
  if (!grid || !phi || !lat || !out) return msc_error_set(err, "", "msc_fluid_observe: NULL argument");
  memset(out, 0, sizeof *out);
  const size_t n = (size_t)grid->n[0] * grid->n[1] * grid->n[2];
  double vw = 0.0, vv = 0.0;
  for (size_t i = 0; i < n; i++) {
    if (grid->solid && grid->solid[i]) continue;
    vv += 1.0;
    vw += phi[i];
  }
  const double cell =
      lat->volume_scale_si > 0.0 ? lat->volume_scale_si : lat->dx_si * lat->dx_si * lat->dx_si;
  out->volume_liquid = vw * cell;
  out->volume_void = vv * cell;
  out->volume_total = (double)n * cell;
  out->saturation = vv > 0.0 ? vw / vv : NAN;
  out->water_content = vw / (double)n;
  out->suction = out->suction_lat = NAN;
  msc_clusters liq, gas;
  if (msc_clusters_find(grid, phi, true, &liq, err)) return -1;
  if (msc_clusters_find(grid, phi, false, &gas, err)) {
    msc_clusters_free(&liq);
    return -1;
  }
  out->n_liquid_clusters = liq.count;
  out->n_gas_clusters = gas.count;
  out->regime = msc_regime_classify(&liq, &gas);
  int rc = 0;
  if (pressure) {
    rc = msc_fluid_suction(grid, phi, pressure, &liq, &gas, &out->suction_lat, err);
    out->suction = out->suction_lat * lat->pressure_scale_si;
  }
  msc_clusters_free(&liq);
  msc_clusters_free(&gas);
  return rc;
}
