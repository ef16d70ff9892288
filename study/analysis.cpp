#include "study/analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/limits.h"
#include "core/log.h"
#include "core/random.h"

namespace headwarp::study {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

Result<std::vector<Answer>> ReadAnswers(const std::vector<fs::path>& files) {
  std::vector<Answer> answers;
  if (files.empty()) return InvalidInput("", "no answer files given");
  for (const auto& file : files) {
    HW_ASSIGN_OR_RETURN(const CsvTable table, ReadCsv(file));
    HW_ASSIGN_OR_RETURN(const int c_participant, table.RequireColumn("participant"));
    HW_ASSIGN_OR_RETURN(const int c_trial, table.RequireColumn("trial_id"));
    HW_ASSIGN_OR_RETURN(const int c_answer, table.RequireColumn("answer"));
    const int c_left = table.Column("left_video");
    const int c_right = table.Column("right_video");
    const int c_video = table.Column("video");
    for (size_t r = 0; r < table.rows.size(); ++r) {
      const auto& row = table.rows[r];
      const std::string where = file.string() + ":" + std::to_string(table.line_numbers[r]);
      if (row.size() != table.header.size()) {
        return InvalidInput(where, "has " + std::to_string(row.size()) + " fields, the header " +
                                       std::to_string(table.header.size()));
      }
      auto field = [&](int c) { return c < 0 ? std::string() : row[static_cast<size_t>(c)]; };
      Answer a;
      a.participant = field(c_participant);
      a.trial_id = field(c_trial);
      a.answer = field(c_answer);
      a.left_video = field(c_left);
      a.right_video = field(c_right);
      a.video = field(c_video);
      a.where = where;
      answers.push_back(std::move(a));
    }
  }
  return answers;
}

namespace {

std::string Basename(const std::string& s) {
  const size_t slash = s.find_last_of('/');
  return slash == std::string::npos ? s : s.substr(slash + 1);
}

int CountPercentile(std::vector<double>& v, double q, double& out) {
  if (v.empty()) {
    out = std::numeric_limits<double>::quiet_NaN();
    return 0;
  }
  std::sort(v.begin(), v.end());
  // Linear interpolation between order statistics (type 7, numpy's default).
  const double h = (static_cast<double>(v.size()) - 1) * q;
  const size_t lo = static_cast<size_t>(std::floor(h));
  const size_t hi = std::min(v.size() - 1, lo + 1);
  out = v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
  return 1;
}

}  // namespace

Result<AnalysisResult> Analyze(const StudyKey& key, const std::vector<Answer>& answers,
                               const AnalysisOptions& options) {
  if (options.bootstrap_samples < 0) return InvalidInput("", "bootstrap_samples must be >= 0");
  HW_RETURN_IF_ERROR(
      CheckCap("", "bootstrap_samples", options.bootstrap_samples, limits::kMaxBootstrapSamples));
  std::map<std::string, const Trial*> by_id;
  for (const auto& t : key.trials) by_id[t.trial_id] = &t;
  std::map<std::string, int> system_index;
  for (size_t i = 0; i < key.systems.size(); ++i) {
    system_index[key.systems[i].id] = static_cast<int>(i);
  }

  // Stage 1: match every row; collect all problems so one run names every bad row.
  std::vector<std::string> problems;
  std::map<std::string, std::string> answered_at;  // trial -> where
  std::vector<std::pair<const Trial*, const Answer*>> matched;
  for (const auto& a : answers) {
    auto it = by_id.find(a.trial_id);
    if (it == by_id.end()) {
      problems.push_back(a.where + ": trial '" + a.trial_id + "' is not in the key");
      continue;
    }
    const Trial& t = *it->second;
    if (a.participant != t.participant) {
      problems.push_back(a.where + ": trial '" + a.trial_id + "' belongs to participant " +
                         t.participant + ", not " + a.participant);
      continue;
    }
    if (a.answer != "left" && a.answer != "right" && a.answer != "equal") {
      problems.push_back(a.where + ": answer '" + a.answer + "' is not one of left, right, equal");
      continue;
    }
    if (a.answer == "equal" && !key.allow_equal) {
      problems.push_back(a.where + ": answer 'equal', but this study does not allow ties");
      continue;
    }
    if ((!a.left_video.empty() && Basename(a.left_video) != t.left_video) ||
        (!a.right_video.empty() && Basename(a.right_video) != t.right_video) ||
        (!a.video.empty() && Basename(a.video) != t.video)) {
      problems.push_back(a.where + ": trial '" + a.trial_id +
                         "' showed other videos than the key says (answers from another plan?)");
      continue;
    }
    auto [prev, inserted] = answered_at.emplace(a.trial_id, a.where);
    if (!inserted) {
      problems.push_back(a.where + ": trial '" + a.trial_id + "' was already answered at " +
                         prev->second);
      continue;
    }
    matched.emplace_back(&t, &a);
  }
  if (!problems.empty()) {
    std::string msg = std::to_string(problems.size()) + " answer row(s) do not match the key:";
    for (size_t i = 0; i < problems.size() && i < 20; ++i) msg += "\n  " + problems[i];
    if (problems.size() > 20)
      msg += "\n  ... and " + std::to_string(problems.size() - 20) + " more";
    return InvalidInput("", msg, "check that the answers and the key come from the same plan");
  }
  if (matched.empty()) return InvalidInput("", "the answer files hold no answers");

  AnalysisResult res;
  res.study = key.study;
  res.systems = key.systems;
  res.bootstrap_samples = options.bootstrap_samples;
  res.tie_policy =
      "ties ('equal') are excluded from proportions, binomial tests and intervals and "
      "reported separately; Bradley-Terry counts a tie as half a win for each system";
  const int max_failed = options.max_failed_attention_checks >= 0
                             ? options.max_failed_attention_checks
                             : key.max_failed_attention_checks;

  // Stage 2: participants and attention checks.
  std::map<std::string, ParticipantSummary> parts;
  std::map<std::string, int> trials_in_key;
  for (const auto& t : key.trials) ++trials_in_key[t.participant];
  for (const auto& [t, a] : matched) {
    auto& p = parts[t->participant];
    p.id = t->participant;
    if (!t->attention_check.empty()) {
      ++p.attention_checks;
      if (a->answer != t->expected_answer) ++p.attention_failed;
    } else {
      ++p.answers;
    }
  }
  for (auto& [id, p] : parts) {
    p.missing = trials_in_key[id] - p.answers - p.attention_checks;
    p.excluded = p.attention_failed > max_failed;
    if (p.missing > 0) {
      LogWarning("participant " + id + " left " + std::to_string(p.missing) +
                 " trial(s) unanswered; their answers are used");
    }
    if (!p.excluded) ++res.included_participants;
    res.participants.push_back(p);
  }

  // Stage 3: counts per pairing and per participant (for the bootstrap).
  const size_t m = key.systems.size();
  std::map<std::pair<int, int>, size_t> pairing_index;
  std::vector<std::string> included;
  for (const auto& p : res.participants) {
    if (!p.excluded) included.push_back(p.id);
  }
  std::map<std::string, size_t> included_index;
  for (size_t i = 0; i < included.size(); ++i) included_index[included[i]] = i;
  // per_participant[pairing][participant] = {wins_a, wins_b}
  std::vector<std::vector<std::pair<int, int>>> per_participant;
  std::vector<std::vector<double>> bt_wins(m, std::vector<double>(m, 0.0));
  for (const auto& [t, a] : matched) {
    if (!t->attention_check.empty()) continue;
    const auto pit = included_index.find(t->participant);
    if (pit == included_index.end()) continue;
    const auto li = system_index.find(t->left_system);
    const auto ri = system_index.find(t->right_system);
    if (li == system_index.end() || ri == system_index.end()) {
      return InvalidInput("", "the key's trial " + t->trial_id + " names a system not in its list");
    }
    const int l = li->second, r = ri->second;
    if (l == r) continue;  // a system against itself carries no preference
    const int sa = std::min(l, r), sb = std::max(l, r);
    auto [pi, fresh] = pairing_index.emplace(std::make_pair(sa, sb), res.pairings.size());
    if (fresh) {
      PairingResult pr;
      pr.system_a = key.systems[static_cast<size_t>(sa)].id;
      pr.system_b = key.systems[static_cast<size_t>(sb)].id;
      pr.label_a = key.systems[static_cast<size_t>(sa)].label;
      pr.label_b = key.systems[static_cast<size_t>(sb)].label;
      res.pairings.push_back(pr);
      per_participant.emplace_back(included.size(), std::make_pair(0, 0));
    }
    PairingResult& pr = res.pairings[pi->second];
    auto& pp = per_participant[pi->second][pit->second];
    if (l == sa) ++pr.a_on_left;
    if (a->answer == "equal") {
      ++pr.ties;
      ++res.side_bias.ties;
      bt_wins[static_cast<size_t>(l)][static_cast<size_t>(r)] += 0.5;
      bt_wins[static_cast<size_t>(r)][static_cast<size_t>(l)] += 0.5;
      continue;
    }
    const int winner = a->answer == "left" ? l : r;
    const int loser = a->answer == "left" ? r : l;
    a->answer == "left" ? ++res.side_bias.left : ++res.side_bias.right;
    bt_wins[static_cast<size_t>(winner)][static_cast<size_t>(loser)] += 1;
    if (winner == sa) {
      ++pr.wins_a;
      ++pp.first;
    } else {
      ++pr.wins_b;
      ++pp.second;
    }
  }
  // Report pairings in the key's system order.
  std::vector<size_t> order(res.pairings.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto sys_pos = [&](const PairingResult& p) {
    return std::make_pair(system_index[p.system_a], system_index[p.system_b]);
  };
  std::sort(order.begin(), order.end(), [&](size_t x, size_t y) {
    return sys_pos(res.pairings[x]) < sys_pos(res.pairings[y]);
  });

  std::vector<PairingResult> sorted;
  for (const size_t idx : order) {
    PairingResult pr = res.pairings[idx];
    const int n = pr.wins_a + pr.wins_b;
    res.judgements += n;
    pr.proportion_a =
        n > 0 ? static_cast<double>(pr.wins_a) / n : std::numeric_limits<double>::quiet_NaN();
    pr.p_value = BinomialTwoSidedP(pr.wins_a, n);
    pr.wilson = WilsonInterval(pr.wins_a, n);
    // Stage 4: resample participants. Every pairing uses the same stream position per
    // pairing so results do not depend on how many pairings there are before it.
    SplitMixRng local(DeriveSeed(options.seed, "bootstrap/" + pr.system_a + "/" + pr.system_b));
    std::vector<double> props;
    const auto& pp = per_participant[idx];
    for (int b = 0; b < options.bootstrap_samples && !pp.empty(); ++b) {
      int wa = 0, wb = 0;
      for (size_t i = 0; i < pp.size(); ++i) {
        const auto& draw = pp[static_cast<size_t>(local.Below(pp.size()))];
        wa += draw.first;
        wb += draw.second;
      }
      if (wa + wb > 0) props.push_back(static_cast<double>(wa) / (wa + wb));
    }
    CountPercentile(props, 0.025, pr.bootstrap.lo);
    CountPercentile(props, 0.975, pr.bootstrap.hi);
    sorted.push_back(pr);
  }
  res.pairings = std::move(sorted);

  // Stage 5: side bias.
  SideBias& sb = res.side_bias;
  const int ns = sb.left + sb.right;
  sb.proportion_left =
      ns > 0 ? static_cast<double>(sb.left) / ns : std::numeric_limits<double>::quiet_NaN();
  sb.p_value = BinomialTwoSidedP(sb.left, ns);
  sb.wilson = WilsonInterval(sb.left, ns);

  // Stage 6.
  if (m > 2) {
    res.have_bradley_terry = true;
    res.bradley_terry = BradleyTerry(bt_wins);
    if (res.bradley_terry.regularised) {
      LogWarning(
          "Bradley-Terry: a system won or lost every comparison; 0.5 pseudo-wins were "
          "added each way to every compared pair so the strengths stay finite");
    }
  }
  return res;
}

namespace {
std::string Num(double v) { return std::isnan(v) ? "" : FormatDouble(v); }
ojson JNum(double v) { return std::isnan(v) ? ojson(nullptr) : ojson(v); }
}  // namespace

std::string PairingsCsv(const AnalysisResult& r) {
  std::string s =
      "system_a,system_b,label_a,label_b,wins_a,wins_b,ties,n,proportion_a,p_value,wilson_lo,"
      "wilson_hi,bootstrap_lo,bootstrap_hi,a_on_left\n";
  for (const auto& p : r.pairings) {
    s += CsvField(p.system_a) + "," + CsvField(p.system_b) + "," + CsvField(p.label_a) + "," +
         CsvField(p.label_b) + "," + std::to_string(p.wins_a) + "," + std::to_string(p.wins_b) +
         "," + std::to_string(p.ties) + "," + std::to_string(p.wins_a + p.wins_b) + "," +
         Num(p.proportion_a) + "," + Num(p.p_value) + "," + Num(p.wilson.lo) + "," +
         Num(p.wilson.hi) + "," + Num(p.bootstrap.lo) + "," + Num(p.bootstrap.hi) + "," +
         std::to_string(p.a_on_left) + "\n";
  }
  return s;
}

std::string SummaryJson(const AnalysisResult& r) {
  ojson j;
  j["format"] = "headwarp-study-analysis";
  j["version"] = 1;
  j["study"] = r.study;
  j["tie_policy"] = r.tie_policy;
  j["test"] =
      "exact two-sided binomial test against 0.5; Wilson 95 % score interval; "
      "per-participant percentile bootstrap";
  j["bootstrap_samples"] = r.bootstrap_samples;
  j["included_participants"] = r.included_participants;
  j["judgements"] = r.judgements;
  ojson systems = ojson::array();
  for (size_t i = 0; i < r.systems.size(); ++i) {
    ojson s = {{"id", r.systems[i].id}, {"label", r.systems[i].label}};
    if (r.have_bradley_terry) {
      s["bradley_terry_strength"] = r.bradley_terry.strength[i];
      s["bradley_terry_log_strength"] = r.bradley_terry.log_strength[i];
    }
    systems.push_back(s);
  }
  j["systems"] = systems;
  if (r.have_bradley_terry) {
    j["bradley_terry"] = {{"iterations", r.bradley_terry.iterations},
                          {"converged", r.bradley_terry.converged},
                          {"regularised", r.bradley_terry.regularised}};
  }
  ojson pairings = ojson::array();
  for (const auto& p : r.pairings) {
    pairings.push_back({{"system_a", p.system_a},
                        {"system_b", p.system_b},
                        {"label_a", p.label_a},
                        {"label_b", p.label_b},
                        {"wins_a", p.wins_a},
                        {"wins_b", p.wins_b},
                        {"ties", p.ties},
                        {"proportion_a", JNum(p.proportion_a)},
                        {"p_value", p.p_value},
                        {"wilson_95", {p.wilson.lo, p.wilson.hi}},
                        {"bootstrap_95", {JNum(p.bootstrap.lo), JNum(p.bootstrap.hi)}},
                        {"a_on_left", p.a_on_left}});
  }
  j["pairings"] = pairings;
  const auto& sb = r.side_bias;
  j["side_bias"] = {{"left", sb.left},       {"right", sb.right},
                    {"ties", sb.ties},       {"proportion_left", JNum(sb.proportion_left)},
                    {"p_value", sb.p_value}, {"wilson_95", {sb.wilson.lo, sb.wilson.hi}}};
  ojson parts = ojson::array();
  for (const auto& p : r.participants) {
    parts.push_back({{"id", p.id},
                     {"answers", p.answers},
                     {"attention_checks", p.attention_checks},
                     {"attention_failed", p.attention_failed},
                     {"missing", p.missing},
                     {"excluded", p.excluded}});
  }
  j["participants"] = parts;
  return j.dump(1) + "\n";
}

Status WriteAnalysis(const AnalysisResult& r, const fs::path& dir) {
  std::string parts = "participant,answers,attention_checks,attention_failed,missing,excluded\n";
  for (const auto& p : r.participants) {
    parts += p.id + "," + std::to_string(p.answers) + "," + std::to_string(p.attention_checks) +
             "," + std::to_string(p.attention_failed) + "," + std::to_string(p.missing) + "," +
             (p.excluded ? "1" : "0") + "\n";
  }
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "pairings.csv", PairingsCsv(r)));
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "participants.csv", parts));
  if (r.have_bradley_terry) {
    std::string bt = "system,label,strength,log_strength\n";
    for (size_t i = 0; i < r.systems.size(); ++i) {
      bt += CsvField(r.systems[i].id) + "," + CsvField(r.systems[i].label) + "," +
            FormatDouble(r.bradley_terry.strength[i]) + "," +
            FormatDouble(r.bradley_terry.log_strength[i]) + "\n";
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "bradley_terry.csv", bt));
  }
  return WriteFileAtomic(dir / "summary.json", SummaryJson(r));
}

}  // namespace headwarp::study
