// A model file opened through the C ABI in a context of its own (ssm::api::Model of ssm.hpp
// holds the aligned bytes, the context and the handle): the one way the host reaches a model
// (templates and scan fits). This file adds reading the file and errors in the host's terms.
#pragma once

#include "common/data_search.h"
#include "host_error.h"
#include "ssm/ssm.hpp"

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
  // max_fit_points 0: opened with ssm_model_open (no surface-fit capacity: templates only);
  // otherwise with ssm_model_open_with_options for point-cloud targets of up to that many
  // points (no triangle capacity: the host fits clouds). Errors: IO (file), the kernel's.
  ssm_status open(const std::string& path, uint32_t max_fit_points, Error* error);

  ssm_model* model() const { return model_.get(); }
  ssm_context* context() const { return model_.context(); }
  const ssm_model_properties& info() const { return model_.info(); }

  // The union of the named regions as a mask, one byte per model vertex. NOT_FOUND names the
  // missing region and lists the model's.
  ssm_status region_mask(const std::vector<std::string>& names, std::vector<uint8_t>* mask,
                         Error* error) const;

 private:
  ssm::api::Model model_;
};

}  // namespace ssmhost
