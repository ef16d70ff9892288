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
#include "core/log.h"
#include "core/progress.h"
#include "core/version.h"
#include "core/waveform.h"
#include "media/audio.h"
#include "media/mp4_writer.h"
#include "media/yuv.h"
#include "render/compose.h"
#include "render/renderer.h"
#include "render/scene_config.h"
#include "synth/baseline/framewise.h"
#include "synth/features/extract.h"
#include "synth/model/template_model.h"
#include "synth/motion/motion_io.h"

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
bool CancelRequested() { return g_cancel; }

std::string_view SystemName(System s) {
  switch (s) {
    case System::kTemplate:
      return "template";
    case System::kFramewise:
      return "framewise";
    case System::kNatural:
      return "natural";
  }
  return "?";
}

Result<System> ParseSystem(std::string_view name) {
  for (System s : {System::kTemplate, System::kFramewise, System::kNatural}) {
    if (name == SystemName(s)) return s;
  }
  return InvalidInput({}, "unknown system '" + std::string(name) + "'",
                      "use template, framewise or natural");
}

Result<std::vector<System>> ParseSystemList(std::string_view text) {
  std::vector<System> out;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t comma = text.find(',', pos);
    if (comma == std::string_view::npos) comma = text.size();
    HW_ASSIGN_OR_RETURN(System s, ParseSystem(text.substr(pos, comma - pos)));
    for (System seen : out) {
      if (seen == s) {
        return InvalidInput({}, "system '" + std::string(SystemName(s)) + "' is listed twice");
      }
    }
    out.push_back(s);
    pos = comma + 1;
  }
  if (out.empty()) return InvalidInput({}, "no systems given");
  return out;
}

fs::path ResourceRoot() {
  if (const char* home = std::getenv("HEADWARP_HOME"); home != nullptr && *home != '\0') {
    return home;
  }
  return HEADWARP_SOURCE_ROOT;
}

std::vector<SegmentPlan> PlanSegments(int64_t total_samples, double sample_rate_hz, double start_s,
                                      double segment_s, double fps) {
  std::vector<SegmentPlan> out;
  if (total_samples <= 0 || !(segment_s > 0) || !(sample_rate_hz > 0)) return out;
  const auto boundary = [&](int k) {
    return static_cast<int64_t>(std::llround((start_s + k * segment_s) * sample_rate_hz));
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
  fs::path scene_path, model_path, baseline_path;
  std::string scene_sha256, model_sha256, baseline_sha256, mocap_sha256;
  std::optional<model::TemplateModel> template_model;
  std::optional<baseline::FramewiseModel> framewise_model;
  std::optional<RotationCurve> natural;
};

bool Uses(const std::vector<System>& systems, System s) {
  for (System x : systems) {
    if (x == s) return true;
  }
  return false;
}

Status CheckOptions(const RenderCompareOptions& o) {
  if (o.systems.empty()) return InvalidInput({}, "no systems to render", "name at least one");
  if (!(o.segment_s > 0) || !std::isfinite(o.segment_s)) {
    return InvalidInput({}, "--segment-s must be a positive number of seconds");
  }
  if (!(o.start_s >= 0) || !std::isfinite(o.start_s)) {
    return InvalidInput({}, "--start-s must be >= 0");
  }
  if (!(o.fps > 0 && o.fps <= 120)) return InvalidInput({}, "--fps must be in (0, 120]");
  if (o.width_px <= 0 || o.height_px <= 0 || o.width_px % 2 != 0 || o.height_px % 2 != 0) {
    return InvalidInput({}, "--size must be two positive even numbers, e.g. 640x720",
                        "H.264 in yuv420p needs even sizes");
  }
  if (Uses(o.systems, System::kNatural) && o.mocap.empty()) {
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

  const fs::path root = ResourceRoot();
  in.scene_path = o.scene.empty() ? root / "scenes/default.json" : o.scene;
  HW_ASSIGN_OR_RETURN(in.scene, render::LoadSceneConfig(in.scene_path));
  HW_ASSIGN_OR_RETURN(in.scene_sha256, Hash(in.scene_path));

  if (Uses(o.systems, System::kTemplate)) {
    in.model_path = o.model.empty() ? root / "models/default.json" : o.model;
    HW_ASSIGN_OR_RETURN(auto m, model::TemplateModel::Load(in.model_path));
    in.template_model = std::move(m);
    HW_ASSIGN_OR_RETURN(in.model_sha256, Hash(in.model_path));
  }
  if (Uses(o.systems, System::kFramewise)) {
    in.baseline_path = o.baseline_model.empty() ? root / "models/framewise.json" : o.baseline_model;
    HW_ASSIGN_OR_RETURN(auto m, baseline::FramewiseModel::Load(in.baseline_path));
    in.framewise_model = std::move(m);
    HW_ASSIGN_OR_RETURN(in.baseline_sha256, Hash(in.baseline_path));
  }
  if (Uses(o.systems, System::kNatural)) {
    HW_ASSIGN_OR_RETURN(auto curve, motion::ReadMotion(o.mocap));
    if (curve.empty()) return InvalidInput(o.mocap.string(), "has no motion frames");
    in.natural = std::move(curve);
    HW_ASSIGN_OR_RETURN(in.mocap_sha256, Hash(o.mocap));
  }
  return in;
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
  s["model_sha256"] = in.model_sha256;
  s["baseline_model_sha256"] = in.baseline_sha256;
  s["mocap_sha256"] = in.mocap_sha256;
  s["pad"] = o.pad;
  return s;
}

// Files of one segment, in a fixed order: singles, then pairs (each unordered pair in both
// orders), then curves.
struct PlannedFile {
  OutputFile file;
  std::vector<System> shows;  // 1 (single) or 2 (left, right)
};

std::vector<PlannedFile> PlanFiles(const RenderCompareOptions& o, const SegmentPlan& seg) {
  std::vector<PlannedFile> files;
  const std::string dir = seg.name + "/";
  if (o.make_single) {
    for (System s : o.systems) {
      PlannedFile f;
      f.file.path = dir + std::string(SystemName(s)) + ".mp4";
      f.file.kind = "single";
      f.file.systems = {std::string(SystemName(s))};
      f.shows = {s};
      files.push_back(f);
    }
  }
  if (o.make_pairs) {
    for (size_t a = 0; a < o.systems.size(); ++a) {
      for (size_t b = a + 1; b < o.systems.size(); ++b) {
        for (const auto& [l, r] :
             {std::pair{o.systems[a], o.systems[b]}, std::pair{o.systems[b], o.systems[a]}}) {
          PlannedFile f;
          f.file.path =
              dir + std::string(SystemName(l)) + "_vs_" + std::string(SystemName(r)) + ".mp4";
          f.file.kind = "side_by_side";
          f.file.systems = {std::string(SystemName(l)), std::string(SystemName(r))};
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
Result<std::map<System, RotationCurve>> ComputeCurves(const RenderCompareOptions& o, Inputs& in,
                                                      RenderCompareReport& report) {
  features::FeatureTrack track;
  {
    StageTimer t(&report.features_s);
    features::FeatureOptions fo;
    fo.source_name = o.story.string();
    HW_ASSIGN_OR_RETURN(track, features::Extract(std::move(in.speech), fo));
  }
  if (track.size() == 0) {
    return InvalidInput(o.story.string(),
                        "is too short to analyse (shorter than one 25 ms window)");
  }
  std::map<System, RotationCurve> curves;
  StageTimer t(&report.synthesis_s);
  for (System s : o.systems) {
    switch (s) {
      case System::kTemplate: {
        model::SynthesisOptions so;
        so.seed = o.seed;
        HW_ASSIGN_OR_RETURN(curves[s], in.template_model->Synthesize(track, so));
        break;
      }
      case System::kFramewise: {
        HW_ASSIGN_OR_RETURN(curves[s], in.framewise_model->Synthesize(track));
        break;
      }
      case System::kNatural:
        curves[s] = *in.natural;  // At() holds the last pose beyond its end (--pad)
        break;
    }
    HW_RETURN_IF_ERROR(ValidateCurve(curves[s], std::string(SystemName(s)) + " curve"));
  }
  return curves;
}

// One renderer per system: each follows its own curve from frame to frame, so an incremental
// frame only restores and retraces what that head moved since its previous frame (one shared
// renderer would alternate between two heads' regions every frame).
using Renderers = std::map<System, std::unique_ptr<render::Renderer>>;

Result<Renderers> CreateRenderers(const RenderCompareOptions& o, const Inputs& in) {
  render::RenderOptions ro;
  ro.width_px = o.width_px;
  ro.height_px = o.height_px;
  ro.threads = o.threads;
  Renderers renderers;
  for (System s : o.systems) {
    HW_ASSIGN_OR_RETURN(renderers[s], render::Renderer::Create(in.scene, ro));
  }
  return renderers;
}

// Stage 4 for one segment: the files of `files` whose `made` is set, under `out_dir`. Each
// system they show is rendered once per frame; every writer that shows it gets the frame.
Status RenderVideos(const RenderCompareOptions& o, const Waveform& seg_audio, Renderers& renderers,
                    std::map<System, RotationCurve>& curves, const SegmentPlan& seg,
                    const std::vector<PlannedFile>& files, const fs::path& out_dir,
                    const std::string& overlay, ProgressReporter& progress,
                    RenderCompareReport& report) {
  render::LabelStyle label_style;

  std::set<System> needed;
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
    for (System s : f.shows) needed.insert(s);
  }

  // Each shown system: its rendered frame and, without an overlay, that frame converted to
  // yuv420p once for every file that shows it (the side-by-side files tile the planes).
  const std::vector<System> shown(needed.begin(), needed.end());
  const bool tiles = overlay.empty();
  std::vector<ImageU8> frames(shown.size());
  std::vector<media::Yuv420Frame> yuv(shown.size());
  std::vector<media::YuvConverter> converters(shown.size());
  std::vector<Status> converted(shown.size());
  auto slot = [&](System s) {
    return static_cast<size_t>(std::find(shown.begin(), shown.end(), s) - shown.begin());
  };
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
        const System s = shown[k];
        HW_RETURN_IF_ERROR(renderers.at(s)->Render(curves.at(s).At(t), &frames[k]));
        if (o.labels) {
          const std::string name(SystemName(s));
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
      const std::vector<System>& sides = file->shows;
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
      render::DrawLabel(pair_frame, overlay,
                        (pair_frame.width - render::LabelWidthPx(overlay, label_style)) / 2,
                        render::LabelHeightPx(label_style), label_style);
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
  if (in.natural && !o.pad && in.natural->duration_s() + 1.0 / o.fps < end_s) {
    return InvalidInput(o.mocap.string(),
                        "the motion lasts " + FormatDouble(in.natural->duration_s()) +
                            " s but the segments to render end at " + FormatDouble(end_s) + " s",
                        "give motion covering the audio, a shorter --segment-s, or --pad to "
                        "hold the last pose");
  }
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
      f.file.made = o.force || !fs::exists(o.out_dir / f.file.path);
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
    for (System s : o.systems) {
      const std::string rel = seg.name + "/curves/" + std::string(SystemName(s)) + ".csv";
      HW_RETURN_IF_ERROR(
          WriteCurveCsv(o.out_dir / rel, Slice(curves[s], seg.start_s, seg.duration_s)));
      OutputFile cf{rel, "curve", {std::string(SystemName(s))}, true};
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
    for (System s : o.systems) {
      files.push_back({{"file", "curves/" + std::string(SystemName(s)) + ".csv"},
                       {"kind", "curve"},
                       {"system", SystemName(s)},
                       {"rate_hz", curves[s].rate_hz},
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
    for (System s : o.systems) systems.push_back(SystemName(s));
    m["systems"] = systems;
    m["seed"] = o.seed;
    m["scene"] = {{"path", in.scene_path.string()}, {"sha256", in.scene_sha256}};
    if (in.template_model) {
      m["template_model"] = {{"path", in.model_path.string()}, {"sha256", in.model_sha256}};
    }
    if (in.framewise_model) {
      m["framewise_model"] = {{"path", in.baseline_path.string()}, {"sha256", in.baseline_sha256}};
    }
    if (in.natural) m["mocap"] = {{"path", o.mocap.string()}, {"sha256", in.mocap_sha256}};
    m["files"] = files;
    HW_RETURN_IF_ERROR(WriteFileAtomic(seg_dir / "manifest.json", m.dump(2) + "\n"));
    OutputFile mf{seg.name + "/manifest.json", "manifest", {}, true};
    report.files.push_back(mf);
  }
  progress.Finish();
  report.total_s = Seconds(t_start);
  return report;
}

Status RenderStimulus(const StimulusRequest& r) {
  RenderCompareOptions o;
  o.story = r.story;
  o.mocap = r.mocap;
  HW_ASSIGN_OR_RETURN(System left, ParseSystem(r.left_system));
  o.systems = {left};
  if (!r.right_system.empty()) {
    HW_ASSIGN_OR_RETURN(System right, ParseSystem(r.right_system));
    if (right == left) return InvalidInput({}, "a pair needs two different systems");
    o.systems.push_back(right);
  }
  for (size_t k = 0; k < o.systems.size(); ++k) {
    const fs::path& model = k == 0 ? r.left_model : r.right_model;
    if (model.empty()) continue;
    if (o.systems[k] == System::kNatural) {
      return InvalidInput(model.string(), "a model was given for the natural (mocap) system");
    }
    (o.systems[k] == System::kTemplate ? o.model : o.baseline_model) = model;
  }
  o.start_s = r.start_s;
  o.segment_s = r.duration_s;
  o.seed = r.seed;
  o.fps = r.fps;
  o.threads = r.threads;
  o.out_dir = r.output.parent_path().empty() ? fs::path(".") : r.output.parent_path();
  HW_RETURN_IF_ERROR(CheckOptions(o));
  RenderCompareReport report;
  HW_ASSIGN_OR_RETURN(Inputs in, LoadInputs(o, report));
  auto segments = PlanSegments(in.story_samples, in.story_rate_hz, o.start_s, o.segment_s, o.fps);
  if (segments.empty()) {
    return InvalidInput(o.story.string(),
                        "is shorter than the stimulus start " + FormatDouble(o.start_s) + " s");
  }
  const SegmentPlan seg = segments.front();
  if (in.natural && in.natural->duration_s() + 1.0 / o.fps < seg.start_s + seg.duration_s) {
    return InvalidInput(o.mocap.string(), "the motion ends before the stimulus does");
  }
  HW_RETURN_IF_ERROR(CheckWritableDir(o.out_dir));
  HW_ASSIGN_OR_RETURN(auto curves, ComputeCurves(o, in, report));
  ReleaseFreeHeap();
  HW_ASSIGN_OR_RETURN(Renderers renderers, CreateRenderers(o, in));
  PlannedFile f;
  f.file.path = r.output.filename().string();
  f.file.kind = o.systems.size() == 1 ? "single" : "side_by_side";
  f.file.made = true;
  f.shows = o.systems;
  ProgressReporter progress(r.output.filename().string(), seg.num_frames, "frames");
  progress.set_enabled(false);  // the job pool reports overall progress
  HW_ASSIGN_OR_RETURN(const Waveform seg_audio, SegmentAudio(o, *in.story_audio, seg));
  return RenderVideos(o, seg_audio, renderers, curves, seg, {f}, o.out_dir, r.overlay_text,
                      progress, report);
}

}  // namespace headwarp::pipeline
