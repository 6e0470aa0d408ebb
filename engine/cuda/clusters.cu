/* Connected components of the liquid or gas phase on the device: the table of msc_clusters_find
 * (engine/observe/clusters.c, docs/observables.md) with the same cluster numbering, from per-cluster values
 * only (n-sized arrays stay on the device; the per-cell labels cross only when asked for).
 *
 * 1. Membership: fluid cells with phi > 0.5 (liquid) or !(phi > 0.5) (gas), phi from the padded grid.
 * 2. Union-find of the 6-connected edges that do not cross a periodic face, lock-free (atomicMin of a root's
 *    parent; parents always point to lower indices, so every tree's root is its lowest cell) and flattened:
 *    each member then holds its "unwrapped part"'s root, the part's first cell in scan order.
 * 3. Per part: volume (sum of the clamped phase fraction, atomicAdd: another summation order than the CPU's
 *    scan), the non-periodic domain faces it reaches, the grains it touches ((part, grain) keys, sorted and
 *    made unique), and the edges across periodic faces ((part a, part b, axis) keys, sorted and unique:
 *    b's cell sits one box further along the axis than a's).
 * 4. On the host, over the parts only: union-find with periodic displacements (the CPU's uf_union: joining a
 *    part to its own set at another image closes a loop of non-zero winding, i.e. the cluster spans that
 *    axis). No cycle inside a part crosses a periodic face, so its winding is zero, and the winding of every
 *    cycle of the cell graph is a sum of the windings of the part graph's cycles: the spans bits are the
 *    CPU's. Cluster ids in the order of each cluster's lowest part root = its first cell in scan order: the
 *    CPU's numbering.
 * 5. For the record's suction (the backend's cluster_sums op): each cell's cluster label on the device, then
 *    per cluster and tier (bulk phi clear of solids, bulk phi, every cell: msc_fluid_cluster_sums) the sum of
 *    the lattice pressure and the count, atomicAdd per warp where the warp's cells share a cluster (the usual
 *    case: one large gas cluster would otherwise serialise n atomics on one address), per cell elsewhere. */
#include <stdlib.h>
#include <string.h>

#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_select.cuh>
#include <thrust/iterator/counting_iterator.h>

#include "cuda/cell.cuh"
#include "cuda/cuda_info.h"
#include "cuda/pressure.cuh"
#include "observe/fluid_observables.h"

MSC_DEV bool cc_in(const msc_cu_view &v, size_t c, int x, int y, int z, bool liquid) {
  if (v.kind && v.kind[c] == MSC_CELL_SOLID) return false;
  const double p = v.phi[cu_pad(v, x, y, z)];
  return liquid ? p > 0.5 : !(p > 0.5);
}

MSC_DEV void cc_xyz(const msc_cu_view &v, size_t c, int *x, int *y, int *z) {
  *x = (int)(c % (size_t)v.nx);
  *y = (int)((c / (size_t)v.nx) % (size_t)v.ny);
  *z = (int)(c / ((size_t)v.nx * (size_t)v.ny));
}

#define CC_LOOP(c, v)                                                                                        \
  for (size_t c = (size_t)blockIdx.x * blockDim.x + threadIdx.x; c < (v).n;                                  \
       c += (size_t)gridDim.x * blockDim.x)

__global__ void cc_init_kernel(msc_cu_view v, bool liquid, int32_t *parent, double *vol, uint32_t *faces) {
  CC_LOOP(c, v) {
    int x, y, z;
    cc_xyz(v, c, &x, &y, &z);
    parent[c] = cc_in(v, c, x, y, z, liquid) ? (int32_t)c : -1;
    vol[c] = 0;
    faces[c] = 0;
  }
}

MSC_DEV int32_t cc_find(const int32_t *parent, int32_t a) {
  const volatile int32_t *p = parent;
  for (;;) {
    const int32_t q = p[a];
    if (q == a) return a;
    a = q;
  }
}

/* links the sets of a and b: the higher root gets the lower as parent (atomicMin); when another thread got
 * there first, retry from what it left (Playne & Hawick's lock-free union) */
MSC_DEV void cc_union(int32_t *parent, int32_t a, int32_t b) {
  for (;;) {
    a = cc_find(parent, a);
    b = cc_find(parent, b);
    if (a == b) return;
    if (a > b) {
      const int32_t t = a;
      a = b;
      b = t;
    }
    const int32_t old = atomicMin(&parent[b], a);
    if (old == b) return;
    b = old; /* b was no longer a root: join a with what b pointed to */
  }
}

__global__ void cc_union_kernel(msc_cu_view v, int32_t *parent) {
  CC_LOOP(c, v) {
    if (parent[c] < 0) continue;
    int x, y, z;
    cc_xyz(v, c, &x, &y, &z);
    const int co[3] = {x, y, z}, nd[3] = {v.nx, v.ny, v.nz};
    const size_t st[3] = {1, (size_t)v.nx, (size_t)v.nx * v.ny};
    for (int a = 0; a < 3; a++) {
      if (co[a] + 1 >= nd[a]) continue; /* the periodic edge is step 3's */
      const size_t j = c + st[a];
      if (parent[j] >= 0) cc_union(parent, (int32_t)c, (int32_t)j);
    }
  }
}

__global__ void cc_flatten_kernel(msc_cu_view v, int32_t *parent) {
  CC_LOOP(c, v) {
    if (parent[c] >= 0) parent[c] = cc_find(parent, (int32_t)c);
  }
}

/* per part: volume, faces reached (bit a: low face of wall axis a, bit 3 + a: high face); the periodic-face
 * edges and the grain contacts as keys (counted when keys == NULL) */
__global__ void cc_parts_kernel(msc_cu_view v, bool liquid, int n_grains, const int32_t *parent, double *vol,
                                uint32_t *faces, unsigned long long *pkeys, unsigned long long *gkeys,
                                unsigned long long *count) {
  CC_LOOP(c, v) {
    const int32_t r = parent[c];
    if (r < 0) continue;
    int x, y, z;
    cc_xyz(v, c, &x, &y, &z);
    const int co[3] = {x, y, z}, nd[3] = {v.nx, v.ny, v.nz};
    const size_t st[3] = {1, (size_t)v.nx, (size_t)v.nx * v.ny};
    if (vol) {
      const double ph = v.phi[cu_pad(v, x, y, z)];
      const double p = ph < 0.0 ? 0.0 : (ph > 1.0 ? 1.0 : ph);
      atomicAdd(&vol[r], liquid ? p : 1.0 - p);
      uint32_t fb = 0;
      for (int a = 0; a < 3; a++) {
        if (v.periodic[a]) continue;
        if (co[a] == 0) fb |= 1u << a;
        if (co[a] == nd[a] - 1) fb |= 8u << a;
      }
      if (fb) atomicOr(&faces[r], fb);
    }
    for (int a = 0; a < 3; a++) {
      if (!v.periodic[a] || co[a] != nd[a] - 1) continue;
      const size_t j = c - (size_t)co[a] * st[a]; /* coordinate 0 on axis a (c itself when nd[a] == 1) */
      const int32_t rj = parent[j];
      if (rj < 0) continue;
      const unsigned long long k = atomicAdd(&count[0], 1ull);
      if (pkeys) pkeys[k] = ((unsigned long long)r << 33) | ((unsigned long long)rj << 2) | (unsigned)a;
    }
    if (!v.kind || n_grains <= 0) continue;
    for (int a = 0; a < 3; a++)
      for (int sg = -1; sg <= 1; sg += 2) {
        int cc = co[a] + sg;
        if (cc < 0 || cc >= nd[a]) {
          if (!v.periodic[a]) continue;
          cc = (cc + nd[a]) % nd[a];
        }
        const size_t j = c + ((ptrdiff_t)cc - co[a]) * (ptrdiff_t)st[a];
        if (v.kind[j] != MSC_CELL_SOLID) continue;
        const int32_t g = v.owner[j];
        if (g < 0 || g >= n_grains) continue;
        const unsigned long long k = atomicAdd(&count[1], 1ull);
        if (gkeys) gkeys[k] = ((unsigned long long)r << 32) | (unsigned)g;
      }
  }
}

__global__ void cc_root_flags_kernel(msc_cu_view v, const int32_t *parent, uint8_t *flag) {
  CC_LOOP(c, v) {
    flag[c] = parent[c] == (int32_t)c;
  }
}

__global__ void cc_gather_kernel(int m, const int32_t *roots, const double *vol, const uint32_t *faces,
                                 double *rv, uint32_t *rf) {
  for (int k = blockIdx.x * blockDim.x + threadIdx.x; k < m; k += gridDim.x * blockDim.x) {
    rv[k] = vol[roots[k]];
    rf[k] = faces[roots[k]];
  }
}

/* label of each cell: the cluster of its part (id_at[root], written at the roots first) */
__global__ void cc_scatter_ids_kernel(int m, const int32_t *roots, const int32_t *ids, int32_t *id_at) {
  for (int k = blockIdx.x * blockDim.x + threadIdx.x; k < m; k += gridDim.x * blockDim.x)
    id_at[roots[k]] = ids[k];
}

__global__ void cc_label_kernel(msc_cu_view v, const int32_t *parent, const int32_t *id_at, int32_t *label) {
  CC_LOOP(c, v) {
    label[c] = parent[c] >= 0 ? id_at[parent[c]] : -1;
  }
}

/* step 5: the pressure sums of the clusters (msc_fluid_cluster_sums, tier by tier); all 32 lanes of a warp
 * walk the cells together, so the warp-wide shuffles see every lane */
template <int Q>
__global__ void cc_sums_kernel(msc_cu_view v, bool liquid, const int32_t *label, double *psum,
                               unsigned long long *pcnt) {
  const unsigned full = 0xffffffffu, lane = threadIdx.x & 31u;
  const int nd[3] = {v.nx, v.ny, v.nz};
  const size_t stride = (size_t)gridDim.x * blockDim.x;
  for (size_t base = (size_t)blockIdx.x * blockDim.x + (threadIdx.x - lane); base < v.n; base += stride) {
    const size_t c = base + lane;
    const int32_t l = c < v.n ? label[c] : -1;
    double s[MSC_PRESSURE_TIERS] = {0, 0, 0};
    unsigned long long k[MSC_PRESSURE_TIERS] = {0, 0, 0};
    if (l >= 0) {
      int x, y, z;
      cc_xyz(v, c, &x, &y, &z);
      const double p = cu_cell_pressure<Q, true>(v, c, x, y, z);
      const bool bulk = msc_bulk_phi(v.phi[cu_pad(v, x, y, z)], liquid);
      const bool near =
          bulk && v.kind && msc_near_solid_cell(v.kind, MSC_CELL_SOLID, nd, v.periodic, x, y, z);
      if (bulk && !near) s[0] = p, k[0] = 1;
      if (bulk) s[1] = p, k[1] = 1;
      s[2] = p, k[2] = 1;
    }
    const int32_t l0 = __shfl_sync(full, l, 0);
    if (__all_sync(full, l == l0)) {
      if (l0 < 0) continue;
      for (int off = 16; off > 0; off /= 2)
        for (int t = 0; t < MSC_PRESSURE_TIERS; t++) {
          s[t] += __shfl_down_sync(full, s[t], off);
          k[t] += __shfl_down_sync(full, k[t], off);
        }
      if (lane == 0)
        for (int t = 0; t < MSC_PRESSURE_TIERS; t++)
          if (k[t]) {
            atomicAdd(&psum[MSC_PRESSURE_TIERS * (size_t)l0 + t], s[t]);
            atomicAdd(&pcnt[MSC_PRESSURE_TIERS * (size_t)l0 + t], k[t]);
          }
    } else if (l >= 0) {
      for (int t = 0; t < MSC_PRESSURE_TIERS; t++)
        if (k[t]) {
          atomicAdd(&psum[MSC_PRESSURE_TIERS * (size_t)l + t], s[t]);
          atomicAdd(&pcnt[MSC_PRESSURE_TIERS * (size_t)l + t], k[t]);
        }
    }
  }
}

/* ---- host side ---- */

/* the CPU's union-find with displacements (clusters.c), over parts */
static int32_t hf_find(int32_t *par, int (*d)[3], int32_t i, int disp[3]) {
  int acc[3] = {0, 0, 0};
  int32_t r = i;
  while (par[r] != r) {
    for (int a = 0; a < 3; a++) acc[a] += d[r][a];
    r = par[r];
  }
  int rem[3] = {acc[0], acc[1], acc[2]};
  int32_t j = i;
  while (par[j] != j) {
    const int32_t next = par[j];
    const int dj[3] = {d[j][0], d[j][1], d[j][2]};
    par[j] = r;
    for (int a = 0; a < 3; a++) {
      d[j][a] = rem[a];
      rem[a] -= dj[a];
    }
    j = next;
  }
  for (int a = 0; a < 3; a++) disp[a] = acc[a];
  return r;
}

/* b sits at pos(a) + e */
static void hf_union(int32_t *par, int (*d)[3], uint8_t *wrap, int32_t a, int32_t b, const int e[3]) {
  int da[3], db[3];
  const int32_t ra = hf_find(par, d, a, da), rb = hf_find(par, d, b, db);
  if (ra == rb) {
    for (int k = 0; k < 3; k++)
      if (da[k] + e[k] != db[k]) wrap[ra] |= (uint8_t)(1u << k);
    return;
  }
  par[rb] = ra;
  for (int k = 0; k < 3; k++) d[rb][k] = da[k] + e[k] - db[k];
  wrap[ra] |= wrap[rb];
}

static int32_t part_index(const int32_t *roots, int m, int32_t r) {
  int lo = 0, hi = m - 1;
  while (lo <= hi) {
    const int mid = lo + (hi - lo) / 2;
    if (roots[mid] == r) return mid;
    if (roots[mid] < r)
      lo = mid + 1;
    else
      hi = mid - 1;
  }
  return -1;
}

static int cmp_i64(const void *a, const void *b) {
  const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
  return (x > y) - (x < y);
}

/* device allocations of one call, freed together */
typedef struct cc_mem {
  void *p[32];
  int n;
} cc_mem;

static int cc_alloc(cc_mem *m, void **out, size_t bytes, msc_error *err) {
  *out = NULL;
  const cudaError_t e = cudaMalloc(out, bytes ? bytes : 8);
  if (e != cudaSuccess) {
    *out = NULL;
    return msc_error_set(err, "", "cuda clusters: out of device memory for %zu bytes: %s", bytes,
                         cudaGetErrorString(e));
  }
  m->p[m->n++] = *out;
  return 0;
}

static void cc_free(cc_mem *m) {
  for (int i = 0; i < m->n; i++) cudaFree(m->p[i]);
  m->n = 0;
}

/* sorts keys (count k) and keeps the distinct ones (into *out_keys, host, sorted); uses two scratch key
 * buffers of k */
static int sort_unique(msc_cu *b, cc_mem *mem, unsigned long long *keys, size_t k, unsigned long long **host,
                       size_t *m_out, msc_error *err) {
  *host = NULL;
  *m_out = 0;
  if (k == 0) return 0;
  unsigned long long *sorted, *uniq;
  int *nsel;
  if (cc_alloc(mem, (void **)&sorted, k * sizeof *sorted, err) ||
      cc_alloc(mem, (void **)&uniq, k * sizeof *uniq, err) ||
      cc_alloc(mem, (void **)&nsel, sizeof *nsel, err))
    return -1;
  size_t t1 = 0, t2 = 0;
  MSC_CU(cub::DeviceRadixSort::SortKeys(NULL, t1, keys, sorted, (int)k, 0, 64, b->stream));
  MSC_CU(cub::DeviceSelect::Unique(NULL, t2, sorted, uniq, nsel, (int)k, b->stream));
  void *temp;
  if (cc_alloc(mem, &temp, t1 > t2 ? t1 : t2, err)) return -1;
  size_t tb = t1 > t2 ? t1 : t2;
  MSC_CU(cub::DeviceRadixSort::SortKeys(temp, tb, keys, sorted, (int)k, 0, 64, b->stream));
  tb = t1 > t2 ? t1 : t2;
  MSC_CU(cub::DeviceSelect::Unique(temp, tb, sorted, uniq, nsel, (int)k, b->stream));
  int hn = 0;
  MSC_CU(cudaMemcpyAsync(&hn, nsel, sizeof hn, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  *host = (unsigned long long *)malloc((size_t)(hn > 0 ? hn : 1) * sizeof **host);
  if (!*host) return msc_error_set(err, "", "cuda clusters: out of host memory for %d keys", hn);
  MSC_CU(cudaMemcpyAsync(*host, uniq, (size_t)hn * sizeof **host, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  *m_out = (size_t)hn;
  return 0;
}

typedef struct cc_host {
  int32_t *roots, *par, *final_id, *ids;
  int (*d)[3];
  uint8_t *wrap;
  double *rv;
  uint32_t *rf;
  unsigned long long *pk, *gk;
  int64_t *pairs;
} cc_host;

static void cc_host_free(cc_host *h) {
  free(h->roots), free(h->par), free(h->final_id), free(h->ids), free(h->d), free(h->wrap), free(h->rv);
  free(h->rf), free(h->pk), free(h->gk), free(h->pairs);
}

/* step 5 from the device labels: count clusters' sums into *sums (host) */
static int cc_sums(msc_cu *b, const msc_cu_view &v, bool liquid, const int32_t *label_d, int count,
                   cc_mem *mem, msc_cluster_sums *sums, msc_error *err) {
  const size_t slots = (size_t)(count > 0 ? count : 1) * MSC_PRESSURE_TIERS;
  sums->pressure = (double *)calloc(slots, sizeof *sums->pressure);
  sums->cells = (long *)calloc(slots, sizeof *sums->cells);
  if (!sums->pressure || !sums->cells)
    return msc_error_set(err, "", "cuda clusters: out of host memory for %d clusters' sums", count);
  sums->count = count;
  if (count == 0) return 0;
  double *psum_d;
  unsigned long long *pcnt_d;
  if (cc_alloc(mem, (void **)&psum_d, slots * sizeof *psum_d, err) ||
      cc_alloc(mem, (void **)&pcnt_d, slots * sizeof *pcnt_d, err))
    return -1;
  MSC_CU(cudaMemsetAsync(psum_d, 0, slots * sizeof *psum_d, b->stream));
  MSC_CU(cudaMemsetAsync(pcnt_d, 0, slots * sizeof *pcnt_d, b->stream));
  const unsigned nb = (unsigned)((b->n + 255) / 256 < 4096 ? (b->n + 255) / 256 : 4096);
  if (b->q == 27)
    cc_sums_kernel<27><<<nb, 256, 0, b->stream>>>(v, liquid, label_d, psum_d, pcnt_d);
  else
    cc_sums_kernel<19><<<nb, 256, 0, b->stream>>>(v, liquid, label_d, psum_d, pcnt_d);
  MSC_CU_LAUNCHED("cc_sums");
  unsigned long long *hc = (unsigned long long *)malloc(slots * sizeof *hc);
  if (!hc) return msc_error_set(err, "", "cuda clusters: out of host memory for %d clusters' sums", count);
  cudaError_t e =
      cudaMemcpyAsync(sums->pressure, psum_d, slots * sizeof *psum_d, cudaMemcpyDeviceToHost, b->stream);
  if (e == cudaSuccess)
    e = cudaMemcpyAsync(hc, pcnt_d, slots * sizeof *hc, cudaMemcpyDeviceToHost, b->stream);
  if (e == cudaSuccess) e = cudaStreamSynchronize(b->stream);
  for (size_t i = 0; e == cudaSuccess && i < slots; i++) sums->cells[i] = (long)hc[i];
  free(hc);
  MSC_CU(e);
  return 0;
}

static int cc_run(msc_cu *b, bool liquid, int n_grains, bool want_labels, msc_clusters *out,
                  msc_cluster_sums *sums, cc_mem *mem, cc_host *h, msc_error *err) {
  const size_t n = b->n;
  if (n > (size_t)INT32_MAX) return msc_error_set(err, "", "cuda clusters: %zu cells exceed int32 labels", n);
  if (msc_cu_phi_update(b, err)) return -1;
  const msc_cu_view v = msc_cu_make_view(b);
  int32_t *parent;
  double *vol;
  uint32_t *faces;
  unsigned long long *count;
  if (cc_alloc(mem, (void **)&parent, n * sizeof *parent, err) ||
      cc_alloc(mem, (void **)&vol, n * sizeof *vol, err) ||
      cc_alloc(mem, (void **)&faces, n * sizeof *faces, err) ||
      cc_alloc(mem, (void **)&count, 2 * sizeof *count, err))
    return -1;
  const unsigned nb = (unsigned)((n + 255) / 256 < 4096 ? (n + 255) / 256 : 4096);
  cc_init_kernel<<<nb, 256, 0, b->stream>>>(v, liquid, parent, vol, faces);
  MSC_CU_LAUNCHED("cc_init");
  cc_union_kernel<<<nb, 256, 0, b->stream>>>(v, parent);
  MSC_CU_LAUNCHED("cc_union");
  cc_flatten_kernel<<<nb, 256, 0, b->stream>>>(v, parent);
  MSC_CU_LAUNCHED("cc_flatten");
  /* count the keys, then fill them */
  MSC_CU(cudaMemsetAsync(count, 0, 2 * sizeof *count, b->stream));
  cc_parts_kernel<<<nb, 256, 0, b->stream>>>(v, liquid, n_grains, parent, vol, faces, NULL, NULL, count);
  MSC_CU_LAUNCHED("cc_parts");
  unsigned long long hc[2];
  MSC_CU(cudaMemcpyAsync(hc, count, sizeof hc, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  unsigned long long *pkeys = NULL, *gkeys = NULL;
  if (hc[0] + hc[1] > 0) {
    if (cc_alloc(mem, (void **)&pkeys, (size_t)hc[0] * sizeof *pkeys, err) ||
        cc_alloc(mem, (void **)&gkeys, (size_t)hc[1] * sizeof *gkeys, err))
      return -1;
    MSC_CU(cudaMemsetAsync(count, 0, 2 * sizeof *count, b->stream));
    cc_parts_kernel<<<nb, 256, 0, b->stream>>>(v, liquid, n_grains, parent, NULL, NULL, pkeys, gkeys, count);
    MSC_CU_LAUNCHED("cc_parts keys");
  }
  size_t np = 0, ng = 0;
  if (sort_unique(b, mem, pkeys, (size_t)hc[0], &h->pk, &np, err)) return -1;
  if (sort_unique(b, mem, gkeys, (size_t)hc[1], &h->gk, &ng, err)) return -1;
  /* the parts' roots in scan order and their values */
  uint8_t *flag;
  int32_t *roots_d;
  int *nsel;
  if (cc_alloc(mem, (void **)&flag, n, err) || cc_alloc(mem, (void **)&roots_d, n * sizeof *roots_d, err) ||
      cc_alloc(mem, (void **)&nsel, sizeof *nsel, err))
    return -1;
  cc_root_flags_kernel<<<nb, 256, 0, b->stream>>>(v, parent, flag);
  MSC_CU_LAUNCHED("cc_root_flags");
  thrust::counting_iterator<int32_t> idx(0);
  size_t tb = 0;
  MSC_CU(cub::DeviceSelect::Flagged(NULL, tb, idx, flag, roots_d, nsel, (int64_t)n, b->stream));
  void *temp;
  if (cc_alloc(mem, &temp, tb, err)) return -1;
  MSC_CU(cub::DeviceSelect::Flagged(temp, tb, idx, flag, roots_d, nsel, (int64_t)n, b->stream));
  int m = 0;
  MSC_CU(cudaMemcpyAsync(&m, nsel, sizeof m, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  double *rv_d;
  uint32_t *rf_d;
  const size_t mm = m > 0 ? (size_t)m : 1;
  if (cc_alloc(mem, (void **)&rv_d, mm * sizeof *rv_d, err) ||
      cc_alloc(mem, (void **)&rf_d, mm * sizeof *rf_d, err))
    return -1;
  if (m > 0) {
    cc_gather_kernel<<<(unsigned)((m + 255) / 256 < 4096 ? (m + 255) / 256 : 4096), 256, 0, b->stream>>>(
        m, roots_d, vol, faces, rv_d, rf_d);
    MSC_CU_LAUNCHED("cc_gather");
  }
  h->roots = (int32_t *)malloc(mm * sizeof *h->roots);
  h->rv = (double *)malloc(mm * sizeof *h->rv);
  h->rf = (uint32_t *)malloc(mm * sizeof *h->rf);
  h->par = (int32_t *)malloc(mm * sizeof *h->par);
  h->d = (int(*)[3])calloc(mm, sizeof *h->d);
  h->wrap = (uint8_t *)calloc(mm, 1);
  h->final_id = (int32_t *)malloc(mm * sizeof *h->final_id);
  h->ids = (int32_t *)malloc(mm * sizeof *h->ids);
  if (!h->roots || !h->rv || !h->rf || !h->par || !h->d || !h->wrap || !h->final_id || !h->ids)
    return msc_error_set(err, "", "cuda clusters: out of host memory for %d parts", m);
  MSC_CU(cudaMemcpyAsync(h->roots, roots_d, (size_t)m * sizeof *h->roots, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaMemcpyAsync(h->rv, rv_d, (size_t)m * sizeof *h->rv, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaMemcpyAsync(h->rf, rf_d, (size_t)m * sizeof *h->rf, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));

  /* periodic edges between parts, with their windings */
  for (int k = 0; k < m; k++) h->par[k] = k;
  for (size_t k = 0; k < np; k++) {
    const int32_t ra = (int32_t)(h->pk[k] >> 33), rb = (int32_t)((h->pk[k] >> 2) & 0x7fffffffull);
    const int axis = (int)(h->pk[k] & 3ull);
    const int32_t ia = part_index(h->roots, m, ra), ib = part_index(h->roots, m, rb);
    if (ia < 0 || ib < 0) return msc_error_set(err, "", "cuda clusters: a periodic edge names no part");
    int e[3] = {0, 0, 0};
    e[axis] = 1;
    hf_union(h->par, h->d, h->wrap, ia, ib, e);
  }
  /* cluster ids in the order of each cluster's lowest part (its first cell in scan order) */
  for (int k = 0; k < m; k++) h->final_id[k] = -1;
  int count_c = 0;
  for (int k = 0; k < m; k++) {
    int dd[3];
    const int32_t r = hf_find(h->par, h->d, k, dd);
    if (h->final_id[r] < 0) h->final_id[r] = count_c++;
    h->ids[k] = h->final_id[r];
  }
  memset(out, 0, sizeof *out);
  out->largest = -1;
  out->count = count_c;
  const size_t cm = count_c > 0 ? (size_t)count_c : 1;
  out->volume = (double *)calloc(cm, sizeof *out->volume);
  out->n_grains_touched = (int *)calloc(cm, sizeof *out->n_grains_touched);
  out->grains_offset = (int *)calloc(cm + 1, sizeof *out->grains_offset);
  out->touches_boundary = (bool *)calloc(cm, sizeof *out->touches_boundary);
  out->spans = (uint8_t *)calloc(cm, sizeof *out->spans);
  uint32_t *fc = (uint32_t *)calloc(cm, sizeof *fc);
  if (!out->volume || !out->n_grains_touched || !out->grains_offset || !out->touches_boundary ||
      !out->spans || !fc) {
    free(fc);
    return msc_error_set(err, "", "cuda clusters: out of host memory for %d clusters", count_c);
  }
  for (int k = 0; k < m; k++) {
    const int l = h->ids[k];
    out->volume[l] += h->rv[k];
    fc[l] |= h->rf[k];
    if (h->par[k] == k) out->spans[l] |= h->wrap[k];
  }
  for (int l = 0; l < count_c; l++) {
    const uint8_t lo = (uint8_t)(fc[l] & 7u), hi = (uint8_t)((fc[l] >> 3) & 7u);
    out->touches_boundary[l] = (lo | hi) != 0;
    out->spans[l] |= (uint8_t)(lo & hi);
    out->total_volume += out->volume[l];
    if (out->largest < 0 || out->volume[l] > out->volume[out->largest]) out->largest = l;
  }
  free(fc);
  /* grain contacts: (part, grain) -> (cluster, grain), sorted and distinct as the CPU's */
  h->pairs = (int64_t *)malloc((ng ? ng : 1) * sizeof *h->pairs);
  if (!h->pairs) return msc_error_set(err, "", "cuda clusters: out of host memory for %zu contacts", ng);
  const int64_t G = n_grains > 0 ? n_grains : 1;
  for (size_t k = 0; k < ng; k++) {
    const int32_t ip = part_index(h->roots, m, (int32_t)(h->gk[k] >> 32));
    if (ip < 0) return msc_error_set(err, "", "cuda clusters: a grain contact names no part");
    h->pairs[k] = (int64_t)h->ids[ip] * G + (int64_t)(h->gk[k] & 0xffffffffull);
  }
  if (ng > 0) qsort(h->pairs, ng, sizeof *h->pairs, cmp_i64);
  size_t nu = 0;
  for (size_t k = 0; k < ng; k++)
    if (k == 0 || h->pairs[k] != h->pairs[k - 1]) h->pairs[nu++] = h->pairs[k];
  out->grains = (int *)malloc((nu ? nu : 1) * sizeof *out->grains);
  if (!out->grains) return msc_error_set(err, "", "cuda clusters: out of host memory");
  for (size_t k = 0; k < nu; k++) {
    out->grains[k] = (int)(h->pairs[k] % G);
    out->n_grains_touched[h->pairs[k] / G]++;
  }
  for (int l = 0; l < count_c; l++)
    out->grains_offset[l + 1] = out->grains_offset[l] + out->n_grains_touched[l];
  /* per-cell labels on the device for the sums; to the host only when asked for */
  if (want_labels || sums) {
    int32_t *ids_d, *id_at, *label_d;
    if (cc_alloc(mem, (void **)&ids_d, mm * sizeof *ids_d, err) ||
        cc_alloc(mem, (void **)&id_at, n * sizeof *id_at, err) ||
        cc_alloc(mem, (void **)&label_d, n * sizeof *label_d, err))
      return -1;
    MSC_CU(cudaMemcpyAsync(ids_d, h->ids, (size_t)m * sizeof *h->ids, cudaMemcpyHostToDevice, b->stream));
    if (m > 0) {
      cc_scatter_ids_kernel<<<(unsigned)((m + 255) / 256 < 4096 ? (m + 255) / 256 : 4096), 256, 0,
                              b->stream>>>(m, roots_d, ids_d, id_at);
      MSC_CU_LAUNCHED("cc_scatter_ids");
    }
    cc_label_kernel<<<nb, 256, 0, b->stream>>>(v, parent, id_at, label_d);
    MSC_CU_LAUNCHED("cc_label");
    if (want_labels) {
      out->label = (int32_t *)malloc(n * sizeof *out->label);
      if (!out->label) return msc_error_set(err, "", "cuda clusters: out of host memory for %zu labels", n);
      MSC_CU(cudaMemcpyAsync(out->label, label_d, n * sizeof *out->label, cudaMemcpyDeviceToHost, b->stream));
    }
    if (sums && cc_sums(b, v, liquid, label_d, count_c, mem, sums, err)) return -1;
  }
  MSC_CU(cudaStreamSynchronize(b->stream));
  return 0;
}

extern "C" int msc_cuda_clusters(msc_backend *b, bool liquid, int n_grains, bool labels, msc_clusters *out,
                                 msc_error *err) {
  if (!b || !out) return msc_error_set(err, "", "msc_cuda_clusters: NULL argument");
  memset(out, 0, sizeof *out);
  out->largest = -1;
  if (!b->two_phase) return msc_error_set(err, "", "msc_cuda_clusters: no phase field (one fluid)");
  MSC_CU(cudaSetDevice(b->device));
  cc_mem mem;
  mem.n = 0;
  cc_host h;
  memset(&h, 0, sizeof h);
  const int rc = cc_run(b, liquid, n_grains, labels, out, NULL, &mem, &h, err);
  cudaStreamSynchronize(b->stream); /* before freeing what queued work may still use */
  cc_free(&mem);
  cc_host_free(&h);
  if (rc) msc_clusters_free(out);
  return rc;
}

extern "C" int msc_cuda_cluster_sums(msc_backend *b, bool liquid, int n_grains, msc_clusters *out,
                                     msc_cluster_sums *sums, msc_error *err) {
  if (!b || !out || !sums) return msc_error_set(err, "", "msc_cuda_cluster_sums: NULL argument");
  memset(out, 0, sizeof *out);
  memset(sums, 0, sizeof *sums);
  out->largest = -1;
  if (!b->two_phase) return msc_error_set(err, "", "msc_cuda_cluster_sums: no phase field (one fluid)");
  MSC_CU(cudaSetDevice(b->device));
  /* the pressure reads the populations in the CPU's layout, as fetch_field does */
  if (msc_cu_canonical(b, err)) return -1;
  cc_mem mem;
  mem.n = 0;
  cc_host h;
  memset(&h, 0, sizeof h);
  const int rc = cc_run(b, liquid, n_grains, false, out, sums, &mem, &h, err);
  cudaStreamSynchronize(b->stream); /* before freeing what queued work may still use */
  cc_free(&mem);
  cc_host_free(&h);
  if (rc) {
    msc_clusters_free(out);
    msc_cluster_sums_free(sums);
  }
  return rc;
}

extern "C" int msc_cuda_fetch_owner(msc_backend *b, int32_t *host, msc_error *err) {
  MSC_CU(cudaSetDevice(b->device));
  if (!b->owner) {
    for (size_t c = 0; c < b->n; c++) host[c] = -1;
    return 0;
  }
  MSC_CU(cudaMemcpyAsync(host, b->owner, b->n * sizeof *host, cudaMemcpyDeviceToHost, b->stream));
  MSC_CU(cudaStreamSynchronize(b->stream));
  return 0;
}
