#include "pipeline/render_compare.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include <tbb/parallel_for.h>
#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "core/check.h"
#include "core/clock.h"
#include "core/csv.h"
#include "core/curve.h"
#include "core/file_util.h"
#include "core/interrupt.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/resources.h"
#include "core/version.h"
#include "core/waveform.h"
#include "media/audio.h"
#include "media/mp4_writer.h"
#include "media/yuv.h"
#include "pipeline/synthesis.h"
#include "render/compose.h"
#include "render/renderer.h"
#include "render/scene_config.h"
#include "study/mp4_check.h"
#include "study/render_jobs.h"
#include "synth/features/extract.h"
#include "synth/motion/motion_io.h"
#include "synth/motion/motion_level.h"

namespace headwarp::pipeline {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

namespace {

std::atomic<bool> g_cancel{false};

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Accumulates wall time into a counter for the duration of a scope.
class StageTimer {
 public:
  explicit StageTimer(double* total) : total_(total), start_(std::chrono::steady_clock::now()) {}
  ~StageTimer() { *total_ += Seconds(start_); }
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;

 private:
  double* total_;
  std::chrono::steady_clock::time_point start_;
};

constexpr int kManifestVersion = 1;

// Returns the heap's free pages to the system. The features and synthesis of a long story
// free many small blocks (the pitch tracker's candidate lists: about 0.1 GB for an hour)
// that glibc keeps resident; the encoders' large buffers are mmap'd and cannot reuse them.
void ReleaseFreeHeap() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

}  // namespace

void RequestCancel() { g_cancel = true; }
bool CancelRequested() { return g_cancel || InterruptRequested(); }

namespace {

// An existing video that a re-run may keep: a structurally complete MP4 (study::InspectMp4)
// lasting the segment's duration, to the tolerance `stimuli render` uses (AAC priming and
// frame rounding make a file a little longer).
bool CompleteVideo(const fs::path& path, double duration_s) {
  if (!fs::exists(path)) return false;
  auto info = study::InspectMp4(path);
  if (!info.ok()) {
    LogWarning(info.status().message() + "; it is made again");
    return false;
  }
  return std::abs(info->duration_s - duration_s) <= study::RenderJobsOptions{}.duration_tolerance_s;
}

}  // namespace

Result<std::vector<System>> ParseSystemList(std::string_view text) {
  std::vector<System> out;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t comma = text.find(',', pos);
    if (comma == std::string_view::npos) comma = text.size();
    const std::string_view name = text.substr(pos, comma - pos);
    const Result<SystemSource> source = ParseSource(name);
    if (!source.ok() || *source == SystemSource::kFiles || name == "mocap") {
      return InvalidInput({}, "unknown system '" + std::string(name) + "'",
                          "use template, framewise or natural (and --motion NAME=FILE for "
                          "systems read from files)");
    }
    for (const System& seen : out) {
      if (seen.source == *source) {
        return InvalidInput({}, "system '" + seen.name + "' is listed twice");
      }
    }
    out.push_back(BuiltinSystem(*source));
    pos = comma + 1;
  }
  if (out.empty()) return InvalidInput({}, "no systems given");
  return out;
}

Result<System> ParseMotionSystem(std::string_view text) {
  const size_t eq = text.find('=');
  if (eq == std::string_view::npos || eq + 1 == text.size()) {
    return InvalidInput({}, "--motion '" + std::string(text) + "' is not NAME=FILE",
                        "e.g. --motion mysys=stories/s01_mysys.bvh");
  }
  System s;
  s.name = std::string(text.substr(0, eq));
  HW_RETURN_IF_ERROR(CheckFilesSystemName(s.name).WithContext("--motion"));
  s.source = SystemSource::kFiles;
  s.motion = std::string(text.substr(eq + 1));
  return s;
}

std::vector<SegmentPlan> PlanSegments(int64_t total_samples, double sample_rate_hz, double start_s,
                                      double segment_s, double fps) {
  std::vector<SegmentPlan> out;
  if (total_samples <= 0 || !(segment_s > 0) || !(sample_rate_hz > 0) || !std::isfinite(start_s) ||
      !std::isfinite(segment_s)) {
    return out;
  }
  // Clamped to the story before rounding: a start or a length far beyond it (1e20 s) is past
  // its end, not an out-of-range cast that wrapped negative and planned segments without end.
  const auto boundary = [&](int k) {
    const double b = (start_s + k * segment_s) * sample_rate_hz;
    return static_cast<int64_t>(
        std::llround(std::clamp(b, 0.0, static_cast<double>(total_samples) + 1.0)));
  };
  for (int k = 0;; ++k) {
    const int64_t b0 = boundary(k);
    int64_t b1 = boundary(k + 1);
    if (b0 >= total_samples) break;
    if (b1 > total_samples) {
      if (k > 0) break;  // later segments only when full
      b1 = total_samples;
    }
    SegmentPlan s;
    s.index = k;
    s.first_sample = b0;
    s.num_samples = b1 - b0;
    s.start_s = static_cast<double>(b0) / sample_rate_hz;
    s.duration_s = static_cast<double>(s.num_samples) / sample_rate_hz;
    s.num_frames = NumFrames(s.duration_s, fps);
    char name[32];
    std::snprintf(name, sizeof name, "segment_%03d", k);
    s.name = name;
    out.push_back(s);
  }
  return out;
}

namespace {

// Everything loaded and checked before the first frame is rendered.
struct Inputs {
  // The story's original audio, read segment by segment (never held whole: an hour at
  // 48 kHz is 691 MB), and its length at that rate.
  std::optional<media::AudioReader> story_audio;
  int64_t story_samples = 0;
  double story_rate_hz = 0;
  // The story at 16 kHz for the features, resampled from the original rate exactly as
  // features::Extract would; moved into Extract (and so freed) by ComputeCurves.
  Waveform speech;
  std::string story_sha256;
  render::SceneConfig scene;
  fs::path scene_path;
  std::string scene_sha256, mocap_sha256;
  // By system name: the loaded model of each synthesising system, the curve of each system
  // that reads motion (natural, files) with its file and that file's SHA-256.
  std::map<std::string, Synthesizer> synthesizers;
  std::map<std::string, RotationCurve> motions;
  std::map<std::string, std::pair<fs::path, std::string>> motion_files;
};

const System* Find(const std::vector<System>& systems, SystemSource source) {
  for (const System& s : systems) {
    if (s.source == source) return &s;
  }
  return nullptr;
}

Status CheckOptions(const RenderCompareOptions& o) {
  if (o.systems.empty()) return InvalidInput({}, "no systems to render", "name at least one");
  std::set<std::string> names;
  for (const System& s : o.systems) {
    if (!names.insert(s.name).second) {
      return InvalidInput({}, "two systems are named '" + s.name + "'",
                          "give every --motion system its own name");
    }
    if (s.source == SystemSource::kFiles) {
      HW_RETURN_IF_ERROR(CheckFilesSystemName(s.name));
      if (s.motion.empty()) return InvalidInput({}, "system '" + s.name + "' has no motion file");
    }
  }
  if (!(o.segment_s > 0) || !std::isfinite(o.segment_s)) {
    return InvalidInput({}, "--segment-s must be a positive number of seconds");
  }
  if (!(o.start_s >= 0) || !std::isfinite(o.start_s)) {
    return InvalidInput({}, "--start-s must be >= 0");
  }
  if (!(o.fps > 0 && o.fps <= 120)) return InvalidInput({}, "--fps must be in (0, 120]");
  if (o.segment_s * o.fps < 1) {
    return InvalidInput({}, "--segment-s must be at least one frame (1 / --fps seconds)");
  }
  if (o.width_px <= 0 || o.height_px <= 0 || o.width_px % 2 != 0 || o.height_px % 2 != 0) {
    return InvalidInput({}, "--size must be two positive even numbers, e.g. 640x720",
                        "H.264 in yuv420p needs even sizes");
  }
  if (Find(o.systems, SystemSource::kNatural) && o.mocap.empty()) {
    return InvalidInput({}, "system 'natural' needs --mocap with motion aligned with the audio");
  }
  if (!o.make_single && !o.make_pairs) return InvalidInput({}, "nothing to make");
  if (o.crf < 0 || o.crf > 51) return InvalidInput({}, "--crf must be in 0..51", "use e.g. 18");
  if (o.x264_threads < 1 || o.x264_threads > 16) {
    return InvalidInput({}, "--x264-threads must be in 1..16", "use 1 (the default)");
  }
  return Status::Ok();
}

Result<std::string> Hash(const fs::path& p) { return Sha256File(p); }

// A motion file on the 100 Hz clock, read with the command's motion options.
Result<RotationCurve> ReadMotionCurve(const fs::path& path, const RenderCompareOptions& o) {
  motion::MotionReadOptions read = o.motion_read;
  read.rate_hz = 100.0;
  HW_ASSIGN_OR_RETURN(RotationCurve curve, motion::ReadMotion(path, read));
  if (curve.empty()) return InvalidInput(path.string(), "has no motion frames");
  return curve;
}

Result<Inputs> LoadInputs(const RenderCompareOptions& o, RenderCompareReport& report) {
  Inputs in;
  {
    StageTimer t(&report.decode_s);
    HW_ASSIGN_OR_RETURN(in.story_audio, media::AudioReader::Open(o.story, 0.0));
    HW_ASSIGN_OR_RETURN(media::DecodedAudio speech,
                        media::DecodeAudioViaSourceRate(o.story, features::kFeatureSampleRateHz));
    in.speech = std::move(speech.wave);
    in.story_rate_hz = in.story_audio->sample_rate_hz();
    in.story_samples = media::ResampledLength(speech.info.source_samples,
                                              static_cast<int>(speech.info.source_rate_hz),
                                              static_cast<int>(in.story_rate_hz));
  }
  if (in.story_samples <= 0) {
    return InvalidInput(o.story.string(), "has no audio samples", "give a recording with speech");
  }
  HW_ASSIGN_OR_RETURN(in.story_sha256, Hash(o.story));

  in.scene_path = o.scene.empty() ? DefaultScenePath() : o.scene;
  HW_ASSIGN_OR_RETURN(in.scene, render::LoadSceneConfig(in.scene_path));
  HW_ASSIGN_OR_RETURN(in.scene_sha256, Hash(in.scene_path));

  for (const System& s : o.systems) {
    switch (s.source) {
      case SystemSource::kTemplate:
      case SystemSource::kFramewise: {
        fs::path model = s.model;
        if (model.empty()) model = s.source == SystemSource::kTemplate ? o.model : o.baseline_model;
        HW_ASSIGN_OR_RETURN(Synthesizer synth, Synthesizer::Load(s.source, model));
        in.synthesizers.emplace(s.name, std::move(synth));
        break;
      }
      case SystemSource::kNatural: {
        HW_ASSIGN_OR_RETURN(in.motions[s.name], ReadMotionCurve(o.mocap, o));
        HW_ASSIGN_OR_RETURN(in.mocap_sha256, Hash(o.mocap));
        break;
      }
      case SystemSource::kFiles: {
        HW_ASSIGN_OR_RETURN(in.motions[s.name], ReadMotionCurve(s.motion, o));
        HW_ASSIGN_OR_RETURN(std::string sha, Hash(s.motion));
        in.motion_files[s.name] = {s.motion, sha};
        break;
      }
    }
  }
  return in;
}

// Motion that reads from files must cover the segments to render, unless held (--pad).
Status CheckMotionCovers(const RenderCompareOptions& o, const Inputs& in, double end_s) {
  if (o.pad) return Status::Ok();
  for (const System& s : o.systems) {
    const auto it = in.motions.find(s.name);
    if (it == in.motions.end() || it->second.duration_s() + 1.0 / o.fps >= end_s) continue;
    const fs::path& file = s.source == SystemSource::kNatural ? o.mocap : s.motion;
    return InvalidInput(file.string(),
                        "the motion of system '" + s.name + "' lasts " +
                            FormatDouble(it->second.duration_s()) +
                            " s but the segments to render end at " + FormatDouble(end_s) + " s",
                        "give motion covering the audio, a shorter --segment-s, or --pad to "
                        "hold the last pose");
  }
  return Status::Ok();
}

// The SHA-256 of the model of the system of `source`, or "" when there is none.
std::string ModelSha256(const RenderCompareOptions& o, const Inputs& in, SystemSource source) {
  const System* s = Find(o.systems, source);
  return s == nullptr ? "" : in.synthesizers.at(s->name).model_sha256();
}

// The settings that make a segment's files what they are; a re-run must match them.
Json Settings(const RenderCompareOptions& o, const Inputs& in) {
  Json s;
  s["story_sha256"] = in.story_sha256;
  s["seed"] = o.seed;
  s["fps"] = o.fps;
  s["width_px"] = o.width_px;
  s["height_px"] = o.height_px;
  s["labels"] = o.labels;
  s["crf"] = o.crf;
  s["x264_preset"] = o.x264_preset;
  s["x264_threads"] = o.x264_threads;
  s["scene_sha256"] = in.scene_sha256;
  s["model_sha256"] = ModelSha256(o, in, SystemSource::kTemplate);
  s["baseline_model_sha256"] = ModelSha256(o, in, SystemSource::kFramewise);
  s["mocap_sha256"] = in.mocap_sha256;
  if (!in.motion_files.empty()) {
    Json files = Json::object();
    for (const auto& [name, file] : in.motion_files) files[name] = file.second;
    s["motion_sha256"] = files;
  }
  s["pad"] = o.pad;
  return s;
}

// Files of one segment, in a fixed order: singles, then pairs (each unordered pair in both
// orders), then curves.
struct PlannedFile {
  OutputFile file;
  std::vector<std::string> shows;  // system names: 1 (single) or 2 (left, right)
};

std::vector<PlannedFile> PlanFiles(const RenderCompareOptions& o, const SegmentPlan& seg) {
  std::vector<PlannedFile> files;
  const std::string dir = seg.name + "/";
  if (o.make_single) {
    for (const System& s : o.systems) {
      PlannedFile f;
      f.file.path = dir + s.name + ".mp4";
      f.file.kind = "single";
      f.file.systems = {s.name};
      f.shows = {s.name};
      files.push_back(f);
    }
  }
  if (o.make_pairs) {
    for (size_t a = 0; a < o.systems.size(); ++a) {
      for (size_t b = a + 1; b < o.systems.size(); ++b) {
        for (const auto& [l, r] : {std::pair{o.systems[a].name, o.systems[b].name},
                                   std::pair{o.systems[b].name, o.systems[a].name}}) {
          PlannedFile f;
          f.file.path = dir + l + "_vs_" + r + ".mp4";
          f.file.kind = "side_by_side";
          f.file.systems = {l, r};
          f.shows = {l, r};
          files.push_back(f);
        }
      }
    }
  }
  return files;
}

Status CheckWritableDir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    return IoError(dir.string(), "cannot create the output directory: " + ec.message(),
                   "choose another --out");
  }
  // A name of this call's own: stimulus jobs running at once (threads of one pool, or Slurm
  // tasks sharing the folder) probe the same directory.
  static std::atomic<uint64_t> probes{0};
  const fs::path probe =
      dir / (".headwarp-write-test-" + std::to_string(::getpid()) + "-" +
             std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()) + "-" +
             std::to_string(probes++));
  if (Status s = WriteFileAtomic(probe, "ok"); !s.ok()) {
    return IoError(dir.string(), "the output directory is not writable", "choose another --out");
  }
  fs::remove(probe, ec);
  return Status::Ok();
}

// A manifest left by an earlier run must have been made with the same settings.
Status CheckExistingManifest(const fs::path& path, const Json& settings) {
  if (!fs::exists(path)) return Status::Ok();
  HW_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  Json old = Json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (old.is_discarded() || !old.contains("settings")) {
    return InvalidInput(path.string(), "is not a render-compare manifest",
                        "remove it or use --force");
  }
  if (old["settings"] != settings) {
    return InvalidInput(path.string(),
                        "the files here were made with other settings (seed, models, scene, "
                        "size or story differ)",
                        "use --force to re-make them, or another --out");
  }
  return Status::Ok();
}

Status WriteCurveCsv(const fs::path& path, const RotationCurve& curve) {
  std::string text = "time_s,rx,ry,rz\n";
  for (int64_t i = 0; i < curve.size(); ++i) {
    text += FormatDouble(curve.time_s(i)) + "," + FormatDouble(curve.r[i].x()) + "," +
            FormatDouble(curve.r[i].y()) + "," + FormatDouble(curve.r[i].z()) + "\n";
  }
  return WriteFileAtomic(path, text);
}

// Stage 3: features of the whole story and one curve per system, each computed once. The
// 16 kHz story is consumed (freed) here, before the renderers are created.
using Curves = std::map<std::string, RotationCurve>;  // by system name

Result<Curves> ComputeCurves(const RenderCompareOptions& o, Inputs& in,
                             RenderCompareReport& report) {
  // One feature track per pitch tracker the models ask for (one with the shipped models).
  std::map<features::PitchTracker, features::FeatureTrack> tracks;
  {
    StageTimer t(&report.features_s);
    std::vector<features::FeatureOptions> wanted;
    for (const auto& [name, synth] : in.synthesizers) {
      features::FeatureOptions fo = synth.feature_options();
      if (tracks.emplace(fo.tracker, features::FeatureTrack{}).second) wanted.push_back(fo);
    }
    for (size_t k = 0; k < wanted.size(); ++k) {
      features::FeatureOptions fo = wanted[k];
      fo.source_name = o.story.string();
      features::FeatureTrack& track = tracks[fo.tracker];
      if (k + 1 == wanted.size()) {
        HW_ASSIGN_OR_RETURN(track, features::Extract(std::move(in.speech), fo));
      } else {
        HW_ASSIGN_OR_RETURN(track, features::Extract(in.speech, fo));
      }
      if (track.size() == 0) {
        return InvalidInput(o.story.string(),
                            "is too short to analyse (shorter than one 25 ms window)");
      }
    }
  }
  Curves curves;
  StageTimer t(&report.synthesis_s);
  SynthesisSettings settings;
  settings.seed = o.seed;
  for (const System& s : o.systems) {
    if (const auto it = in.synthesizers.find(s.name); it != in.synthesizers.end()) {
      HW_ASSIGN_OR_RETURN(
          curves[s.name],
          it->second.Synthesize(tracks.at(it->second.feature_options().tracker), settings));
    } else {
      curves[s.name] = in.motions.at(s.name);  // At() holds the last pose beyond its end (--pad)
    }
    HW_RETURN_IF_ERROR(ValidateCurve(curves[s.name], s.name + " curve"));
  }
  return curves;
}

// One renderer per system: each follows its own curve from frame to frame, so an incremental
// frame only restores and retraces what that head moved since its previous frame (one shared
// renderer would alternate between two heads' regions every frame).
using Renderers = std::map<std::string, std::unique_ptr<render::Renderer>>;

// `shown`: the systems to render (empty: all of o.systems).
Result<Renderers> CreateRenderers(const RenderCompareOptions& o, const Inputs& in,
                                  const std::vector<std::string>& shown = {}) {
  render::RenderOptions ro;
  ro.width_px = o.width_px;
  ro.height_px = o.height_px;
  ro.threads = o.threads;
  Renderers renderers;
  for (const System& s : o.systems) {
    if (!shown.empty() && std::find(shown.begin(), shown.end(), s.name) == shown.end()) continue;
    HW_ASSIGN_OR_RETURN(renderers[s.name], render::Renderer::Create(in.scene, ro));
  }
  return renderers;
}

// Stage 4 for one segment: the files of `files` whose `made` is set, under `out_dir`. Each
// system they show is rendered once per frame; every writer that shows it gets the frame.
Status RenderVideos(const RenderCompareOptions& o, const Waveform& seg_audio, Renderers& renderers,
                    Curves& curves, const SegmentPlan& seg, const std::vector<PlannedFile>& files,
                    const fs::path& out_dir, const std::string& overlay, ProgressReporter& progress,
                    RenderCompareReport& report,
                    const std::map<std::string, double>& curve_start_s = {}) {
  render::LabelStyle label_style;

  std::set<std::string> needed;
  std::vector<std::pair<const PlannedFile*, std::unique_ptr<media::Mp4Writer>>> writers;
  // The segment's audio is encoded to AAC once for all its files (the same packets in each).
  std::shared_ptr<media::AacTrack> track;
  for (const PlannedFile& f : files) {
    if (!f.file.made) continue;
    media::Mp4Options mo;
    mo.width = o.width_px * static_cast<int>(f.shows.size());
    mo.height = o.height_px;
    mo.fps = o.fps;
    mo.crf = o.crf;
    mo.preset = o.x264_preset;
    mo.threads = o.x264_threads;
    mo.audio_rate_hz = (seg_audio.sample_rate_hz == 44100 || seg_audio.sample_rate_hz == 48000)
                           ? seg_audio.sample_rate_hz
                           : 48000.0;
    mo.audio_bitrate = 192000;
    if (!track) {
      HW_ASSIGN_OR_RETURN(track, media::AacTrack::Create(o.story.string(), seg_audio, mo));
    }
    HW_ASSIGN_OR_RETURN(auto writer,
                        media::Mp4Writer::CreateWithTrack(out_dir / f.file.path, mo, track));
    writers.emplace_back(&f, std::move(writer));
    for (const std::string& s : f.shows) needed.insert(s);
  }

  // Each shown system: its rendered frame and, without an overlay, that frame converted to
  // yuv420p once for every file that shows it (the side-by-side files tile the planes).
  const std::vector<std::string> shown(needed.begin(), needed.end());
  const bool tiles = overlay.empty();
  std::vector<ImageU8> frames(shown.size());
  std::vector<media::Yuv420Frame> yuv(shown.size());
  std::vector<media::YuvConverter> converters(shown.size());
  std::vector<Status> converted(shown.size());
  auto slot = [&](const std::string& s) {
    return static_cast<size_t>(std::find(shown.begin(), shown.end(), s) - shown.begin());
  };
  // Where each curve's sample 0 lies in the story: 0, or the segment start for curves cut to
  // the segment (motion-level matching).
  std::vector<double> start_s(shown.size(), 0.0);
  for (size_t k = 0; k < shown.size(); ++k) {
    if (const auto it = curve_start_s.find(shown[k]); it != curve_start_s.end())
      start_s[k] = it->second;
  }
  ImageU8 pair_frame;
  for (int64_t j = 0; j < seg.num_frames; ++j) {
    if (CancelRequested()) {
      return Status(StatusCode::kIo,
                    "interrupted; files being written were removed, "
                    "finished files were kept (re-run to complete)");
    }
    const double t = seg.start_s + FrameTime(j, o.fps);
    {
      StageTimer timer(&report.render_s);
      for (size_t k = 0; k < shown.size(); ++k) {
        const std::string& name = shown[k];
        HW_RETURN_IF_ERROR(
            renderers.at(name)->Render(curves.at(name).At(t - start_s[k]), &frames[k]));
        if (o.labels) {
          render::DrawLabel(frames[k], name,
                            (o.width_px - render::LabelWidthPx(name, label_style)) / 2,
                            o.height_px - 2 * render::LabelHeightPx(label_style), label_style);
        }
      }
      // sRGB -> yuv420p once per system, for every file that shows it; in parallel.
      if (tiles) {
        tbb::parallel_for(size_t{0}, shown.size(), [&](size_t k) {
          converted[k] = converters[k].Convert(frames[k], &yuv[k]);
        });
      }
      for (const Status& c : converted) HW_RETURN_IF_ERROR(c);
    }
    StageTimer timer(&report.encode_wait_s);
    for (auto& [file, writer] : writers) {
      const std::vector<std::string>& sides = file->shows;
      if (tiles) {
        HW_RETURN_IF_ERROR(sides.size() == 1 ? writer->AddFrameTiles({&yuv[slot(sides[0])]})
                                             : writer->AddFrameTiles(
                                                   {&yuv[slot(sides[0])], &yuv[slot(sides[1])]}));
        continue;
      }
      // Attention checks: an instruction across the top of the whole frame.
      pair_frame = sides.size() == 1
                       ? frames[slot(sides[0])]
                       : render::SideBySide(frames[slot(sides[0])], frames[slot(sides[1])]);
      render::DrawFittedLabel(pair_frame, overlay, render::LabelHeightPx(label_style), label_style);
      HW_RETURN_IF_ERROR(writer->AddFrame(pair_frame));
    }
    progress.Add(1);
  }
  {
    StageTimer timer(&report.encode_wait_s);
    for (auto& [file, writer] : writers) HW_RETURN_IF_ERROR(writer->Finish());
  }
  return Status::Ok();
}

// The original audio of `seg`, read on from where the previous segment ended (segments
// come in increasing order; the samples between are decoded and dropped).
Result<Waveform> SegmentAudio(const RenderCompareOptions& o, media::AudioReader& reader,
                              const SegmentPlan& seg) {
  HW_CHECK(seg.first_sample >= reader.position())
      << "segments out of order: " << seg.first_sample << " < " << reader.position();
  HW_RETURN_IF_ERROR(reader.Skip(seg.first_sample - reader.position()).status());
  if (reader.position() < seg.first_sample) {
    return InvalidInput(
        o.story.string(),
        "the audio ends at " +
            FormatDouble(static_cast<double>(reader.position()) / reader.sample_rate_hz()) +
            " s, before segment " + seg.name + " starts",
        "the file may have changed while it was read; run again");
  }
  return reader.ReadExactly(seg.num_samples);
}

// The name of the motion-level reference among a stimulus' curves (never rendered).
constexpr const char* kLevelReference = "__level_reference";

// Motion-level matching of one stimulus (StimulusRequest): each flagged system's curve is
// replaced by its segment, scaled to the reference's level; returns where those curves
// start in the story. Writes the record when asked.
Result<std::map<std::string, double>> MatchLevels(const StimulusRequest& r, const SegmentPlan& seg,
                                                  std::map<std::string, RotationCurve>& curves) {
  const RotationCurve reference = Slice(curves.at(kLevelReference), seg.start_s, seg.duration_s);
  const double reference_rad = motion::MeasureMotionLevel(reference).rms_rad;
  const motion::LevelMatchOptions options;
  std::map<std::string, double> start_s;
  Json systems = Json::array();
  std::map<std::string, RotationCurve> shown;
  for (size_t i = 0; i < r.systems.size(); ++i) {
    const std::string& name = r.systems[i].name;
    RotationCurve segment = Slice(curves.at(name), seg.start_s, seg.duration_s);
    if (r.match_level[i]) {
      const motion::LevelMatch m = motion::MatchMotionLevel(segment, reference_rad, options);
      const std::string what = r.output.filename().string() + ": system '" + name + "'";
      if (m.outcome == motion::LevelMatchOutcome::kClamped) {
        LogWarning(what + ": motion-level factor " + FormatDouble(reference_rad / m.system_rad) +
                   " clamped to " + FormatDouble(m.factor) + " (level " +
                   FormatDouble(RadToDeg(m.system_rad)) + " deg, reference " +
                   FormatDouble(RadToDeg(reference_rad)) + " deg)");
      } else if (m.outcome == motion::LevelMatchOutcome::kReferenceStill) {
        LogWarning(what + ": the reference '" + r.level_reference->name +
                   "' is still on this segment; shown unscaled");
      } else if (m.outcome == motion::LevelMatchOutcome::kSystemStill) {
        LogWarning(what + ": still on this segment; cannot be scaled to the reference");
      }
      systems.push_back({{"system", name},
                         {"side", i == 0 ? "left" : "right"},
                         {"level_deg", RadToDeg(m.system_rad)},
                         {"reference_level_deg", RadToDeg(m.reference_rad)},
                         {"factor", m.factor},
                         {"result_level_deg", RadToDeg(m.result_rad)},
                         {"outcome", std::string(motion::LevelMatchOutcomeName(m.outcome))}});
      curves[name] = segment;
      start_s[name] = seg.start_s;
    }
    shown[name] = std::move(segment);
  }
  if (!r.level_record.empty()) {
    Json j;
    j["format"] = "headwarp-motion-level";
    j["version"] = 1;
    j["measure"] = "RMS geodesic distance from the segment's Karcher mean rotation, 100 Hz";
    j["min_factor"] = options.min_factor;
    j["max_factor"] = options.max_factor;
    j["still_deg"] = RadToDeg(options.still_rad);
    j["start_s"] = seg.start_s;
    j["duration_s"] = seg.duration_s;
    j["reference"] = r.level_reference->name;
    j["reference_level_deg"] = RadToDeg(reference_rad);
    j["systems"] = systems;
    HW_RETURN_IF_ERROR(WriteCurveCsv(r.level_record / "curves" / "reference.csv", reference));
    for (const auto& [name, curve] : shown) {
      HW_RETURN_IF_ERROR(WriteCurveCsv(r.level_record / "curves" / (name + ".csv"), curve));
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(r.level_record / "level.json", j.dump(1) + "\n"));
  }
  return start_s;
}

}  // namespace

Result<RenderCompareReport> RenderCompare(const RenderCompareOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  g_cancel = false;
  RenderCompareOptions o = options;
  HW_RETURN_IF_ERROR(CheckOptions(o));
  RenderCompareReport report;
  if (o.out_dir.empty()) o.out_dir = fs::path("out") / o.story.stem();
  report.out_dir = o.out_dir;

  // 1. Everything that can fail on bad input, before any rendering.
  HW_ASSIGN_OR_RETURN(Inputs in, LoadInputs(o, report));
  report.audio_duration_s = static_cast<double>(in.story_samples) / in.story_rate_hz;
  report.segments = PlanSegments(in.story_samples, in.story_rate_hz, o.start_s, o.segment_s, o.fps);
  if (report.segments.empty()) {
    return InvalidInput(o.story.string(),
                        "is shorter than --start-s (" + FormatDouble(o.start_s) + " s)",
                        "choose an earlier start");
  }
  const double end_s = report.segments.back().start_s + report.segments.back().duration_s;
  HW_RETURN_IF_ERROR(CheckMotionCovers(o, in, end_s));
  HW_RETURN_IF_ERROR(CheckWritableDir(o.out_dir));
  const Json settings = Settings(o, in);

  // 2. Which files are missing; segments with nothing missing are skipped entirely.
  struct SegmentWork {
    SegmentPlan seg;
    std::vector<PlannedFile> files;
    bool any_missing = false;
  };
  std::vector<SegmentWork> work;
  for (const SegmentPlan& seg : report.segments) {
    SegmentWork w{seg, PlanFiles(o, seg), false};
    if (!o.force)
      HW_RETURN_IF_ERROR(CheckExistingManifest(o.out_dir / seg.name / "manifest.json", settings));
    for (PlannedFile& f : w.files) {
      // Kept only when the file itself is a complete MP4 of the segment's length: the
      // manifest alone does not prove that (a file may have been truncated since).
      f.file.made = o.force || !CompleteVideo(o.out_dir / f.file.path, seg.duration_s);
      w.any_missing |= f.file.made;
    }
    if (!fs::exists(o.out_dir / seg.name / "manifest.json")) w.any_missing = true;
    work.push_back(std::move(w));
  }

  // 3. Features and one curve per system over the whole story. The renderers come after:
  // the features' buffers of a long story (about 0.5 GB for an hour) and the renderers
  // (about 115 MiB each) are then never alive together.
  HW_ASSIGN_OR_RETURN(auto curves, ComputeCurves(o, in, report));
  ReleaseFreeHeap();
  HW_ASSIGN_OR_RETURN(Renderers renderers, CreateRenderers(o, in));

  // 4. Segments: render each system once per frame, feed every file that shows it.
  int64_t total_frames = 0;
  for (const auto& w : work) {
    if (w.any_missing) total_frames += w.seg.num_frames;
  }
  ProgressReporter progress("render-compare", total_frames, "frames");
  for (SegmentWork& w : work) {
    const SegmentPlan& seg = w.seg;
    const fs::path seg_dir = o.out_dir / seg.name;
    for (const PlannedFile& f : w.files) report.files.push_back(f.file);
    if (!w.any_missing) {
      LogInfo("render-compare: " + seg_dir.string() + " is complete; kept (use --force to redo)");
      continue;
    }
    Waveform seg_audio;
    {
      StageTimer t(&report.decode_s);
      HW_ASSIGN_OR_RETURN(seg_audio, SegmentAudio(o, *in.story_audio, seg));
    }
    HW_RETURN_IF_ERROR(RenderVideos(o, seg_audio, renderers, curves, seg, w.files, o.out_dir,
                                    /*overlay=*/"", progress, report));
    report.frames_rendered += seg.num_frames;

    // Curves and the manifest last: a manifest means the segment is complete.
    Json files = Json::array();
    for (const System& s : o.systems) {
      const std::string rel = seg.name + "/curves/" + s.name + ".csv";
      HW_RETURN_IF_ERROR(
          WriteCurveCsv(o.out_dir / rel, Slice(curves[s.name], seg.start_s, seg.duration_s)));
      OutputFile cf{rel, "curve", {s.name}, true};
      report.files.push_back(cf);
    }
    for (const PlannedFile& f : w.files) {
      Json jf;
      jf["file"] = fs::path(f.file.path).filename().string();
      jf["kind"] = f.file.kind;
      if (f.shows.size() == 1) {
        jf["system"] = f.file.systems[0];
      } else {
        jf["left"] = f.file.systems[0];
        jf["right"] = f.file.systems[1];
      }
      jf["width_px"] = o.width_px * static_cast<int>(f.shows.size());
      jf["height_px"] = o.height_px;
      files.push_back(jf);
    }
    for (const System& s : o.systems) {
      files.push_back({{"file", "curves/" + s.name + ".csv"},
                       {"kind", "curve"},
                       {"system", s.name},
                       {"rate_hz", curves[s.name].rate_hz},
                       {"columns", "time_s,rx,ry,rz (radians, head relative to torso)"}});
    }
    Json m;
    m["manifest_version"] = kManifestVersion;
    m["software"] = {{"name", "headwarp"}, {"version", kVersion}, {"git_revision", kGitRevision}};
    m["settings"] = settings;
    m["story"] = {{"path", o.story.string()},
                  {"sha256", in.story_sha256},
                  {"sample_rate_hz", in.story_rate_hz},
                  {"duration_s", report.audio_duration_s}};
    m["segment"] = {{"index", seg.index},
                    {"start_s", seg.start_s},
                    {"duration_s", seg.duration_s},
                    {"first_sample", seg.first_sample},
                    {"num_samples", seg.num_samples},
                    {"video_frames", seg.num_frames},
                    {"video_duration_s", static_cast<double>(seg.num_frames) / o.fps}};
    Json systems = Json::array();
    for (const System& s : o.systems) systems.push_back(s.name);
    m["systems"] = systems;
    m["seed"] = o.seed;
    m["scene"] = {{"path", in.scene_path.string()}, {"sha256", in.scene_sha256}};
    for (const auto& [name, synth] : in.synthesizers) {
      m[std::string(SourceName(synth.source())) + "_model"] = {
          {"path", synth.model_path().string()}, {"sha256", synth.model_sha256()}};
    }
    if (Find(o.systems, SystemSource::kNatural)) {
      m["mocap"] = {{"path", o.mocap.string()}, {"sha256", in.mocap_sha256}};
    }
    if (!in.motion_files.empty()) {
      Json motion = Json::object();
      for (const auto& [name, file] : in.motion_files) {
        motion[name] = {{"path", file.first.string()}, {"sha256", file.second}};
      }
      m["motion_files"] = motion;
    }
    m["files"] = files;
    HW_RETURN_IF_ERROR(WriteFileAtomic(seg_dir / "manifest.json", m.dump(2) + "\n"));
    OutputFile mf{seg.name + "/manifest.json", "manifest", {}, true};
    report.files.push_back(mf);
  }
  progress.Finish();
  report.total_s = Seconds(t_start);
  return report;
}

std::string StimulusRendererId() {
  const RenderCompareOptions d;
  return "headwarp-renderer|crf=" + std::to_string(d.crf) + "|preset=" + d.x264_preset +
         "|x264_threads=" + std::to_string(d.x264_threads);
}

Status RenderStimulus(const StimulusRequest& r) {
  RenderCompareOptions o;
  o.story = r.story;
  o.mocap = r.mocap;
  if (r.systems.empty() || r.systems.size() > 2) {
    return InvalidInput({}, "a stimulus shows one or two systems");
  }
  o.systems = r.systems;
  o.scene = r.scene;
  o.start_s = r.start_s;
  o.segment_s = r.duration_s;
  o.seed = r.seed;
  o.fps = r.fps;
  o.width_px = r.width_px;
  o.height_px = r.height_px;
  o.pad = r.pad;
  o.motion_read = r.motion_read;
  o.threads = r.threads;
  o.out_dir = r.output.parent_path().empty() ? fs::path(".") : r.output.parent_path();
  if (r.level_reference) {
    if (r.match_level.size() != r.systems.size()) {
      return InvalidInput({}, "match_level needs one flag per system of the stimulus");
    }
    // Loaded and computed like a shown system, but never rendered.
    System reference = *r.level_reference;
    reference.name = kLevelReference;
    o.systems.push_back(reference);
  }
  HW_RETURN_IF_ERROR(CheckOptions(o));
  RenderCompareReport report;
  HW_ASSIGN_OR_RETURN(Inputs in, LoadInputs(o, report));
  auto segments = PlanSegments(in.story_samples, in.story_rate_hz, o.start_s, o.segment_s, o.fps);
  if (segments.empty()) {
    return InvalidInput(o.story.string(),
                        "is shorter than the stimulus start " + FormatDouble(o.start_s) + " s");
  }
  const SegmentPlan seg = segments.front();
  HW_RETURN_IF_ERROR(CheckMotionCovers(o, in, seg.start_s + seg.duration_s));
  HW_RETURN_IF_ERROR(CheckWritableDir(o.out_dir));
  HW_ASSIGN_OR_RETURN(auto curves, ComputeCurves(o, in, report));
  ReleaseFreeHeap();
  PlannedFile f;
  f.file.path = r.output.filename().string();
  f.file.kind = r.systems.size() == 1 ? "single" : "side_by_side";
  f.file.made = true;
  for (const System& s : r.systems) f.shows.push_back(s.name);
  std::map<std::string, double> curve_start_s;
  if (r.level_reference) {
    HW_ASSIGN_OR_RETURN(curve_start_s, MatchLevels(r, seg, curves));
  }
  HW_ASSIGN_OR_RETURN(Renderers renderers, CreateRenderers(o, in, f.shows));
  ProgressReporter progress(r.output.filename().string(), seg.num_frames, "frames");
  progress.set_enabled(false);  // the job pool reports overall progress
  HW_ASSIGN_OR_RETURN(const Waveform seg_audio, SegmentAudio(o, *in.story_audio, seg));
  return RenderVideos(o, seg_audio, renderers, curves, seg, {f}, o.out_dir, r.overlay_text,
                      progress, report, curve_start_s);
}

}  // namespace headwarp::pipeline
