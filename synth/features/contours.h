// Contour operations on per-frame feature channels (100 Hz): the openSMILE definitions the
// paper's features rest on (docs/references.md §2), written from their descriptions.
//
//   LogEnergy      E = ln(sum x^2 / N) on the unwindowed frame, floored at 8.674676e-19
//   Loudness       L = (I / 1e-6)^0.3, I = sum w x^2 / sum w with a Hamming window w
//   HtkDelta       d_t = sum_{k=1..W} k (c_{t+k} - c_{t-k}) / (2 sum k^2), edges replicated
//   MovingAverage  centred moving average over an odd number of frames, window shrunk at the
//                  edges (the mean of the frames that exist)
//   MovingAverageNonZero  the same over the non-zero frames only; zero frames stay zero
//                  (openSMILE's noZeroSma, used for F0 so unvoiced frames are not averaged in)
//   InterpolateLogF0      ln F0 on voiced frames, linear in ln F0 across unvoiced gaps, held
//                  constant before the first and after the last voiced frame
#pragma once

#include <span>
#include <vector>

namespace headwarp::features {

inline constexpr double kLogEnergyFloorPower = 8.674676e-19;  // openSMILE's energy floor
inline constexpr double kLoudnessReferencePower = 1e-6;

double LogEnergy(std::span<const float> frame);
// `hamming` holds the window (same length as the frame); `hamming_sum` its sum.
double Loudness(std::span<const float> frame, std::span<const double> hamming, double hamming_sum);

std::vector<double> HammingWindow(int length);  // 0.54 - 0.46 cos(2 pi n / (N - 1))

std::vector<double> HtkDelta(std::span<const double> c, int window = 2);
std::vector<double> MovingAverage(std::span<const double> c, int frames);
std::vector<double> MovingAverageNonZero(std::span<const double> c, int frames);

// Returns false (and fills with ln(fallback_f0_hz)) when no frame is voiced (f0_hz > 0).
bool InterpolateLogF0(std::span<const double> f0_hz, double fallback_f0_hz,
                      std::vector<double>* log_f0);

}  // namespace headwarp::features
