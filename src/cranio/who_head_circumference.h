// The WHO 2006 head circumference-for-age centile table (cm), embedded (see the .cpp for the
// source).
#pragma once

namespace ssm::cranio {

inline constexpr int kWhoMonths = 24;  // rows: months 1..24
// Centiles of the columns: 3rd, 15th, 50th, 85th, 97th.
inline constexpr double kWhoCentiles[5] = {3, 15, 50, 85, 97};
extern const double kWhoHeadCircumferenceCm[2][24][5];  // [sex: 0 female, 1 male][month-1][centile]

// A head circumference at the skin (cm) against the table's row for an age and sex.
struct WhoComparison {
  double p3_cm = 0, p50_cm = 0, p97_cm = 0;
  const char* band = "";  // "below the 3rd centile", "3rd-97th centile", "above the 97th centile"
};
// age_months in [1, kWhoMonths]; male false: the girls' table.
WhoComparison compare_with_who(double head_circumference_cm, int age_months, bool male);

}  // namespace ssm::cranio
