// WHO Child Growth Standards 2006, head circumference-for-age, 1-24 months: the 3rd, 15th, 50th,
// 85th and 97th centiles in cm at whole months, as WHO published them (from the WHO curves
// distributed in the RCPCH growth chart reference data). Facts (published norms), kept in the
// library so the generator needs no data file at run time; a test compares this table with the
// published centile table when it is present.
#include "cranio/who_head_circumference.h"

#include <cmath>

namespace ssm::cranio {

// [sex][month - 1][centile]; sex 0 = female, 1 = male.
const double kWhoHeadCircumferenceCm[2][24][5] = {
    {
        {34.34, 35.33, 36.55, 37.76, 38.75},  // 1 months
        {35.97, 37.00, 38.25, 39.51, 40.53},  // 2 months
        {37.20, 38.25, 39.53, 40.82, 41.87},  // 3 months
        {38.20, 39.27, 40.58, 41.89, 42.96},  // 4 months
        {39.04, 40.13, 41.46, 42.79, 43.88},  // 5 months
        {39.75, 40.85, 42.20, 43.55, 44.65},  // 6 months
        {40.35, 41.46, 42.83, 44.19, 45.31},  // 7 months
        {40.87, 41.99, 43.37, 44.74, 45.87},  // 8 months
        {41.31, 42.44, 43.83, 45.22, 46.35},  // 9 months
        {41.70, 42.84, 44.23, 45.63, 46.76},  // 10 months
        {42.04, 43.18, 44.58, 45.99, 47.13},  // 11 months
        {42.34, 43.49, 44.90, 46.30, 47.45},  // 12 months
        {42.61, 43.76, 45.18, 46.59, 47.74},  // 13 months
        {42.85, 44.01, 45.43, 46.84, 48.00},  // 14 months
        {43.07, 44.23, 45.66, 47.08, 48.24},  // 15 months
        {43.28, 44.44, 45.87, 47.29, 48.45},  // 16 months
        {43.47, 44.63, 46.06, 47.49, 48.65},  // 17 months
        {43.64, 44.81, 46.24, 47.67, 48.84},  // 18 months
        {43.81, 44.98, 46.42, 47.85, 49.02},  // 19 months
        {43.97, 45.14, 46.58, 48.02, 49.19},  // 20 months
        {44.13, 45.30, 46.74, 48.18, 49.35},  // 21 months
        {44.27, 45.45, 46.89, 48.33, 49.51},  // 22 months
        {44.42, 45.60, 47.04, 48.48, 49.66},  // 23 months
        {44.56, 45.74, 47.18, 48.63, 49.81},  // 24 months
    },
    {
        {35.08, 36.07, 37.28, 38.49, 39.47},  // 1 months
        {36.92, 37.91, 39.13, 40.34, 41.33},  // 2 months
        {38.29, 39.29, 40.51, 41.74, 42.74},  // 3 months
        {39.39, 40.39, 41.63, 42.87, 43.88},  // 4 months
        {40.29, 41.31, 42.56, 43.81, 44.83},  // 5 months
        {41.03, 42.07, 43.33, 44.60, 45.63},  // 6 months
        {41.66, 42.70, 43.98, 45.26, 46.30},  // 7 months
        {42.19, 43.24, 44.53, 45.82, 46.87},  // 8 months
        {42.64, 43.70, 45.00, 46.30, 47.36},  // 9 months
        {43.02, 44.09, 45.41, 46.72, 47.79},  // 10 months
        {43.36, 44.43, 45.76, 47.08, 48.16},  // 11 months
        {43.65, 44.73, 46.07, 47.40, 48.48},  // 12 months
        {43.91, 45.00, 46.34, 47.68, 48.77},  // 13 months
        {44.14, 45.24, 46.58, 47.93, 49.03},  // 14 months
        {44.35, 45.45, 46.81, 48.16, 49.26},  // 15 months
        {44.54, 45.65, 47.01, 48.37, 49.48},  // 16 months
        {44.71, 45.83, 47.20, 48.56, 49.68},  // 17 months
        {44.88, 46.00, 47.37, 48.75, 49.87},  // 18 months
        {45.03, 46.15, 47.54, 48.92, 50.04},  // 19 months
        {45.17, 46.30, 47.69, 49.08, 50.21},  // 20 months
        {45.31, 46.45, 47.84, 49.23, 50.37},  // 21 months
        {45.44, 46.58, 47.98, 49.38, 50.52},  // 22 months
        {45.57, 46.72, 48.12, 49.52, 50.67},  // 23 months
        {45.69, 46.84, 48.25, 49.66, 50.81},  // 24 months
    },
};

const char* who_band_name(WhoBand band) {
  switch (band) {
    case WhoBand::kBelowP3: return "below the 3rd centile";
    case WhoBand::kP3ToP97: return "3rd-97th centile";
    case WhoBand::kAboveP97: return "above the 97th centile";
    case WhoBand::kUnknown: break;
  }
  return "unknown";
}

WhoComparison compare_with_who(double head_circumference_cm, int age_months, bool male) {
  const double* row = kWhoHeadCircumferenceCm[male ? 1 : 0][age_months - 1];
  WhoComparison out;
  out.p3_cm = row[0];
  out.p50_cm = row[2];
  out.p97_cm = row[4];
  out.code = head_circumference_cm < row[0]   ? WhoBand::kBelowP3
             : head_circumference_cm > row[4] ? WhoBand::kAboveP97
                                              : WhoBand::kP3ToP97;
  out.band = who_band_name(out.code);
  return out;
}

WhoComparison who_band_for(double head_circumference_cm, int age_months, WhoSex sex) {
  if (age_months < 1 || age_months > kWhoMonths || sex == WhoSex::kUnknown ||
      !std::isfinite(head_circumference_cm)) {
    WhoComparison unknown;
    unknown.band = who_band_name(WhoBand::kUnknown);
    return unknown;
  }
  return compare_with_who(head_circumference_cm, age_months, sex == WhoSex::kMale);
}

}  // namespace ssm::cranio
