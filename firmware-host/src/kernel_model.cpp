#include "kernel_model.h"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "common/regular_file.h"

namespace ssmhost {
namespace {

ssm_status read_file(const std::string& path, std::vector<uint8_t>* out, Error* error) {
  std::string why;
  FILE* f = ssmtools::fopen_regular_file(path.c_str(), "rb", &why);
  if (f == nullptr) return fail(error, SSM_ERROR_IO, "model %s", why.c_str());
  uint8_t buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out->insert(out->end(), buf, buf + n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return fail(error, SSM_ERROR_IO, "cannot read model %s", path.c_str());
  return SSM_OK;
}

}  // namespace

KernelModel::~KernelModel() { release(); }

void KernelModel::release() {
  if (model_ != nullptr) (void)ssm_model_close(model_);
  if (context_ != nullptr) (void)ssm_context_destroy(context_);
  std::free(block_);
  std::free(data_);
  model_ = nullptr;
  context_ = nullptr;
  block_ = nullptr;
  data_ = nullptr;
}

ssm_status KernelModel::open(const std::string& path, uint32_t max_fit_points, Error* error) {
  release();
  std::vector<uint8_t> file;
  ssm_status s = read_file(path, &file, error);
  if (s != SSM_OK) return s;
  // The model is used in place (zero copy): keep it in 64-byte aligned storage.
  const size_t padded = (file.size() + 63) / 64 * 64;
  data_ = std::aligned_alloc(64, padded == 0 ? 64 : padded);
  if (data_ == nullptr) return fail(error, SSM_ERROR_OUT_OF_MEMORY, "no memory for the model");
  std::memcpy(data_, file.data(), file.size());
  ssm_model_open_options oo;
  (void)ssm_model_open_options_default(&oo);
  oo.max_fit_points = max_fit_points;
  oo.max_fit_triangles = 0;
  size_t model_bytes = 0;
  s = max_fit_points == 0 ? ssm_model_memory_required(data_, file.size(), &model_bytes)
                          : ssm_model_memory_required_with_options(data_, file.size(), &oo, &model_bytes);
  if (s != SSM_OK) return fail(error, s, "model %s: %s", path.c_str(), ssm_last_error(nullptr));
  ssm_context_options co;
  (void)ssm_context_options_default(&co);
  co.arena_bytes = model_bytes + (1u << 20);
  co.thread_count = 1;  // the host's calls are single-threaded kernels
  size_t context_bytes = 0;
  s = ssm_context_memory_required(&co, &context_bytes);
  if (s != SSM_OK) return fail(error, s, "cannot size a context: %s", ssm_last_error(nullptr));
  block_ = std::malloc(context_bytes);
  if (block_ == nullptr) {
    return fail(error, SSM_ERROR_OUT_OF_MEMORY, "no memory for a context of %zu bytes", context_bytes);
  }
  s = ssm_context_create(block_, context_bytes, &co, &context_);
  if (s != SSM_OK) return fail(error, s, "cannot create a context: %s", ssm_last_error(nullptr));
  s = max_fit_points == 0 ? ssm_model_open(context_, data_, file.size(), &model_)
                          : ssm_model_open_with_options(context_, data_, file.size(), &oo, &model_);
  if (s != SSM_OK) return fail(error, s, "model %s: %s", path.c_str(), ssm_last_error(context_));
  info_ = ssm_model_properties{};
  info_.struct_size = sizeof info_;
  s = ssm_model_info(model_, &info_);
  if (s != SSM_OK) return fail(error, s, "model %s: %s", path.c_str(), ssm_last_error(context_));
  return SSM_OK;
}

ssm_status KernelModel::region_mask(const std::vector<std::string>& names, std::vector<uint8_t>* mask,
                                    Error* error) const {
  mask->assign(info_.point_count, 0);
  for (const std::string& name : names) {
    bool found = false;
    std::string known;
    for (uint32_t r = 0; r < info_.region_count; ++r) {
      const char* region = nullptr;
      const uint32_t* vertices = nullptr;
      size_t count = 0;
      const ssm_status s = ssm_model_region(model_, r, &region, &vertices, &count);
      if (s != SSM_OK) return fail(error, s, "region %u: %s", r, ssm_last_error(context_));
      known += (known.empty() ? "" : ", ") + std::string(region);
      if (name != region) continue;
      found = true;
      for (size_t i = 0; i < count; ++i) (*mask)[vertices[i]] = 1;
    }
    if (!found) {
      return fail(error, SSM_ERROR_NOT_FOUND, "the model has no region '%s' (it has: %s)", name.c_str(),
                  known.empty() ? "none" : known.c_str());
    }
  }
  return SSM_OK;
}

}  // namespace ssmhost
