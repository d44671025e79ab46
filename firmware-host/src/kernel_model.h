// A model file opened through the C ABI in a context of its own: the file's bytes in 64-byte
// aligned storage (the kernel reads the model in place), the context's block and the handle,
// all released together. The one way the host reaches a model (templates and scan fits).
#pragma once

#include "common/data_search.h"
#include "host_error.h"

#include <string>
#include <vector>

namespace ssmhost {

// The model used when no --model is given: the shipped infant neurocranium, found on the same
// data search path as ssmkit's (common/data_search.h). When none is found, the bare file name,
// so that opening it fails naming the file (ssm-host checks first and lists the places searched).
inline std::string default_model_path() {
  const std::string found = ssmtools::default_model_path();
  return found.empty() ? std::string(ssmtools::kDefaultModelFile) : found;
}

class KernelModel {
 public:
  KernelModel() = default;
  ~KernelModel();
  KernelModel(const KernelModel&) = delete;
  KernelModel& operator=(const KernelModel&) = delete;

  // max_fit_points 0: opened with ssm_model_open (no surface-fit capacity: templates only);
  // otherwise with ssm_model_open_with_options for point-cloud targets of up to that many
  // points (no triangle capacity: the host fits clouds). Errors: IO (file), the kernel's.
  ssm_status open(const std::string& path, uint32_t max_fit_points, Error* error);

  ssm_model* model() const { return model_; }
  ssm_context* context() const { return context_; }
  const ssm_model_properties& info() const { return info_; }

  // The union of the named regions as a mask, one byte per model vertex. NOT_FOUND names the
  // missing region and lists the model's.
  ssm_status region_mask(const std::vector<std::string>& names, std::vector<uint8_t>* mask, Error* error) const;

 private:
  void release();

  void* data_ = nullptr;   // the model file, aligned copy
  void* block_ = nullptr;  // the context's memory
  ssm_context* context_ = nullptr;
  ssm_model* model_ = nullptr;
  ssm_model_properties info_{};
};

}  // namespace ssmhost
