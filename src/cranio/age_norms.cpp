// The cephalic-index rows are copied unchanged from tests/data/infant-normative-growth/CI.csv
// (the normative cranial growth curves of Liu et al., Sci Rep 13, 2023; MIT licence, see that
// folder), ages 0.0 .. 2.0 years; a test compares them with the file.
#include "cranio/age_norms.h"

#include <algorithm>
#include <cmath>

namespace ssm::cranio {

const double kCephalicIndexBySex[2][kCephalicIndexRows] = {
    {83.58, 83.24, 82.75, 82.41, 82.17, 81.99, 81.89, 81.69, 81.59, 81.48, 81.4,
     81.33, 81.22, 81.16, 81.1,  81.04, 80.99, 80.94, 80.89, 80.85, 80.77},
    {84.79, 84.33, 83.8,  83.4,  83.11, 82.82, 82.66, 82.49, 82.37, 82.27, 82.18,
     82.07, 82,    81.93, 81.86, 81.8,  81.71, 81.65, 81.59, 81.54, 81.49},
};

bool age_norms(int age_months, WhoSex sex, AgeNorms* out) {
  if (out == nullptr || age_months < 1 || age_months > kWhoMonths || sex == WhoSex::kUnknown) {
    return false;
  }
  const int s = sex == WhoSex::kMale ? 1 : 0;
  const double* who = kWhoHeadCircumferenceCm[s][age_months - 1];
  AgeNorms norms;
  norms.age_months = age_months;
  norms.sex = sex;
  norms.head_circumference_mm = 10 * who[2];
  norms.head_circumference_sd_mm = 10 * (who[4] - who[0]) / (2 * kWhoP97Z);
  // Rows every 0.1 years: the position of age_months / 12 years among them.
  const double position = age_months / 12.0 * 10.0;
  const int lo = std::min(static_cast<int>(std::floor(position)), kCephalicIndexRows - 2);
  const double f = position - lo;
  const double* ci = kCephalicIndexBySex[s];
  norms.cephalic_index = (1 - f) * ci[lo] + f * ci[lo + 1];
  norms.cephalic_index_sd = kCephalicIndexSd;
  *out = norms;
  return true;
}

}  // namespace ssm::cranio
