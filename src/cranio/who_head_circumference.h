// The WHO 2006 head circumference-for-age centile table (cm), embedded (see the .cpp for the
// source), and the band of a head circumference in it. Kernel code: a static table, no memory.
#pragma once

namespace ssm::cranio {

inline constexpr int kWhoMonths = 24;  // rows: months 1..24
// Centiles of the columns: 3rd, 15th, 50th, 85th, 97th.
inline constexpr double kWhoCentiles[5] = {3, 15, 50, 85, 97};
extern const double kWhoHeadCircumferenceCm[2][24][5];  // [sex: 0 female, 1 male][month-1][centile]

// The bands; the numbers are the C ABI's SSM_WHO_BAND_* (append-only).
enum class WhoBand : int { kUnknown = 0, kBelowP3 = 1, kP3ToP97 = 2, kAboveP97 = 3 };
// "unknown", "below the 3rd centile", "3rd-97th centile", "above the 97th centile".
const char* who_band_name(WhoBand band);

// A head circumference at the skin (cm) against the table's row for an age and sex.
struct WhoComparison {
  double p3_cm = 0, p50_cm = 0, p97_cm = 0;
  WhoBand code = WhoBand::kUnknown;
  const char* band = "";  // who_band_name(code)
};
// age_months in [1, kWhoMonths]; male false: the girls' table.
WhoComparison compare_with_who(double head_circumference_cm, int age_months, bool male);

// The sexes of the comparison; the numbers are the C ABI's SSM_SEX_*.
enum class WhoSex : int { kUnknown = 0, kFemale = 1, kMale = 2 };
// The comparison when the table has a row for the age and sex; otherwise (age outside
// [1, kWhoMonths], sex unknown, a circumference that is not finite) code kUnknown, centiles 0.
WhoComparison who_band_for(double head_circumference_cm, int age_months, WhoSex sex);

}  // namespace ssm::cranio
