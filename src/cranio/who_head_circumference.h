// The WHO 2006 head circumference-for-age centile table (cm), embedded (see the .cpp for the source).
#pragma once

namespace ssm::cranio {

inline constexpr int kWhoMonths = 24;  // rows: months 1..24
// Centiles of the columns: 3rd, 15th, 50th, 85th, 97th.
inline constexpr double kWhoCentiles[5] = {3, 15, 50, 85, 97};
extern const double kWhoHeadCircumferenceCm[2][24][5];  // [sex: 0 female, 1 male][month-1][centile]

}  // namespace ssm::cranio
