/* Chebyshev dilation of a byte grid, one axis at a time (dilate.h). */
#include "observe/dilate.h"

/* one line of len cells, stride apart: out = some flag within r cells (wrapping or clipped) */
static void dilate_line(const uint8_t *in, uint8_t *out, size_t stride, int len, int r, bool periodic) {
  if (periodic && 2 * r + 1 >= len) { /* the window covers the whole ring */
    uint8_t any = 0;
    for (int i = 0; i < len; i++) any |= in[(size_t)i * stride];
    for (int i = 0; i < len; i++) out[(size_t)i * stride] = any;
    return;
  }
  /* sliding count of the flags in [i - r, i + r] */
  int count = 0;
  for (int j = -r; j <= r; j++) {
    const int jj = periodic ? (j % len + len) % len : j;
    if (jj >= 0 && jj < len) count += in[(size_t)jj * stride] != 0;
  }
  for (int i = 0; i < len; i++) {
    out[(size_t)i * stride] = count > 0;
    int add = i + r + 1, drop = i - r;
    if (periodic) {
      add = add % len;
      drop = (drop % len + len) % len;
    }
    if (add >= 0 && add < len) count += in[(size_t)add * stride] != 0;
    if (drop >= 0 && drop < len) count -= in[(size_t)drop * stride] != 0;
  }
}

size_t msc_dilate_chebyshev(uint8_t *flags, uint8_t *tmp, const int n[3], const bool periodic[3], int r,
                            int z_lo, int z_hi, uint8_t *mask) {
  const size_t nx = (size_t)n[0], ny = (size_t)n[1], plane = nx * ny;
  /* x, then y, over every plane (the z window of the wanted planes reads them all), then z for the wanted */
  for (int z = 0; z < n[2]; z++)
    for (size_t y = 0; y < ny; y++)
      dilate_line(flags + z * plane + y * nx, tmp + z * plane + y * nx, 1, n[0], r, periodic[0]);
  for (int z = 0; z < n[2]; z++)
    for (size_t x = 0; x < nx; x++)
      dilate_line(tmp + z * plane + x, flags + z * plane + x, nx, n[1], r, periodic[1]);
  size_t count = 0;
  for (size_t c = 0; c < plane; c++) {
    dilate_line(flags + c, tmp + c, plane, n[2], r, periodic[2]);
    for (int z = z_lo; z < z_hi; z++)
      count += (mask[(size_t)(z - z_lo) * plane + c] = tmp[(size_t)z * plane + c]);
  }
  return count;
}
