/* Built instead of the .cu files when CUDA is off: the cuda backend does not exist. */
#include "meniscus/backend.h"
#include "meniscus/error.h"
#include "meniscus/observe.h"

const msc_backend_ops *msc_backend_cuda(void) {
  return NULL;
}

int msc_cuda_devices(msc_device_info *out, int max) {
  (void)out;
  (void)max;
  return 0;
}

/* the extras of cuda_info.h that tests call without CUDA */
int msc_cuda_set_streaming(msc_backend *b, int inplace, msc_error *err);
int msc_cuda_set_streaming(msc_backend *b, int inplace, msc_error *err) {
  (void)b;
  (void)inplace;
  return msc_error_set(err, "", "built without CUDA");
}

int msc_cuda_clusters(msc_backend *b, bool liquid, int n_grains, bool labels, msc_clusters *out,
                      msc_error *err);
int msc_cuda_clusters(msc_backend *b, bool liquid, int n_grains, bool labels, msc_clusters *out,
                      msc_error *err) {
  (void)b, (void)liquid, (void)n_grains, (void)labels, (void)out;
  return msc_error_set(err, "", "built without CUDA");
}

int msc_cuda_fetch_owner(msc_backend *b, int32_t *host, msc_error *err);
int msc_cuda_fetch_owner(msc_backend *b, int32_t *host, msc_error *err) {
  (void)b, (void)host;
  return msc_error_set(err, "", "built without CUDA");
}

size_t msc_cuda_bytes_per_cell_memory(const msc_backend *b);
size_t msc_cuda_bytes_per_cell_memory(const msc_backend *b) {
  (void)b;
  return 0;
}
