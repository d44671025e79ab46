// The age- and sex-specific norms that condition the cranial template's prior: the head
// circumference of WHO 2006 (its 50th centile and the SD its 3rd-97th centile spread implies)
// and the cephalic index of the normative cranial growth curves (Liu et al. 2023, the
// male/female means by age; tests/data/infant-normative-growth/CI.csv), with the pooled SD of
// the published infant head norms (0-2 years, n = 65: 83.5 +- 6.3; docs/cranio-population.md).
// Kernel code: static tables, no memory.
#pragma once

#include "cranio/who_head_circumference.h"

namespace ssm::cranio {

// 1.880794 = the normal quantile of the 97th centile: SD = (P97 - P3) / (2 x 1.880794).
inline constexpr double kWhoP97Z = 1.880793608;
// The pooled SD of the cephalic index (published infant norms, 0-2 years, n = 65).
inline constexpr double kCephalicIndexSd = 6.3;
// Rows of the embedded cephalic-index curve: 0.0 .. 2.0 years by 0.1 years.
inline constexpr int kCephalicIndexRows = 21;
extern const double kCephalicIndexBySex[2][kCephalicIndexRows];  // [0 female, 1 male][row]

struct AgeNorms {
  int age_months = 0;
  WhoSex sex = WhoSex::kUnknown;
  // WHO 2006 at the skin (tape), mm: the 50th centile and SD = (P97 - P3) / (2 x 1.880794).
  double head_circumference_mm = 0, head_circumference_sd_mm = 0;
  // The cephalic index (100 breadth / length): the curve's mean at age_months / 12 years
  // (linear between its 0.1-year rows), and kCephalicIndexSd.
  double cephalic_index = 0, cephalic_index_sd = 0;
};

// The norms for a whole month in [1, kWhoMonths] and a known sex; false otherwise.
bool age_norms(int age_months, WhoSex sex, AgeNorms* out);

}  // namespace ssm::cranio
