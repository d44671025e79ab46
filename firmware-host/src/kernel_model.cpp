#include "kernel_model.h"

#include <cstdio>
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

ssm_status KernelModel::open(const std::string& path, uint32_t max_fit_points, Error* error) {
  model_.reset();
  std::vector<uint8_t> file;
  const ssm_status s = read_file(path, &file, error);
  if (s != SSM_OK) return s;
  ssm_model_open_options options = ssm::api::model_open_options();
  options.max_fit_points = max_fit_points;
  options.max_fit_triangles = 0;
  // One thread: the host's calls are single-threaded kernels.
  model_ =
      ssm::api::Model::open(file.data(), file.size(), max_fit_points == 0 ? nullptr : &options, 1);
  if (!model_.ok()) {
    return fail(error, model_.status(), "model %s: %s", path.c_str(), model_.error());
  }
  return SSM_OK;
}

ssm_status KernelModel::region_mask(const std::vector<std::string>& names,
                                    std::vector<uint8_t>* mask, Error* error) const {
  mask->assign(info().point_count, 0);
  for (const std::string& name : names) {
    const ssm_status s = model_.add_region(name.c_str(), mask->data(), mask->size());
    if (s == SSM_ERROR_NOT_FOUND) {
      std::string known;
      for (uint32_t r = 0; r < info().region_count; ++r) {
        const char* region = nullptr;
        const uint32_t* vertices = nullptr;
        size_t count = 0;
        if (ssm_model_region(model(), r, &region, &vertices, &count) == SSM_OK) {
          known += (known.empty() ? "" : ", ") + std::string(region);
        }
      }
      return fail(error, s, "the model has no region '%s' (it has: %s)", name.c_str(),
                  known.empty() ? "none" : known.c_str());
    }
    if (s != SSM_OK) return fail(error, s, "region %s: %s", name.c_str(), model_.error());
  }
  return SSM_OK;
}

}  // namespace ssmhost
