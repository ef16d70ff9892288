// The default F0 tracker: normalised cross-correlation (NCCF) candidates per frame and a
// Viterbi search over them for continuity and the voicing decision (after Talkin's RAPT,
// re-designed and re-tuned here; see docs/features.md for the evidence behind each choice).
//
// Stages, in order (input: 16 kHz samples; output: F0 per 10 ms frame, 0 when unvoiced):
//   1. DC blocking (one-pole high-pass, ~13 Hz) so offsets and hum do not look periodic.
//   2. Low-pass and decimation to 8 kHz for the candidate search (F0 <= 1 kHz needs no more).
//   3. Per frame, NCCF phi(tau) = sum a b / sqrt(sum a^2 sum b^2) of two windows tau apart,
//      centred on the frame centre, for lags 8 kHz / f0_max_hz .. 8 kHz / f0_min_hz; its local
//      maxima above candidate_threshold * (frame maximum) are the candidates (at most
//      max_candidates, strongest first).
//   4. Each candidate is refined at 16 kHz (NCCF at +-2 lags around it, parabolic vertex).
//   5. Viterbi over {unvoiced, candidates} per frame. Local costs: voiced
//      1 - phi (1 - lag_weight * lag / max_lag) (a slight preference for short lags against
//      sub-harmonics); unvoiced voicing_bias + max phi, plus energy_weight times how far the
//      frame's energy is below the utterance's loud frames (quiet frames are rarely voiced).
//      Transition costs: voiced -> voiced frequency_weight * |ln(f1 / f0)| (octave jumps cost
//      ln 2 times the weight), voiced <-> unvoiced transition_cost.
#pragma once

#include <span>
#include <vector>

#include "synth/features/framing.h"

namespace headwarp::features {

struct NccfPitchOptions {
  bool dc_block = true;  // stage 1 (off when the caller has done it)
  double f0_min_hz = 50.0;
  double f0_max_hz = 500.0;
  double window_s = 0.010;             // NCCF correlation window
  int max_candidates = 6;              // voiced candidates kept per frame
  double candidate_threshold = 0.3;    // relative to the frame's highest NCCF peak
  double min_candidate_nccf = 0.25;    // absolute floor for a candidate
  double lag_weight = 0.3;             // bias against long lags (sub-harmonics)
  double frequency_weight = 2.0;       // cost per unit |ln f ratio| between frames
  double transition_cost = 0.5;        // voiced <-> unvoiced, where the energy is steady
  double transition_floor = 1.0;       // fraction of it left where the energy changes a lot
  double transition_change_db = 10.0;  // energy change (dB / 30 ms) that makes it cheap
  double voicing_bias = 0.1;           // added to the unvoiced local cost
  double energy_weight = 1.0;          // unvoiced preference per energy_range_db below loud
  double energy_range_db = 30.0;
  int extend_frames = 1;          // run-edge extension (stage 6), frames per edge
  double extend_nccf = 0.5;       // minimum NCCF of an extending candidate
  double extend_tolerance = 0.1;  // max |ln f ratio| to the run's edge F0
};

struct NccfPitch {
  std::vector<double> f0_hz;        // 0 when unvoiced
  std::vector<double> periodicity;  // highest NCCF peak in the frame, [0, 1]
};

NccfPitch TrackPitchNccf(std::span<const float> samples, const FrameGeometry& geometry,
                         const NccfPitchOptions& options);
// The same, consuming `samples` (left empty): they are freed once the tracker's padded
// copy is made, before its 8 kHz copy and candidate lattice exist (memory for long inputs).
NccfPitch TrackPitchNccf(std::vector<float>&& samples, const FrameGeometry& geometry,
                         const NccfPitchOptions& options);

}  // namespace headwarp::features
