// The colour scale of the CLI's distance and uncertainty outputs.
#pragma once

#include <cstdint>

namespace ssmkit {

// Blue (0) -> cyan -> yellow -> red (max): a simple perceptually ordered ramp.
inline void colour_map(float t, uint8_t rgb[3]) {
  static const float stops[4][3] = {
      {0.19f, 0.31f, 0.85f}, {0.25f, 0.80f, 0.85f}, {0.98f, 0.85f, 0.25f}, {0.85f, 0.16f, 0.13f}};
  t = t < 0 ? 0 : (t > 1 ? 1 : t);
  const float scaled = t * 3;
  const int i = scaled >= 3 ? 2 : static_cast<int>(scaled);
  const float f = scaled - static_cast<float>(i);
  for (int k = 0; k < 3; ++k) {
    rgb[k] =
        static_cast<uint8_t>(255.0f * (stops[i][k] + f * (stops[i + 1][k] - stops[i][k])) + 0.5f);
  }
}

}  // namespace ssmkit
