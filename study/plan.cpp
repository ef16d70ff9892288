#include "study/plan.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <set>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/random.h"
#include "core/resources.h"
#include "study/page_assets.h"

namespace headwarp::study {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {

struct Item {
  int story = 0;
  int segment = 0;
};

struct Condition {
  int left = 0;  // system indices
  int right = 0;
};

// Items interleaved by story: s1a s2a s3a s1b s2b ..., so a window of consecutive items
// visits different stories (each participant sees each story once where possible).
std::vector<Item> InterleavedItems(const StudySpec& spec) {
  std::vector<Item> items;
  size_t most = 0;
  for (const auto& st : spec.stories) most = std::max(most, st.segment_starts_s.size());
  for (size_t r = 0; r < most; ++r) {
    for (size_t s = 0; s < spec.stories.size(); ++s) {
      if (r < spec.stories[s].segment_starts_s.size()) {
        items.push_back({static_cast<int>(s), static_cast<int>(r)});
      }
    }
  }
  return items;
}

int SystemIndex(const StudySpec& spec, const std::string& id) {
  for (size_t i = 0; i < spec.systems.size(); ++i) {
    if (spec.systems[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

// Design "paper": the extra pair (a, b) k+1 times, (a, c) and (b, c) k times each. Each
// pairing shows floor(count/2) times in each order; the odd one left over is oriented to keep
// every system's left and right counts within one of each other for this participant, and
// the next participant gets the mirror image, so each pair of participants is exactly balanced.
std::vector<Condition> PaperConditions(const StudySpec& spec, int participant) {
  const int a = SystemIndex(spec, spec.paper_extra_pair[0]);
  const int b = SystemIndex(spec, spec.paper_extra_pair[1]);
  const int c = 3 - a - b;
  const int k = (spec.comparisons_per_participant - 1) / 3;
  const std::vector<std::pair<Condition, int>> pairs = {{{a, b}, k + 1}, {{a, c}, k}, {{b, c}, k}};
  std::vector<Condition> out;
  std::vector<int> left(3, 0), right(3, 0);
  for (const auto& [pair, count] : pairs) {
    for (int i = 0; i < count / 2; ++i) {
      out.push_back({pair.left, pair.right});
      out.push_back({pair.right, pair.left});
      ++left[pair.left], ++right[pair.right], ++left[pair.right], ++right[pair.left];
    }
  }
  const bool mirror = participant % 2 == 1;
  for (const auto& [pair, count] : pairs) {
    if (count % 2 == 0) continue;
    // Score of putting pair.left on the left: how much it reduces the imbalance.
    const int keep = (left[pair.left] - right[pair.left]) + (right[pair.right] - left[pair.right]);
    Condition cnd = keep <= 0 ? pair : Condition{pair.right, pair.left};
    ++left[cnd.left], ++right[cnd.right];
    if (mirror) std::swap(cnd.left, cnd.right);
    out.push_back(cnd);
  }
  // Rotate so the item sequence meets different conditions for different participants.
  std::rotate(out.begin(), out.begin() + (participant % static_cast<int>(out.size())), out.end());
  return out;
}

// Design "all_pairs": all m(m-1) ordered pairings; the first half is a (near-)regular
// tournament orientation (each system left about as often as right), the second half the same
// pairs reversed, so any window of consecutive conditions is close to balanced.
std::vector<Condition> AllOrderedConditions(int m) {
  std::vector<Condition> first;
  for (int i = 0; i < m; ++i) {
    for (int j = i + 1; j < m; ++j) {
      const int d = j - i;
      const bool i_left = 2 * d < m || (2 * d == m && i < m / 2);
      first.push_back(i_left ? Condition{i, j} : Condition{j, i});
    }
  }
  std::vector<Condition> all = first;
  for (const auto& c : first) all.push_back({c.right, c.left});
  return all;
}

std::string OpaqueId(char prefix, const StudySpec& spec, const std::string& content) {
  return std::string(1, prefix) +
         Sha256Hex(std::to_string(spec.seed) + "|" + spec.name + "|" + content).substr(0, 12);
}

std::string ParticipantId(int p, int total) {
  const int width = std::max<int>(2, static_cast<int>(std::to_string(total).size()));
  std::string n = std::to_string(p + 1);
  return "P" + std::string(static_cast<size_t>(width) - n.size(), '0') + n;
}

class JobTable {
 public:
  // `motion_sha256`: the SHA-256 of every motion file of the study, by path.
  JobTable(const StudySpec& spec, std::map<fs::path, std::string> motion_sha256)
      : spec_(spec), motion_sha256_(std::move(motion_sha256)) {}

  // The job for this content, created on first use; returns its video file name.
  std::string Video(const Item& item, const std::string& left, const std::string& right,
                    const std::string& overlay) {
    const auto& story = spec_.stories[static_cast<size_t>(item.story)];
    const std::string key =
        story.id + "|" + std::to_string(item.segment) + "|" + left + "|" + right + "|" + overlay;
    auto it = by_key_.find(key);
    if (it != by_key_.end()) return jobs_[it->second].id + ".mp4";
    StimulusJob job;
    job.id = OpaqueId('v', spec_, "video|" + key);
    job.story_id = story.id;
    job.audio_path = story.audio;
    job.mocap_path = story.mocap;
    job.start_s = story.segment_starts_s[static_cast<size_t>(item.segment)];
    job.duration_s = spec_.segment_duration_s;
    job.left_system = left;
    job.right_system = right;
    const auto render_side = [&](const std::string& id, std::string& source, fs::path& model,
                                 std::string& model_sha256, fs::path& motion,
                                 std::string& motion_sha256) {
      if (id.empty()) return;
      const SystemSpec& sys = spec_.systems[static_cast<size_t>(SystemIndex(spec_, id))];
      source = std::string(SourceName(sys.source));
      model = sys.model;
      model_sha256 = sys.model_sha256;
      if (sys.source == SystemSource::kNatural) motion = story.mocap;
      if (sys.source == SystemSource::kFiles) motion = story.motion.at(sys.id);
      if (!motion.empty()) motion_sha256 = motion_sha256_.at(motion);
    };
    render_side(left, job.left_source, job.left_model, job.left_model_sha256, job.left_motion,
                job.left_motion_sha256);
    render_side(right, job.right_source, job.right_model, job.right_model_sha256, job.right_motion,
                job.right_motion_sha256);
    const MotionLevelMatching& match = spec_.match_motion_level;
    const auto scaled = [&](const std::string& id) {
      return !id.empty() &&
             ScalesMotionLevel(match, spec_.systems[static_cast<size_t>(SystemIndex(spec_, id))]);
    };
    if (scaled(left) || scaled(right)) {
      JobLevelMatch& lm = job.level_match;
      lm.reference = match.reference;
      render_side(match.reference, lm.source, lm.model, lm.model_sha256, lm.motion,
                  lm.motion_sha256);
      lm.left = scaled(left);
      lm.right = scaled(right);
    }
    job.scene = spec_.scene;
    job.scene_sha256 = spec_.scene_sha256;
    job.width_px = spec_.width_px;
    job.height_px = spec_.height_px;
    job.pad = spec_.pad;
    job.motion_read = spec_.motion_read;
    job.overlay_text = overlay;
    job.seed = DeriveSeed(spec_.seed, "synth/" + story.id + "/" + std::to_string(item.segment));
    job.fps = spec_.fps;
    job.output_path = fs::path("videos") / (job.id + ".mp4");
    by_key_[key] = jobs_.size();
    jobs_.push_back(job);
    return job.id + ".mp4";
  }

  std::vector<StimulusJob> Take() {
    std::sort(jobs_.begin(), jobs_.end(),
              [](const StimulusJob& x, const StimulusJob& y) { return x.id < y.id; });
    return std::move(jobs_);
  }

 private:
  const StudySpec& spec_;
  std::map<fs::path, std::string> motion_sha256_;
  std::map<std::string, size_t> by_key_;
  std::vector<StimulusJob> jobs_;
};

Trial MakeTrial(const StudySpec& spec, const Item& item, int left, int right) {
  Trial t;
  const auto& story = spec.stories[static_cast<size_t>(item.story)];
  t.story_id = story.id;
  t.segment_index = item.segment;
  t.start_s = story.segment_starts_s[static_cast<size_t>(item.segment)];
  t.duration_s = spec.segment_duration_s;
  t.left_system = spec.systems[static_cast<size_t>(left)].id;
  t.right_system = spec.systems[static_cast<size_t>(right)].id;
  return t;
}

void AttachVideos(const StudySpec& spec, const Item& item, Trial& t, JobTable& jobs,
                  const std::string& overlay_side) {
  if (spec.layout == Layout::kSeparate) {
    const std::string attn = "Attention check: please choose this video";
    t.left_video = jobs.Video(item, t.left_system, "", overlay_side == "left" ? attn : "");
    t.right_video = jobs.Video(item, t.right_system, "", overlay_side == "right" ? attn : "");
  } else {
    std::string overlay;
    if (overlay_side == "left") overlay = "Attention check: please answer LEFT";
    if (overlay_side == "right") overlay = "Attention check: please answer RIGHT";
    t.video = jobs.Video(item, t.left_system, t.right_system, overlay);
  }
}

}  // namespace

Result<StudyPlan> MakePlan(const StudySpec& spec) {
  HW_RETURN_IF_ERROR(ValidateStudySpec(spec, spec.name));
  StudyPlan plan;
  plan.spec = spec;
  // Every file a video depends on is resolved now (the shipped model and scene when the study
  // names none) and its hash goes into the plan, the key and every job's fingerprint, so a
  // video rendered from another file is never taken for a finished one, and rendering never
  // depends on the environment of the machine that renders.
  for (SystemSpec& sys : plan.spec.systems) {
    if (!SynthesisesFromModel(sys.source)) continue;
    if (sys.model.empty())
      sys.model = fs::absolute(DefaultModelPath(sys.source)).lexically_normal();
    HW_ASSIGN_OR_RETURN(sys.model_sha256, Sha256File(sys.model));
  }
  if (plan.spec.scene.empty())
    plan.spec.scene = fs::absolute(DefaultScenePath()).lexically_normal();
  HW_ASSIGN_OR_RETURN(plan.spec.scene_sha256, Sha256File(plan.spec.scene));
  std::map<fs::path, std::string> motion_sha256;
  for (const StorySpec& st : spec.stories) {
    std::vector<fs::path> files;
    if (!st.mocap.empty()) files.push_back(st.mocap);
    for (const auto& [id, file] : st.motion) files.push_back(file);
    for (const fs::path& f : files) {
      if (motion_sha256.count(f)) continue;
      HW_ASSIGN_OR_RETURN(motion_sha256[f], Sha256File(f));
    }
  }
  const std::vector<Item> items = InterleavedItems(spec);
  const int n = spec.comparisons_per_participant;
  const int m = static_cast<int>(spec.systems.size());
  const size_t num_items = items.size();
  const std::vector<Condition> ordered = AllOrderedConditions(m);
  const size_t num_conditions = ordered.size();
  JobTable jobs(plan.spec, std::move(motion_sha256));
  std::set<std::string> trial_ids;

  for (int p = 0; p < spec.participants; ++p) {
    ParticipantPlan part;
    part.id = ParticipantId(p, spec.participants);
    std::vector<Condition> conds;
    const size_t first = static_cast<size_t>(p) * static_cast<size_t>(n);
    if (spec.design == Design::kPaper) {
      conds = PaperConditions(spec, p);
    } else {
      // Participant p takes the window [pN, pN + N) of the cyclic sequence of ordered
      // pairings: consecutive windows tile the cycle, so C | P*N gives exact balance.
      for (int j = 0; j < n; ++j)
        conds.push_back(ordered[(first + static_cast<size_t>(j)) % num_conditions]);
    }
    // Items: a window of consecutive (interleaved) items, distinct when N <= I. Its start
    // slips by one each time the condition windows complete a cycle, so the same story meets a
    // different pairing for the next participants (a cyclic Latin square).
    const size_t item_offset = first + first / num_conditions;
    std::vector<Trial> trials;
    for (int j = 0; j < n; ++j) {
      const Item& item = items[(item_offset + static_cast<size_t>(j)) % num_items];
      Trial t = MakeTrial(spec, item, conds[static_cast<size_t>(j)].left,
                          conds[static_cast<size_t>(j)].right);
      t.trial_id = OpaqueId('t', spec, "trial|" + part.id + "|" + std::to_string(j));
      AttachVideos(spec, item, t, jobs, "");
      trials.push_back(std::move(t));
    }
    SplitMixRng order(DeriveSeed(spec.seed, "order/" + part.id));
    order.Shuffle(trials);
    for (int c = 1; c <= spec.attention_checks; ++c) {
      const Item& item = items[static_cast<size_t>(c - 1) % num_items];
      const int sys = (c - 1) % m;
      Trial t = MakeTrial(spec, item, sys, sys);
      t.attention_check = "attn_check_" + std::to_string(c);
      t.expected_answer = c % 2 == 1 ? "left" : "right";
      t.trial_id = OpaqueId('t', spec, "trial|" + part.id + "|" + t.attention_check);
      AttachVideos(spec, item, t, jobs, t.expected_answer);
      // Never the first page: participants meet a real comparison first.
      const size_t pos = 1 + static_cast<size_t>(order.Below(trials.size()));
      trials.insert(trials.begin() + static_cast<std::ptrdiff_t>(pos), std::move(t));
    }
    for (size_t i = 0; i < trials.size(); ++i) {
      trials[i].participant = part.id;
      trials[i].position = static_cast<int>(i);
      if (!trial_ids.insert(trials[i].trial_id).second) {
        // 48-bit ids: about one chance in 7000 at the largest plan (limits::kMaxPlanTrials).
        return InvalidInput("", "two trials got the same opaque id " + trials[i].trial_id,
                            "change the study's \"seed\"");
      }
    }
    part.trials = std::move(trials);
    plan.participants.push_back(std::move(part));
  }
  plan.jobs = jobs.Take();
  for (size_t i = 1; i < plan.jobs.size(); ++i) {
    if (plan.jobs[i].id == plan.jobs[i - 1].id) {
      return Internal("opaque video id collision for " + plan.jobs[i].id);
    }
  }
  if (!spec.strict_balance) {
    // Report what the relaxed plan could not balance.
    std::map<std::pair<std::string, std::string>, int> counts;
    for (const auto& part : plan.participants) {
      for (const auto& t : part.trials) {
        if (t.attention_check.empty()) ++counts[{t.left_system, t.right_system}];
      }
    }
    for (const auto& [k, v] : counts) {
      const auto it = counts.find({k.second, k.first});
      const int rev = it == counts.end() ? 0 : it->second;
      if (v != rev) {
        LogWarning("study '" + spec.name + "': " + k.first + " left of " + k.second + " " +
                   std::to_string(v) + " times but the reverse " + std::to_string(rev) +
                   " times (strict_balance is off)");
      }
    }
  }
  return plan;
}

namespace {

ojson TrialJson(const Trial& t) {
  ojson j;
  j["trial_id"] = t.trial_id;
  j["participant"] = t.participant;
  j["position"] = t.position;
  j["story"] = t.story_id;
  j["segment"] = t.segment_index;
  j["start_s"] = t.start_s;
  j["duration_s"] = t.duration_s;
  j["left_system"] = t.left_system;
  j["right_system"] = t.right_system;
  j["left_video"] = t.left_video;
  j["right_video"] = t.right_video;
  j["video"] = t.video;
  j["attention_check"] = t.attention_check;
  j["expected_answer"] = t.expected_answer;
  return j;
}

const std::vector<std::string> kKeyColumns = {
    "trial_id",    "participant", "position",        "story",          "segment",
    "start_s",     "duration_s",  "left_system",     "right_system",   "left_video",
    "right_video", "video",       "attention_check", "expected_answer"};

}  // namespace

std::string KeyCsv(const StudyPlan& plan) {
  std::string out;
  for (size_t i = 0; i < kKeyColumns.size(); ++i) out += (i ? "," : "") + kKeyColumns[i];
  out += "\n";
  for (const auto& part : plan.participants) {
    for (const auto& t : part.trials) {
      const std::vector<std::string> f = {t.trial_id,
                                          t.participant,
                                          std::to_string(t.position),
                                          t.story_id,
                                          std::to_string(t.segment_index),
                                          FormatDouble(t.start_s),
                                          FormatDouble(t.duration_s),
                                          t.left_system,
                                          t.right_system,
                                          t.left_video,
                                          t.right_video,
                                          t.video,
                                          t.attention_check,
                                          t.expected_answer};
      for (size_t i = 0; i < f.size(); ++i) out += (i ? "," : "") + CsvField(f[i]);
      out += "\n";
    }
  }
  return out;
}

std::string KeyJson(const StudyPlan& plan) {
  ojson j;
  j["format"] = "headwarp-study-key";
  j["version"] = 1;
  j["study"] = plan.spec.name;
  j["allow_equal"] = plan.spec.allow_equal;
  j["max_failed_attention_checks"] = plan.spec.max_failed_attention_checks;
  ojson systems = ojson::array();
  for (const auto& s : plan.spec.systems) {
    systems.push_back({{"id", s.id},
                       {"label", s.label},
                       {"source", std::string(SourceName(s.source))},
                       {"model", s.model.string()},
                       {"model_sha256", s.model_sha256}});
  }
  j["systems"] = systems;
  ojson trials = ojson::array();
  for (const auto& part : plan.participants) {
    for (const auto& t : part.trials) trials.push_back(TrialJson(t));
  }
  j["trials"] = trials;
  return j.dump(1) + "\n";
}

std::string PlanJson(const StudyPlan& plan) {
  const StudySpec& s = plan.spec;
  ojson j;
  j["format"] = "headwarp-study-plan";
  j["version"] = 1;
  j["study"] = {{"name", s.name},
                {"seed", s.seed},
                {"design", std::string(DesignName(s.design))},
                {"layout", std::string(LayoutName(s.layout))},
                {"participants", s.participants},
                {"comparisons_per_participant", s.comparisons_per_participant},
                {"attention_checks", s.attention_checks},
                {"segment_duration_s", s.segment_duration_s},
                {"allow_equal", s.allow_equal},
                {"fps", s.fps},
                {"width_px", s.width_px},
                {"height_px", s.height_px},
                {"scene", s.scene.string()},
                {"scene_sha256", s.scene_sha256},
                {"pad", s.pad}};
  if (!s.motion_read.empty()) j["study"]["motion_read"] = s.motion_read;
  if (s.match_motion_level.enabled) {
    j["study"]["match_motion_level"] = {{"reference", s.match_motion_level.reference},
                                        {"scale_files", s.match_motion_level.scale_files}};
  }
  ojson systems = ojson::array();
  for (const auto& sys : s.systems) {
    systems.push_back({{"id", sys.id},
                       {"label", sys.label},
                       {"source", std::string(SourceName(sys.source))},
                       {"model", sys.model.string()},
                       {"model_sha256", sys.model_sha256}});
  }
  j["systems"] = systems;
  ojson jobs = ojson::array();
  for (const auto& job : plan.jobs) {
    jobs.push_back({{"id", job.id},
                    {"story", job.story_id},
                    {"audio", job.audio_path.string()},
                    {"mocap", job.mocap_path.string()},
                    {"start_s", job.start_s},
                    {"duration_s", job.duration_s},
                    {"left_system", job.left_system},
                    {"right_system", job.right_system},
                    {"left_source", job.left_source},
                    {"right_source", job.right_source},
                    {"left_model", job.left_model.string()},
                    {"right_model", job.right_model.string()},
                    {"left_model_sha256", job.left_model_sha256},
                    {"right_model_sha256", job.right_model_sha256},
                    {"left_motion", job.left_motion.string()},
                    {"right_motion", job.right_motion.string()},
                    {"left_motion_sha256", job.left_motion_sha256},
                    {"right_motion_sha256", job.right_motion_sha256},
                    {"scene", job.scene.string()},
                    {"scene_sha256", job.scene_sha256},
                    {"width_px", job.width_px},
                    {"height_px", job.height_px},
                    {"pad", job.pad},
                    {"overlay_text", job.overlay_text},
                    {"output", job.output_path.generic_string()},
                    {"seed", job.seed},
                    {"fps", job.fps}});
    if (!job.motion_read.empty()) jobs.back()["motion_read"] = job.motion_read;
    if (const JobLevelMatch& lm = job.level_match; !lm.reference.empty()) {
      jobs.back()["match_motion_level"] = {{"reference", lm.reference},
                                           {"source", lm.source},
                                           {"model", lm.model.string()},
                                           {"model_sha256", lm.model_sha256},
                                           {"motion", lm.motion.string()},
                                           {"motion_sha256", lm.motion_sha256},
                                           {"left", lm.left},
                                           {"right", lm.right}};
    }
  }
  j["jobs"] = jobs;
  ojson parts = ojson::array();
  for (const auto& p : plan.participants) {
    ojson ids = ojson::array();
    for (const auto& t : p.trials) ids.push_back(t.trial_id);
    parts.push_back({{"id", p.id}, {"trials", ids}});
  }
  j["participants"] = parts;
  return j.dump(1) + "\n";
}

std::string PageDataJs(const StudyPlan& plan) {
  ojson j;
  j["study"] = plan.spec.name;
  j["question"] = plan.spec.question;
  j["allow_equal"] = plan.spec.allow_equal;
  j["layout"] = std::string(LayoutName(plan.spec.layout));
  ojson parts = ojson::object();
  for (const auto& p : plan.participants) {
    ojson trials = ojson::array();
    for (const auto& t : p.trials) {
      ojson e;
      e["trial_id"] = t.trial_id;
      if (plan.spec.layout == Layout::kSeparate) {
        e["left"] = "../videos/" + t.left_video;
        e["right"] = "../videos/" + t.right_video;
      } else {
        e["video"] = "../videos/" + t.video;
      }
      trials.push_back(e);
    }
    parts[p.id] = trials;
  }
  j["participants"] = parts;
  // A script, not a .json file: browsers refuse fetch() on file:// pages, but load scripts.
  return "// Generated by `headwarp stimuli plan`: the pages of every participant (opaque ids).\n"
         "window.HEADWARP_STUDY = " +
         j.dump(1) + ";\n";
}

std::string HemvipConfigJson(const StudyPlan& plan, const ParticipantPlan& participant) {
  ojson j;
  j["testname"] = plan.spec.name + " " + participant.id;
  j["stopOnErrors"] = true;
  j["remoteService"] = "/save";
  ojson pages = ojson::array();
  pages.push_back({{"type", "generic"},
                   {"id", "instructions"},
                   {"name", "Instructions"},
                   {"content", plan.spec.question}});
  const size_t n = participant.trials.size();
  for (const auto& t : participant.trials) {
    ojson page;
    page["type"] = "videopc";
    // HEMVIP finds attention checks by `attn_check_<n>` in the page id.
    page["id"] = t.attention_check.empty() ? t.trial_id : t.attention_check + "_" + t.trial_id;
    page["name"] = "Page " + std::to_string(t.position + 1) + " of " + std::to_string(n);
    page["content"] = plan.spec.question;
    page["question"] = plan.spec.question;
    // HEMVIP always shows stimulus 1 on the left; the plan already counterbalanced the sides.
    page["stimuli"] = ojson::array({ojson::array({"C1", "videos/" + t.left_video}),
                                    ojson::array({"C2", "videos/" + t.right_video})});
    pages.push_back(page);
  }
  pages.push_back({{"type", "finish"},
                   {"name", "Thank you"},
                   {"content", "Thank you for your participation!"},
                   {"showResults", false},
                   {"writeResults", true}});
  j["pages"] = pages;
  return j.dump(1) + "\n";
}

namespace {

// 'text' for bash: single quotes, each ' written as '\''.
std::string ShellQuote(const std::string& text) {
  std::string q = "'";
  for (const char c : text) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

std::string SlurmArrayScript(const StudyPlan& plan, const SlurmScriptOptions& options) {
  // Written into the plan folder by WritePlan, which knows the folder; PLAN_DIR is filled in
  // there (the placeholder keeps this text independent of where the plan is written).
  const size_t n = plan.jobs.size();
  const size_t tasks =
      std::max<size_t>(1, std::min(n, static_cast<size_t>(std::max(1, options.max_array_size))));
  const size_t per_task = n == 0 ? 1 : (n + tasks - 1) / tasks;
  const std::string headwarp =
      options.headwarp.empty() ? std::string("headwarp") : options.headwarp.string();
  std::string s;
  s += "#!/bin/bash\n";
  s += "# Renders the " + std::to_string(n) + " videos of study '" + plan.spec.name +
       "' as a Slurm job array of " + std::to_string(tasks) + " tasks:\n";
  s += "#   sbatch @PLAN_DIR@/render_array.sbatch\n";
  s += "# Task T runs `headwarp stimuli render PLAN_DIR --job K` for K = T, T + " +
       std::to_string(tasks) + ", ... below " + std::to_string(n) + "\n";
  s += "# (" + std::to_string(per_task) + " at most), so the array fits MaxArraySize " +
       std::to_string(options.max_array_size) +
       " (re-plan with --max-array-size for another cluster).\n";
  s += "# Finished, verified videos are skipped and a video being rendered by another worker is\n";
  s += "# left to it, so resubmitting is safe. HEADWARP overrides the executable, the first\n";
  s += "# argument the plan folder. Logs: @PLAN_DIR@/slurm/.\n";
  s += "#SBATCH --job-name=headwarp-" + plan.spec.name + "\n";
  s += "#SBATCH --array=0-" + std::to_string(tasks - 1) + "\n";
  s += "#SBATCH --cpus-per-task=" + std::to_string(std::max(1, options.cpus_per_task)) + "\n";
  s += "#SBATCH --mem=4G\n";
  s += "#SBATCH --time=" + std::to_string(2 * per_task) + ":00:00\n";
  s += "#SBATCH --output=@PLAN_DIR@/slurm/%A_%a.out\n";
  s += "set -uo pipefail\n";
  s += "PLAN_DIR=@PLAN_DIR_QUOTED@\n";
  s += "if [ $# -ge 1 ]; then PLAN_DIR=\"$1\"; fi\n";
  s += "if [ -z \"${HEADWARP:-}\" ]; then HEADWARP=" + ShellQuote(headwarp) + "; fi\n";
  s += "status=0\n";
  s += "for ((K = SLURM_ARRAY_TASK_ID; K < " + std::to_string(n) +
       "; K += " + std::to_string(tasks) + ")); do\n";
  s += "  \"$HEADWARP\" stimuli render \"$PLAN_DIR\" --job \"$K\" \\\n";
  s += "    --threads \"${SLURM_CPUS_PER_TASK:-1}\" || status=$?\n";
  s += "done\n";
  s += "exit \"$status\"\n";
  return s;
}

std::string SlurmArrayScript(const StudyPlan& plan) { return SlurmArrayScript(plan, {}); }

Status WritePlan(const StudyPlan& plan, const fs::path& dir, bool overwrite) {
  return WritePlan(plan, dir, SlurmScriptOptions{}, overwrite);
}

Status WritePlan(const StudyPlan& plan, const fs::path& dir, const SlurmScriptOptions& slurm,
                 bool overwrite) {
  const std::string plan_json = PlanJson(plan);
  const fs::path plan_path = dir / "plan.json";
  if (fs::exists(plan_path) && !overwrite) {
    HW_ASSIGN_OR_RETURN(const std::string old, ReadFile(plan_path));
    if (old != plan_json) {
      return InvalidInput(plan_path.string(), "this folder already holds a different plan",
                          "choose a new output folder, or pass --force to replace it (videos "
                          "of the old plan are then not reused unless their ids match)");
    }
  }
  std::error_code ec;
  fs::create_directories(dir / "videos", ec);
  if (!ec) fs::create_directories(dir / "slurm", ec);
  if (ec) return IoError(dir.string(), "cannot create the plan folder: " + ec.message());
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "key.json", KeyJson(plan)));
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "key.csv", KeyCsv(plan)));
  for (const auto& p : plan.participants) {
    std::string csv = "position,trial_id,left_video,right_video,video\n";
    for (const auto& t : p.trials) {
      csv += std::to_string(t.position) + "," + t.trial_id + "," + t.left_video + "," +
             t.right_video + "," + t.video + "\n";
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "participants" / (p.id + ".csv"), csv));
    if (plan.spec.layout == Layout::kSeparate) {
      HW_RETURN_IF_ERROR(
          WriteFileAtomic(dir / "hemvip" / (p.id + ".json"), HemvipConfigJson(plan, p)));
    }
  }
  for (const auto& asset : PageAssets()) {
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "page" / asset.name, asset.content));
  }
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "page" / "study_data.js", PageDataJs(plan)));
  std::string script = SlurmArrayScript(plan, slurm);
  const std::string abs_dir = fs::absolute(dir).lexically_normal().string();
  for (const auto& [placeholder, value] :
       {std::pair<std::string, std::string>{"@PLAN_DIR_QUOTED@", ShellQuote(abs_dir)},
        std::pair<std::string, std::string>{"@PLAN_DIR@", abs_dir}}) {
    for (size_t at = script.find(placeholder); at != std::string::npos;
         at = script.find(placeholder, at + value.size())) {
      script.replace(at, placeholder.size(), value);
    }
  }
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "render_array.sbatch", script));
  fs::permissions(dir / "render_array.sbatch", fs::perms::owner_exec | fs::perms::group_exec,
                  fs::perm_options::add, ec);
  // plan.json last: its presence marks a complete plan folder.
  return WriteFileAtomic(plan_path, plan_json);
}

namespace {

// A whole number from 0 to INT_MAX in plan.json or a key (a position, a segment index, a
// size in pixels): anything else is bad input, never cast (casting an out-of-range double to
// int is undefined behaviour).
Result<int> WholeNumber(double v, const std::string& where, std::string_view field) {
  constexpr int kMax = std::numeric_limits<int>::max();
  if (!(v >= 0 && v <= kMax) || v != std::floor(v)) {
    return InvalidInput(where,
                        std::string(field) + " is " + FormatDouble(v) +
                            ", not a whole number from 0 to " + std::to_string(kMax),
                        "re-create it with `headwarp stimuli plan`");
  }
  return static_cast<int>(v);
}
Result<int> WholeNumber(const nlohmann::json& v, const std::string& where, std::string_view field) {
  if (!v.is_number()) {
    return InvalidInput(where, std::string(field) + " is not a number",
                        "re-create it with `headwarp stimuli plan`");
  }
  return WholeNumber(v.get<double>(), where, field);
}

}  // namespace

Result<std::vector<StimulusJob>> LoadJobs(const fs::path& plan_dir) {
  const fs::path path = plan_dir / "plan.json";
  HW_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  std::vector<StimulusJob> jobs;
  try {
    const auto j = nlohmann::json::parse(text);
    if (j.value("format", "") != "headwarp-study-plan") {
      return InvalidInput(path.string(), "not a headwarp study plan",
                          "make one with `headwarp stimuli plan study.json -o DIR`");
    }
    for (const auto& e : j.at("jobs")) {
      StimulusJob job;
      job.id = e.at("id").get<std::string>();
      job.story_id = e.at("story").get<std::string>();
      job.audio_path = e.at("audio").get<std::string>();
      job.mocap_path = e.at("mocap").get<std::string>();
      job.start_s = e.at("start_s").get<double>();
      job.duration_s = e.at("duration_s").get<double>();
      job.left_system = e.at("left_system").get<std::string>();
      job.right_system = e.at("right_system").get<std::string>();
      job.left_source = e.at("left_source").get<std::string>();
      job.right_source = e.at("right_source").get<std::string>();
      job.left_model = e.at("left_model").get<std::string>();
      job.right_model = e.at("right_model").get<std::string>();
      job.left_model_sha256 = e.at("left_model_sha256").get<std::string>();
      job.right_model_sha256 = e.at("right_model_sha256").get<std::string>();
      job.left_motion = e.at("left_motion").get<std::string>();
      job.right_motion = e.at("right_motion").get<std::string>();
      job.left_motion_sha256 = e.at("left_motion_sha256").get<std::string>();
      job.right_motion_sha256 = e.at("right_motion_sha256").get<std::string>();
      job.scene = e.at("scene").get<std::string>();
      job.scene_sha256 = e.at("scene_sha256").get<std::string>();
      HW_ASSIGN_OR_RETURN(job.width_px, WholeNumber(e.at("width_px"), path.string(), "width_px"));
      HW_ASSIGN_OR_RETURN(job.height_px,
                          WholeNumber(e.at("height_px"), path.string(), "height_px"));
      job.pad = e.at("pad").get<bool>();
      job.overlay_text = e.at("overlay_text").get<std::string>();
      job.output_path = plan_dir / e.at("output").get<std::string>();
      if (!e.at("seed").is_number_unsigned()) {
        return InvalidInput(path.string(), "a job's seed is not a whole number",
                            "re-create it with `headwarp stimuli plan`");
      }
      job.seed = e.at("seed").get<uint64_t>();
      job.fps = e.at("fps").get<double>();
      if (e.contains("motion_read")) {
        job.motion_read = e.at("motion_read").get<std::map<std::string, std::string>>();
      }
      if (e.contains("match_motion_level")) {
        const auto& m = e.at("match_motion_level");
        JobLevelMatch& lm = job.level_match;
        lm.reference = m.at("reference").get<std::string>();
        lm.source = m.at("source").get<std::string>();
        lm.model = m.at("model").get<std::string>();
        lm.model_sha256 = m.at("model_sha256").get<std::string>();
        lm.motion = m.at("motion").get<std::string>();
        lm.motion_sha256 = m.at("motion_sha256").get<std::string>();
        lm.left = m.at("left").get<bool>();
        lm.right = m.at("right").get<bool>();
      }
      jobs.push_back(std::move(job));
    }
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(path.string(), std::string("malformed plan: ") + e.what(),
                        "re-create it with `headwarp stimuli plan`");
  }
  return jobs;
}

Result<StudyKey> ReadKey(const fs::path& path) {
  StudyKey key;
  std::vector<Trial>& trials = key.trials;
  if (path.extension() == ".csv") {
    HW_ASSIGN_OR_RETURN(const CsvTable table, ReadCsv(path));
    std::vector<int> col;
    for (const auto& name : kKeyColumns) {
      HW_ASSIGN_OR_RETURN(const int c, table.RequireColumn(name));
      col.push_back(c);
    }
    for (size_t r = 0; r < table.rows.size(); ++r) {
      const auto& row = table.rows[r];
      if (row.size() != table.header.size()) {
        return InvalidInput(path.string() + ":" + std::to_string(table.line_numbers[r]),
                            "expected " + std::to_string(table.header.size()) + " fields");
      }
      auto f = [&](int i) { return row[static_cast<size_t>(col[static_cast<size_t>(i)])]; };
      Trial t;
      t.trial_id = f(0);
      t.participant = f(1);
      const std::string line = path.string() + ":" + std::to_string(table.line_numbers[r]);
      HW_ASSIGN_OR_RETURN(const double pos, table.Number(r, col[2]));
      HW_ASSIGN_OR_RETURN(t.position, WholeNumber(pos, line, "position"));
      t.story_id = f(3);
      HW_ASSIGN_OR_RETURN(const double seg, table.Number(r, col[4]));
      HW_ASSIGN_OR_RETURN(t.segment_index, WholeNumber(seg, line, "segment"));
      HW_ASSIGN_OR_RETURN(t.start_s, table.Number(r, col[5]));
      HW_ASSIGN_OR_RETURN(t.duration_s, table.Number(r, col[6]));
      t.left_system = f(7);
      t.right_system = f(8);
      t.left_video = f(9);
      t.right_video = f(10);
      t.video = f(11);
      t.attention_check = f(12);
      t.expected_answer = f(13);
      trials.push_back(std::move(t));
    }
    std::set<std::string> seen;
    for (const auto& t : trials) {
      for (const auto* id : {&t.left_system, &t.right_system}) {
        if (seen.insert(*id).second) key.systems.push_back({*id, *id, {}, {}, {}});
      }
    }
    key.study = path.stem().string();
    return key;
  }
  HW_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  try {
    const auto j = nlohmann::json::parse(text);
    if (j.value("format", "") != "headwarp-study-key") {
      return InvalidInput(path.string(), "not a headwarp study key (key.json or key.csv)");
    }
    key.study = j.at("study").get<std::string>();
    key.allow_equal = j.at("allow_equal").get<bool>();
    HW_ASSIGN_OR_RETURN(key.max_failed_attention_checks,
                        WholeNumber(j.at("max_failed_attention_checks"), path.string(),
                                    "max_failed_attention_checks"));
    for (const auto& s : j.at("systems")) {
      SystemSpec sys;
      sys.id = s.at("id").get<std::string>();
      sys.label = s.at("label").get<std::string>();
      HW_ASSIGN_OR_RETURN(sys.source, ParseSource(s.at("source").get<std::string>()));
      sys.model = s.value("model", std::string());
      sys.model_sha256 = s.value("model_sha256", std::string());
      key.systems.push_back(std::move(sys));
    }
    for (const auto& e : j.at("trials")) {
      Trial t;
      t.trial_id = e.at("trial_id").get<std::string>();
      t.participant = e.at("participant").get<std::string>();
      HW_ASSIGN_OR_RETURN(t.position, WholeNumber(e.at("position"), path.string(), "position"));
      t.story_id = e.at("story").get<std::string>();
      HW_ASSIGN_OR_RETURN(t.segment_index, WholeNumber(e.at("segment"), path.string(), "segment"));
      t.start_s = e.at("start_s").get<double>();
      t.duration_s = e.at("duration_s").get<double>();
      t.left_system = e.at("left_system").get<std::string>();
      t.right_system = e.at("right_system").get<std::string>();
      t.left_video = e.at("left_video").get<std::string>();
      t.right_video = e.at("right_video").get<std::string>();
      t.video = e.at("video").get<std::string>();
      t.attention_check = e.at("attention_check").get<std::string>();
      t.expected_answer = e.at("expected_answer").get<std::string>();
      trials.push_back(std::move(t));
    }
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(path.string(), std::string("malformed key: ") + e.what());
  }
  return key;
}

}  // namespace headwarp::study
