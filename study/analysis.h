// Analysis of A/B answers against the hidden key.
//
//   answers CSV files (the test page's export) + key.json -> AnalysisResult -> CSV/JSON
//
// Stages, in order:
//  1. ReadAnswers + MatchAnswers: every row must name a trial of the key, for the participant
//     the key gives it to, with an answer the study allows ("left", "right", "equal" only when
//     allowed), the videos the key shows (when the file has video columns), and at most once.
//     Rows that do not match are rejected together, each named by file and line.
//  2. Attention checks (attn_check_<n>): a participant failing more than
//     `max_failed_attention_checks` is excluded from everything below (and listed).
//  3. Per unordered pairing (a before b in the key's system order): wins of a, wins of b and
//     ties. Ties ("equal") are excluded from the proportion, the exact two-sided binomial test
//     against 0.5 and the Wilson 95 % interval (the sign-test convention), and reported.
//  4. Per-participant bootstrap: participants resampled with replacement, the pooled
//     proportion recomputed; the 2.5 / 97.5 % percentiles allow for answers of one person
//     being correlated, which the binomial interval ignores.
//  5. Side bias: proportion of non-tie answers that chose the left video (binomial, Wilson).
//  6. Bradley–Terry strengths over all systems when there are more than two (a tie counts
//     half a win each).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"
#include "study/plan.h"
#include "study/stats.h"

namespace headwarp::study {

struct Answer {
  std::string participant;
  std::string trial_id;
  std::string answer;                          // "left", "right" or "equal"
  std::string left_video, right_video, video;  // as exported; empty when absent
  std::string where;                           // "answers.csv:7", for messages
};

// Reads the page's CSV export(s): columns participant, trial_id, answer are required.
Result<std::vector<Answer>> ReadAnswers(const std::vector<std::filesystem::path>& files);

struct AnalysisOptions {
  int bootstrap_samples = 2000;
  uint64_t seed = 1;                     // bootstrap resampling
  int max_failed_attention_checks = -1;  // < 0: the key's value
};

struct PairingResult {
  std::string system_a, system_b;  // a before b in the key's system order
  std::string label_a, label_b;
  int wins_a = 0, wins_b = 0, ties = 0;
  int a_on_left = 0;        // trials with a shown on the left (side balance of the data)
  double proportion_a = 0;  // wins_a / (wins_a + wins_b); NaN when both are 0
  double p_value = 1;       // exact two-sided binomial, ties excluded
  Interval wilson;          // for proportion_a
  Interval bootstrap;       // per-participant percentile bootstrap for proportion_a
};

struct SideBias {
  int left = 0, right = 0, ties = 0;
  double proportion_left = 0;
  double p_value = 1;
  Interval wilson;
};

struct ParticipantSummary {
  std::string id;
  int answers = 0;  // comparisons answered (attention checks excluded)
  int attention_checks = 0;
  int attention_failed = 0;
  int missing = 0;  // trials in the key without an answer
  bool excluded = false;
};

struct AnalysisResult {
  std::string study;
  std::vector<SystemSpec> systems;
  std::vector<PairingResult> pairings;
  SideBias side_bias;
  std::vector<ParticipantSummary> participants;
  int included_participants = 0;
  int judgements = 0;  // non-tie answers used in pairings
  bool have_bradley_terry = false;
  BradleyTerryFit bradley_terry;
  std::string tie_policy;
  int bootstrap_samples = 0;
};

Result<AnalysisResult> Analyze(const StudyKey& key, const std::vector<Answer>& answers,
                               const AnalysisOptions& options);

// pairings.csv, participants.csv, bradley_terry.csv (more than two systems), summary.json.
Status WriteAnalysis(const AnalysisResult& result, const std::filesystem::path& dir);
std::string PairingsCsv(const AnalysisResult& result);
std::string SummaryJson(const AnalysisResult& result);

}  // namespace headwarp::study
