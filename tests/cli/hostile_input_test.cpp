// End-to-end regression tests of hostile input (label e2e): bad but realistic input given to the
// CLI never aborts, hangs, allocates without bound or leaves a partial file. Every reproducer
// is generated here; each test asserts the exit code of the contract (docs/reliability.md:
// 0 ok, 1 usage, 2 bad input, 3 internal error) and the message naming the file and field.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/csv.h"
#include "core/file_util.h"
#include "study/mp4_check.h"
#include "synth/motion/npy.h"
#include "tests/common/test_support.h"

namespace headwarp {
namespace {

using ::headwarp::testing::CommandResult;
using ::headwarp::testing::RunCommand;
using ::headwarp::testing::SourceDir;
using ::headwarp::testing::TempDir;
using ::headwarp::testing::WriteText;
namespace fs = std::filesystem;

// The CLI under test: this build's (tests/cli/CMakeLists.txt), or $HEADWARP_CLI (e.g. another
// build, to show that a test fails there).
std::string Cli() {
  if (const char* env = std::getenv("HEADWARP_CLI")) return env;
  return HEADWARP_CLI_PATH;
}

// Runs the CLI with a hard wall-clock bound (a hang is a failure, not a stuck CI job) and an
// address-space bound (an unbounded allocation fails fast instead of swapping the machine).
CommandResult RunCli(const std::string& args, int seconds = 120) {
  return RunCommand("ulimit -v 6000000; timeout -s KILL " + std::to_string(seconds) + " " + Cli() +
                    " " + args);
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// The "error:" line of a command's output (warnings may name other files).
std::string ErrorLine(const std::string& output) {
  const size_t at = output.find("error:");
  if (at == std::string::npos) return {};
  const size_t end = output.find('\n', at);
  return output.substr(at, end == std::string::npos ? std::string::npos : end - at);
}

// A three-joint BVH (Hips -> Spine -> Head, ZXY rotations) with `frames` rows of a slow nod;
// `frames_line` and `time_line` replace the MOTION header values when not empty.
std::string Bvh(int frames, const std::string& frames_line = {},
                const std::string& time_line = {}) {
  std::string s =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n"
      " JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT Head\n  {\n   OFFSET 0 10 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "   End Site\n   {\n    OFFSET 0 5 0\n   }\n  }\n }\n}\nMOTION\n";
  s += frames_line.empty() ? "Frames: " + std::to_string(frames) + "\n" : frames_line + "\n";
  s += time_line.empty() ? "Frame Time: 0.01\n" : time_line + "\n";
  for (int i = 0; i < frames; ++i) {
    s += "0 0 0 0 0 0 " + std::to_string(2 * std::sin(i * 0.13)) + " " +
         std::to_string(5 * std::sin(i * 0.05) + std::sin(i * 0.31)) + " " +
         std::to_string(3 * std::sin(i * 0.031) + 0.5 * std::sin(i * 0.4)) + "\n";
  }
  return s;
}

// Mono IEEE-float WAV of speech-like tones (a 120-220 Hz glide with harmonics, syllable
// envelopes) scaled to `peak`.
void WriteFloatWav(const fs::path& path, int rate_hz, double seconds, double peak) {
  const auto n = static_cast<int64_t>(seconds * rate_hz);
  std::vector<float> x(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    const double t = double(i) / rate_hz;
    const double f0 = 170 + 50 * std::sin(2 * M_PI * 0.7 * t);
    const double env = std::max(0.0, std::sin(2 * M_PI * 2.5 * t));
    double v = 0;
    for (int h = 1; h <= 4; ++h) v += std::sin(2 * M_PI * h * f0 * t) / h;
    x[static_cast<size_t>(i)] = static_cast<float>(peak * 0.5 * env * v);
  }
  std::string b = "RIFF";
  auto u32 = [&](uint32_t v) { b.append(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { b.append(reinterpret_cast<const char*>(&v), 2); };
  u32(static_cast<uint32_t>(36 + 4 * n));
  b += "WAVEfmt ";
  u32(16);
  u16(3);  // IEEE float
  u16(1);
  u32(static_cast<uint32_t>(rate_hz));
  u32(static_cast<uint32_t>(rate_hz * 4));
  u16(4);
  u16(32);
  b += "data";
  u32(static_cast<uint32_t>(4 * n));
  b.append(reinterpret_cast<const char*>(x.data()), x.size() * 4);
  WriteText(path, b);
}

std::string Scene() { return (SourceDir() / "scenes" / "default.json").string(); }

// The default scene with its camera moved to `position` (gltf path made absolute).
std::string SceneWithCamera(const TempDir& dir, const std::string& position) {
  auto text = ReadFile(Scene());
  EXPECT_TRUE(text.ok());
  std::string s = *text;
  const std::string glb = "\"gltf\": \"default_head.glb\"";
  s.replace(s.find(glb), glb.size(),
            "\"gltf\": \"" + (SourceDir() / "scenes" / "default_head.glb").string() + "\"");
  const size_t cam = s.find("\"position\"", s.find("\"camera\""));
  const size_t open = s.find('[', cam), close = s.find(']', cam);
  s.replace(open, close - open + 1, position);
  const auto path = dir / "scene.json";
  WriteText(path, s);
  return path.string();
}

std::string CorpusWith(const TempDir& dir, const std::string& bvh) {
  WriteFloatWav(dir / "a.wav", 16000, 3.0, 0.5);
  WriteFloatWav(dir / "b.wav", 16000, 3.0, 0.5);
  WriteText(dir / "good.bvh", Bvh(300));
  WriteText(dir / "bad.bvh", bvh);
  WriteText(dir / "corpus.json",
            R"({"format": "headwarp-corpus", "version": 1, "name": "t", "items": [
                {"id": "good", "audio": "a.wav", "motion": "good.bvh"},
                {"id": "bad", "audio": "b.wav", "motion": "bad.bvh"}]})");
  return (dir / "corpus.json").string();
}

// Finding 1: a worker's exception (bad BVH in a corpus) aborted train, train-framewise and
// evaluate with SIGABRT; with one thread it was exit 3.
TEST(HostileInput, CorpusWithAbsurdBvhFrameCountIsBadInputOnAnyThreadCount) {
  TempDir dir;
  const std::string corpus = CorpusWith(dir, Bvh(1, "Frames: 99999999999999999999"));
  for (const std::string threads : {"1", "2"}) {
    const auto r =
        RunCli("train " + corpus + " -o " + (dir / "m.json").string() + " --threads " + threads);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_TRUE(Contains(r.output, "bad.bvh")) << r.output;
    EXPECT_TRUE(Contains(r.output, "Frames:")) << r.output;
    const auto f = RunCli("train-framewise " + corpus + " -o " + (dir / "f.json").string() +
                          " --threads " + threads);
    EXPECT_EQ(f.exit_code, 2) << f.output;
  }
  EXPECT_FALSE(fs::exists(dir / "m.json"));
  EXPECT_FALSE(fs::exists(dir / "m.json.part"));
}

TEST(HostileInput, BvhFrameTimeIsCheckedBeforeResampling) {
  TempDir dir;
  for (const std::string ft : {"1e10", "1e300", "1000"}) {
    WriteText(dir / "ft.bvh", Bvh(40, {}, "Frame Time: " + ft));
    const auto r =
        RunCli("convert-motion " + (dir / "ft.bvh").string() + " -o " + (dir / "out.csv").string());
    EXPECT_EQ(r.exit_code, 2) << ft << ": " << r.output;
    EXPECT_TRUE(Contains(r.output, "Frame Time")) << r.output;
    // Message item 8: the input is named, not the output.
    EXPECT_TRUE(Contains(r.output, "ft.bvh")) << r.output;
    EXPECT_FALSE(Contains(r.output, "out.csv")) << r.output;
    EXPECT_FALSE(fs::exists(dir / "out.csv"));
  }
  // Frames beyond what the file can hold (and >= 2^63) are refused before any reservation.
  WriteText(dir / "many.bvh", Bvh(2, "Frames: 9300000000000000000"));
  const auto r =
      RunCli("convert-motion " + (dir / "many.bvh").string() + " -o " + (dir / "out.csv").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "Frames:")) << r.output;
}

// Finding 1: Embree asserted on a camera 9.2e18 m away.
TEST(HostileInput, AbsurdCameraPositionIsBadInput) {
  TempDir dir;
  for (const std::string pos : {"[0, 1.6, 9.2e18]", "[0, 1.6, 1e30]"}) {
    const std::string scene = SceneWithCamera(dir, pos);
    const auto r = RunCli("render --scene " + scene + " --pose 0,0,0 --width 32 --height 32 -o " +
                          (dir / "x.png").string());
    EXPECT_EQ(r.exit_code, 2) << pos << ": " << r.output;
    EXPECT_TRUE(Contains(r.output, "scene.json")) << r.output;
    EXPECT_TRUE(Contains(r.output, "camera")) << r.output;
    EXPECT_FALSE(fs::exists(dir / "x.png"));
  }
}

// Finding 3: absurd poses asked CoverageGrid for 0x3fffffff00000001 bytes.
TEST(HostileInput, AbsurdPosesAreBadInput) {
  TempDir dir;
  for (const std::string pose : {"1e308,0,0", "1e200,1e200,1e200"}) {
    const auto r = RunCli("render --scene " + Scene() + " --pose " + pose +
                          " --width 32 --height 32 -o " + (dir / "x.png").string());
    EXPECT_EQ(r.exit_code, 2) << pose << ": " << r.output;
    EXPECT_TRUE(Contains(r.output, "--pose")) << r.output;
    EXPECT_FALSE(fs::exists(dir / "x.png"));
  }
}

// Finding 6: unchecked render flags.
TEST(HostileInput, RenderFlagsAreChecked) {
  TempDir dir;
  const std::string out = " -o " + (dir / "x.png").string();
  const std::string base = "render --scene " + Scene();
  for (const std::string flags :
       {"--pose 0,0,0 --width -5 --height 10", "--pose 0,0,0 --width 1 --height 1",
        "--pose 0,0,0,0 --width 32 --height 32", "--pose 0,0,0,abc --width 32 --height 32",
        "--pose 0,0,0 --width 16384 --height 16384"}) {
    const auto r = RunCli(base + " " + flags + out);
    EXPECT_EQ(r.exit_code, 2) << flags << ": " << r.output;
    EXPECT_FALSE(fs::exists(dir / "x.png")) << flags;
  }
}

// Finding 3: a 1e999 literal in a scene was an internal error naming no file.
TEST(HostileInput, OutOfRangeJsonNumberInASceneNamesTheFile) {
  TempDir dir;
  WriteText(dir / "s.json", R"({"gltf": "x.glb", "width_px": 1e999})");
  const auto r = RunCli("render --scene " + (dir / "s.json").string() + " --pose 0,0,0 -o " +
                        (dir / "x.png").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "s.json")) << r.output;
}

// Finding 3: a 1 Hz "audio" file of 100 samples was taken as 100 s of speech.
TEST(HostileInput, AbsurdAudioSampleRateIsBadInput) {
  TempDir dir;
  WriteFloatWav(dir / "slow.wav", 1, 100, 0.5);
  const auto r =
      RunCli("features " + (dir / "slow.wav").string() + " -o " + (dir / "f.csv").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "slow.wav")) << r.output;
  EXPECT_TRUE(Contains(r.output, "sample rate")) << r.output;
  EXPECT_FALSE(fs::exists(dir / "f.csv"));
}

// Finding 3: analyze --bootstrap 2000000000 ran without bound.
TEST(HostileInput, BootstrapCountIsCapped) {
  TempDir dir;
  WriteText(dir / "a.csv", "participant,trial,choice\n");
  WriteText(dir / "key.json", "{}");
  const auto r =
      RunCli("analyze " + (dir / "a.csv").string() + " --key " + (dir / "key.json").string() +
                 " -o " + (dir / "out").string() + " --bootstrap 2000000000 --no-plot",
             60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "--bootstrap")) << r.output;
}

// The sweep (tests/hostile/sweep.py): an analysis rate of inf or 2^31 Hz made evaluate-motion
// resample without bound (exit 3 "vector::reserve", or a 2^31-frame allocation).
TEST(HostileInput, AnalysisRateIsBounded) {
  TempDir dir;
  WriteFloatWav(dir / "a.wav", 16000, 2.0, 0.5);
  std::string csv = "time_s,rx,ry,rz\n";
  for (int i = 0; i < 200; ++i) {
    csv += std::to_string(i / 100.0) + ",0," + std::to_string(0.1 * std::sin(i * 0.05)) + ",0\n";
  }
  WriteText(dir / "n.csv", csv);
  for (const std::string rate : {"inf", "1e999", "99999999999999999999", "2147483648"}) {
    const auto r = RunCli("evaluate-motion " + (dir / "a.wav").string() + " --natural " +
                          (dir / "n.csv").string() + " -o " + (dir / "em").string() +
                          " --analysis-rate-hz " + rate);
    EXPECT_EQ(r.exit_code, 2) << rate << ": " << r.output;
    EXPECT_TRUE(Contains(r.output, "--analysis-rate-hz")) << r.output;
  }
}

// Values CLI11 checks itself (a range, an existing file) are bad input like any other value
// over a limit: exit 2 on one line naming the flag. A malformed command line stays exit 1.
TEST(HostileInput, FlagValuesCli11RefusesAreExitTwo) {
  TempDir dir;
  WriteFloatWav(dir / "a.wav", 16000, 1.0, 0.5);
  struct Case {
    std::string args, flag;
  };
  const std::vector<Case> cases = {
      {"render-compare " + (dir / "a.wav").string() + " -o " + (dir / "rc").string() +
           " --x264-threads 99",
       "--x264-threads"},
      {"stimuli plan " + (dir / "missing.json").string() + " -o " + (dir / "p").string(),
       "missing.json"},
  };
  for (const Case& c : cases) {
    const auto r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.output;
    EXPECT_TRUE(Contains(r.output, c.flag)) << r.output;
    EXPECT_TRUE(Contains(r.output, "error: invalid input: ")) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir / "rc")) << c.args;
  }
  EXPECT_EQ(RunCli("render-compare --x264-threads").exit_code, 1);
}

// The sweep listed exit-2 messages that quoted a bad flag value without naming the flag
// ("options: F0 range ...", "unknown template shape 'x'", ...), and -1e308 printed with %f as
// 300 digits. Every flag a library function interprets is checked before the command runs,
// and its message names the flag.
TEST(HostileInput, BadFlagValuesAreNamedOnOneShortLine) {
  TempDir dir;
  const std::string corpus = CorpusWith(dir, Bvh(300));
  WriteText(dir / "a.bvh", Bvh(200));
  const std::string wav = (dir / "a.wav").string(), bvh = (dir / "a.bvh").string();
  const std::string csv = (dir / "out.csv").string(), json = (dir / "out.json").string();
  const std::string folder = (dir / "out").string();
  const std::string model = (SourceDir() / "models" / "default.json").string();
  struct Case {
    std::string args, flag, output;
  };
  const std::vector<Case> cases = {
      {"features " + wav + " -o " + csv + " --tracker abc", "--tracker", csv},
      {"features " + wav + " -o " + csv + " --f0-min-hz=-1e308", "--f0-min-hz", csv},
      {"features " + wav + " -o " + csv + " --f0-max-hz 1e-300", "--f0-max-hz", csv},
      {"features " + wav + " -o " + csv + " --smoothing-frames 0", "--smoothing-frames", csv},
      {"convert-motion " + bvh + " -o " + csv + " --forward up", "--forward", csv},
      {"convert-motion " + bvh + " -o " + csv + " --euler-order abc", "--euler-order", csv},
      {"analyze-motion " + bvh + " -o " + folder + " --shape nan", "--shape", folder},
      {"train " + corpus + " -o " + json + " --shape abc", "--shape", json},
      {"train " + corpus + " -o " + json + " --tracker 0", "--tracker", json},
      {"train-framewise " + corpus + " -o " + json + " --variant 0", "--variant", json},
      {"train-framewise " + corpus + " -o " + json + " --unvoiced 1e999", "--unvoiced", json},
      {"adapt " + model + " --corpus " + corpus + " -o " + json + " --relevance 4,-1",
       "--relevance", json},
  };
  for (const Case& c : cases) {
    const auto r = RunCli(c.args);
    const std::string line = ErrorLine(r.output);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.output;
    EXPECT_TRUE(Contains(line, "invalid input: " + c.flag + ": ")) << c.args << ": " << r.output;
    EXPECT_LT(line.size(), 300u) << line;
    EXPECT_FALSE(fs::exists(c.output)) << c.args;
  }
  const auto f0 = RunCli("features " + wav + " -o " + csv + " --f0-min-hz=-1e308");
  EXPECT_TRUE(Contains(f0.output, "F0 range -1e+308 to 500 Hz")) << f0.output;
}

// adapt's default --sample-seconds 0 ("all of the corpus") and 1e20 converted 1e302 / 1e22
// frames to int64, out of range: the sample was "good[0.00--92233720368547760.00 s]" and held
// nothing. The length is 0 or up to 24 h, and a long one takes each item whole.
TEST(HostileInput, AdaptSampleLengthIsBounded) {
  TempDir dir;
  const std::string corpus = CorpusWith(dir, Bvh(300));
  const std::string base = "adapt " + (SourceDir() / "models" / "default.json").string() +
                           " --corpus " + corpus + " -o " + (dir / "a.json").string();
  for (const std::string flag : {"", " --sample-seconds 0", " --sample-seconds 86400",
                                 " --sample-seconds 4 --relevance 1e999"}) {
    const auto r = RunCli(base + flag);
    const std::string line = ErrorLine(r.output);
    EXPECT_EQ(r.exit_code, 2) << flag << ": " << r.output;
    // Two 3 s items: too short a sample, whole (or its first 4 s), and said so, naming the
    // corpus file and its first item.
    EXPECT_TRUE(Contains(line, corpus + ": good: the adaptation sample has "))
        << flag << ": " << line;
    EXPECT_TRUE(Contains(line, "fewer than 20 s")) << line;
    EXPECT_FALSE(Contains(r.output, "--9")) << r.output;
  }
  for (const std::string s : {"1e20", "-1", "nan", "inf", "86400.5"}) {
    const auto r = RunCli(base + " --sample-seconds=" + s);
    const std::string line = ErrorLine(r.output);
    EXPECT_EQ(r.exit_code, 2) << s << ": " << r.output;
    EXPECT_TRUE(Contains(line, "--sample-seconds: ")) << s << ": " << line;
    EXPECT_TRUE(Contains(line, "up to 86400 (24 h)")) << line;
  }
  EXPECT_FALSE(fs::exists(dir / "a.json"));
  // A frame-wise model without global variance is the model's fault, and named so.
  const std::string framewise = (SourceDir() / "models" / "framewise.json").string();
  const auto no_gv =
      RunCli("adapt " + framewise + " --corpus " + corpus + " -o " + (dir / "a.json").string());
  EXPECT_EQ(no_gv.exit_code, 2) << no_gv.output;
  EXPECT_TRUE(Contains(ErrorLine(no_gv.output), framewise + ": adapting a frame-wise model"))
      << no_gv.output;
  // The default adapts to all of a 30 s corpus (it was an empty sample).
  WriteFloatWav(dir / "long_a.wav", 16000, 15.0, 0.5);
  WriteFloatWav(dir / "long_b.wav", 16000, 15.0, 0.5);
  WriteText(dir / "long.bvh", Bvh(1500));
  WriteText(dir / "long.json",
            R"({"format": "headwarp-corpus", "version": 1, "name": "t", "items": [
                {"id": "a", "audio": "long_a.wav", "motion": "long.bvh"},
                {"id": "b", "audio": "long_b.wav", "motion": "long.bvh"}]})");
  const auto all =
      RunCli("adapt " + (SourceDir() / "models" / "default.json").string() + " --corpus " +
             (dir / "long.json").string() + " -o " + (dir / "a.json").string());
  EXPECT_EQ(all.exit_code, 0) << all.output;
  EXPECT_TRUE(Contains(all.output, " to 30.0 s of 2 item(s) ")) << all.output;
  EXPECT_TRUE(fs::exists(dir / "a.json"));
}

// The sweep: a plan whose videos could not be rendered gave the error line "plan: 1 video(s)
// failed:" and the video and the reason on the lines after it.
TEST(HostileInput, FailedStimulusVideosAreNamedOnTheErrorLine) {
  TempDir dir;
  WriteFloatWav(dir / "a.wav", 16000, 2.0, 0.5);
  WriteFloatWav(dir / "b.wav", 16000, 2.0, 0.5);
  WriteText(dir / "study.json",
            R"({"name": "t", "design": "all_pairs", "participants": 2,
                "comparisons_per_participant": 4, "segment_duration_s": 1,
                "strict_balance": false, "width_px": 64, "height_px": 72,
                "systems": [{"id": "template"}, {"id": "framewise"}],
                "stories": [{"id": "s", "audio": "a.wav", "duration_s": 2},
                            {"id": "t", "audio": "b.wav", "duration_s": 2}]})");
  const fs::path plan = dir / "plan";
  const auto planned =
      RunCli("stimuli plan " + (dir / "study.json").string() + " -o " + plan.string());
  ASSERT_EQ(planned.exit_code, 0) << planned.output;
  // The plan records a scene hash the scene does not have: every video fails at once.
  auto text = ReadFile(plan / "plan.json");
  ASSERT_TRUE(text.ok());
  std::string s = *text;
  const std::string key = "\"scene_sha256\": \"";
  const size_t at = s.find(key);
  ASSERT_NE(at, std::string::npos);
  const std::string sha = s.substr(at + key.size(), 64);
  for (size_t p = s.find(sha); p != std::string::npos; p = s.find(sha, p)) {
    s.replace(p, 64, std::string(64, '0'));
  }
  WriteText(plan / "plan.json", s);
  const auto r = RunCli("stimuli render " + plan.string() + " --jobs 1");
  const std::string line = ErrorLine(r.output);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(line, ": 8 video(s) failed; the first, v")) << line;
  EXPECT_TRUE(Contains(line, "default.json: the file changed since the plan was made")) << line;
  // The other seven, one line each.
  size_t others = 0;
  for (size_t p = r.output.find("stimuli: failed: v"); p != std::string::npos;
       p = r.output.find("stimuli: failed: v", p + 1)) {
    ++others;
  }
  EXPECT_EQ(others, 7u) << r.output;
}

// A small tmpfs mounted for one test (a full disk on demand, or a read-only folder): tests
// run as root in CI; elsewhere the test skips, saying why.
class Mount {
 public:
  Mount(const fs::path& dir, const std::string& options) : dir_(dir) {
    fs::create_directories(dir);
    const auto r = RunCommand("mount -t tmpfs -o " + options + " tmpfs " + dir.string());
    mounted_ = r.exit_code == 0;
    error_ = r.output;
  }
  ~Mount() {
    if (mounted_) (void)RunCommand("umount " + dir_.string());
  }
  bool mounted() const { return mounted_; }
  const std::string& error() const { return error_; }

 private:
  fs::path dir_;
  bool mounted_ = false;
  std::string error_;
};

#define HW_REQUIRE_MOUNT(m)                                    \
  if (!(m).mounted())                                          \
  GTEST_SKIP() << "cannot mount a tmpfs here (" << (m).error() \
               << "); the full-disk and read-only tests need root, as in CI"

// Fills a tmpfs to its last few kilobytes.
void Fill(const fs::path& dir, int leave_kb) {
  (void)RunCommand("dd if=/dev/zero of=" + (dir / "filler").string() +
                   " bs=1k count=100000 2>/dev/null; rm -f " + (dir / "filler").string() +
                   "; dd if=/dev/zero of=" + (dir / "filler").string() +
                   " bs=1k count=" + std::to_string(std::max(0, 1024 - leave_kb)) + " 2>/dev/null");
}

std::vector<std::string> PartFiles(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec);
       it != fs::recursive_directory_iterator(); ++it) {
    if (it->path().extension() == ".part") out.push_back(it->path().string());
  }
  return out;
}

// Finding 4: render --pose, render --curve and analyze's figure on a full disk.
TEST(HostileInput, FullDiskIsBadInputWithoutPartialFiles) {
  TempDir dir;
  Mount disk(dir / "disk", "size=1m");
  HW_REQUIRE_MOUNT(disk);
  Fill(dir / "disk", 2);
  const auto still =
      RunCli("render --scene " + Scene() + " --pose 0,0.3,0 --width 256 --height 256 -o " +
             (dir / "disk" / "x.png").string());
  EXPECT_EQ(still.exit_code, 2) << still.output;
  EXPECT_TRUE(Contains(still.output, "x.png")) << still.output;
  // Message item 8: the final name is reported, not the part file.
  EXPECT_FALSE(Contains(still.output, "x.png.part")) << still.output;
  EXPECT_FALSE(fs::exists(dir / "disk" / "x.png"));
  std::string csv = "time_s,rx,ry,rz\n";
  for (int i = 0; i < 40; ++i)
    csv += std::to_string(i / 25.0) + ",0," + std::to_string(0.01 * i) + ",0\n";
  WriteText(dir / "curve.csv", csv);
  const auto frames =
      RunCli("render --scene " + Scene() + " --curve " + (dir / "curve.csv").string() +
             " --width 256 --height 256 --quality draft -o " + (dir / "disk" / "frames").string());
  EXPECT_EQ(frames.exit_code, 2) << frames.output;
  for (const auto& e : fs::directory_iterator(dir / "disk" / "frames")) {
    EXPECT_GT(fs::file_size(e.path()), 100u) << e.path();  // no empty or truncated frame
  }
  EXPECT_TRUE(PartFiles(dir / "disk").empty());
}

TEST(HostileInput, ReadOnlyOutputFolderIsBadInput) {
  TempDir dir;
  Mount ro(dir / "ro", "ro,size=1m");
  HW_REQUIRE_MOUNT(ro);
  const auto r = RunCli("render --scene " + Scene() + " --pose 0,0,0 --width 32 --height 32 -o " +
                        (dir / "ro" / "x.png").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "x.png")) << r.output;
  WriteText(dir / "m.bvh", Bvh(100));
  const auto c = RunCli("convert-motion " + (dir / "m.bvh").string() + " -o " +
                        (dir / "ro" / "m.csv").string());
  EXPECT_EQ(c.exit_code, 2) << c.output;
  EXPECT_TRUE(Contains(c.output, "m.csv")) << c.output;
}

// Finding 5: a stored npz member with a bad CRC was read as good data.
TEST(HostileInput, NpzStoredMemberWithBadCrcIsBadInput) {
  TempDir dir;
  const std::vector<double> values(20 * 165, 0.01);
  const motion::NpzMember poses{"poses", motion::FormatNpyF8({20, 165}, values)};
  const motion::NpzMember rate{"mocap_frame_rate", motion::FormatNpyF8({}, {30.0})};
  ASSERT_TRUE(motion::WriteNpz(dir / "m.npz", {poses, rate}).ok());
  auto bytes = ReadFile(dir / "m.npz");
  ASSERT_TRUE(bytes.ok());
  std::string b = *bytes;
  // Flip a byte in the middle of the poses' data (stored: the bytes are the array's).
  const size_t at = b.find("poses.npy") + 2000;
  ASSERT_LT(at, b.size());
  b[at] = static_cast<char>(b[at] ^ 0x40);
  WriteText(dir / "bad.npz", b);
  const auto r =
      RunCli("convert-motion " + (dir / "bad.npz").string() + " -o " + (dir / "o.csv").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "CRC")) << r.output;
  EXPECT_FALSE(fs::exists(dir / "o.csv"));
  // Message item 8: an empty archive says so instead of listing nothing.
  WriteText(dir / "empty.npz", std::string("PK\x05\x06", 4) + std::string(18, '\0'));
  const auto e =
      RunCli("convert-motion " + (dir / "empty.npz").string() + " -o " + (dir / "o.csv").string());
  EXPECT_EQ(e.exit_code, 2) << e.output;
  EXPECT_FALSE(Contains(e.output, "it has: \n")) << e.output;
  EXPECT_FALSE(Contains(e.output, "it has: ;")) << e.output;
  EXPECT_TRUE(Contains(e.output, "empty")) << e.output;
}

// Finding 4: analyze left a truncated preferences.png (exit 0) on a full disk.
TEST(HostileInput, AnalyzeFigureOnAFullDiskIsBadInputWithoutPartialFile) {
  TempDir dir;
  for (const std::string id : {"s0", "s1"}) {
    WriteFloatWav(dir / (id + ".wav"), 16000, 2.0, 0.5);
    WriteText(dir / (id + ".bvh"), Bvh(200));
  }
  WriteText(dir / "study.json",
            R"({"name": "t", "design": "paper", "participants": 2,
                "comparisons_per_participant": 4, "segment_duration_s": 1,
                "systems": [{"id": "natural", "source": "mocap"}, {"id": "template"},
                            {"id": "framewise"}],
                "stories": [{"id": "s0", "audio": "s0.wav", "mocap": "s0.bvh", "duration_s": 2},
                            {"id": "s1", "audio": "s1.wav", "mocap": "s1.bvh", "duration_s": 2}]})");
  const auto plan =
      RunCli("stimuli plan " + (dir / "study.json").string() + " -o " + (dir / "plan").string());
  ASSERT_EQ(plan.exit_code, 0) << plan.output;
  auto key = ReadCsv(dir / "plan" / "key.csv");
  ASSERT_TRUE(key.ok()) << key.status().ToString();
  const int tc = key->Column("trial_id"), pc = key->Column("participant");
  ASSERT_GE(tc, 0);
  ASSERT_GE(pc, 0);
  std::string answers = "participant,trial_id,answer\n";
  for (size_t i = 0; i < key->rows.size(); ++i) {
    answers += key->rows[i][pc] + "," + key->rows[i][tc] + "," + (i % 3 ? "left" : "right") + "\n";
  }
  WriteText(dir / "answers.csv", answers);
  const std::string args = "analyze " + (dir / "answers.csv").string() + " --key " +
                           (dir / "plan" / "key.json").string() + " --bootstrap 200 -o ";
  // Where the tables fit but the figure does not: measured on a roomy folder first.
  const auto roomy = RunCli(args + (dir / "roomy").string());
  ASSERT_EQ(roomy.exit_code, 0) << roomy.output;
  if (!fs::exists(dir / "roomy" / "preferences.png")) {
    GTEST_SKIP() << "no figure without python3-matplotlib: " << roomy.output;
  }
  int tables_kb = 4;
  for (const auto& e : fs::directory_iterator(dir / "roomy")) {
    if (e.path().filename() != "preferences.png")
      tables_kb += 4 * int((e.file_size() + 4095) / 4096);
  }
  ASSERT_GT(fs::file_size(dir / "roomy" / "preferences.png"), 4096u * 3);
  Mount disk(dir / "disk", "size=1m");
  HW_REQUIRE_MOUNT(disk);
  Fill(dir / "disk", tables_kb + 4);
  const auto full = RunCli(args + (dir / "disk" / "out").string());
  EXPECT_EQ(full.exit_code, 2) << full.output;
  EXPECT_FALSE(fs::exists(dir / "disk" / "out" / "preferences.png")) << full.output;
  EXPECT_TRUE(PartFiles(dir / "disk").empty());
}

// Finding 7: a glTF buffer URI escaping the model's folder was opened and read.
TEST(HostileInput, GltfUrisOutsideTheModelFolderAreRefused) {
  TempDir dir;
  WriteText(dir / "secret.bin", std::string(4096, 'x'));
  WriteText(
      dir / "model" / "head.gltf",
      R"({"asset": {"version": "2.0"}, "buffers": [{"uri": "../secret.bin", "byteLength": 36}],
                "bufferViews": [{"buffer": 0, "byteLength": 36}],
                "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                               "min": [0, 0, 0], "max": [1, 1, 1]}],
                "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
                "nodes": [{"name": "Head", "mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0})");
  WriteText(dir / "model" / "scene.json",
            R"({"gltf": "head.gltf", "head": {"node": "Head", "pivot": [0, 0, 0]}})");
  const auto r = RunCli("render --scene " + (dir / "model" / "scene.json").string() +
                        " --pose 0,0,0 --width 32 --height 32 -o " + (dir / "x.png").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Contains(r.output, "outside the model's folder")) << r.output;
}

// Finding 7: CSV motion with a 1e-12 s step collapsed 200 rows into one frame; duplicate
// column names were accepted. Message item 8: a binary file's bytes never reach the message.
TEST(HostileInput, CsvMotionStepsColumnsAndBinaryFiles) {
  TempDir dir;
  std::string tiny = "time_s,rx,ry,rz\n";
  for (int i = 0; i < 200; ++i) tiny += std::to_string(i) + "e-12,0,0.1,0\n";
  WriteText(dir / "tiny.csv", tiny);
  const auto t =
      RunCli("convert-motion " + (dir / "tiny.csv").string() + " -o " + (dir / "o.csv").string());
  EXPECT_EQ(t.exit_code, 2) << t.output;
  EXPECT_TRUE(Contains(t.output, "tiny.csv")) << t.output;
  WriteText(dir / "dup.csv", "time_s,rx,ry,rz,rx\n0,0,0,0,1\n0.01,0,0,0,1\n");
  const auto d =
      RunCli("convert-motion " + (dir / "dup.csv").string() + " -o " + (dir / "o.csv").string());
  EXPECT_EQ(d.exit_code, 2) << d.output;
  EXPECT_TRUE(Contains(d.output, "'rx'")) << d.output;
  std::string bin = "time_s,rx,ry,rz\n";
  for (int i = 0; i < 512; ++i) bin += static_cast<char>(i * 37 % 256);
  WriteText(dir / "bin.csv", bin);
  const auto b =
      RunCli("convert-motion " + (dir / "bin.csv").string() + " -o " + (dir / "o.csv").string());
  EXPECT_EQ(b.exit_code, 2) << b.output;
  for (const char c : b.output) {
    const auto u = static_cast<unsigned char>(c);
    EXPECT_TRUE(u == '\n' || (u >= 0x20 && u < 0x7f)) << "byte " << int(u) << " in: " << b.output;
  }
  EXPECT_FALSE(fs::exists(dir / "o.csv"));
}

// Finding 7: study stories whose audio or mocap are not media files were planned unchecked.
// Finding 3: the documented maximum of participants took 62 s and 4 GB, then an internal
// error.
TEST(HostileInput, StudyStoriesMustBeMediaAndPlansAreCapped) {
  TempDir dir;
  WriteFloatWav(dir / "a.wav", 16000, 2.0, 0.5);
  WriteText(dir / "a.bvh", Bvh(200));
  WriteText(dir / "notes.txt", "these are my notes, not audio\n");
  WriteFloatWav(dir / "b.wav", 16000, 2.0, 0.5);
  auto study = [&](const std::string& audio, const std::string& mocap, int participants) {
    WriteText(dir / "study.json",
              "{\"name\":\"t\",\"design\":\"all_pairs\",\"participants\":" +
                  std::to_string(participants) +
                  ",\"comparisons_per_participant\":4,\"segment_duration_s\":1,"
                  "\"strict_balance\":false,"
                  "\"systems\":[{\"id\":\"natural\",\"source\":\"mocap\"},{\"id\":\"template\"}],"
                  "\"stories\":[{\"id\":\"s\",\"audio\":\"" +
                  audio + "\",\"mocap\":\"" + mocap +
                  "\",\"duration_s\":2},{\"id\":\"t\",\"audio\":\"b.wav\",\"mocap\":\"a.bvh\","
                  "\"duration_s\":2}]}");
    return RunCli(
        "stimuli plan " + (dir / "study.json").string() + " -o " + (dir / "plan").string(), 90);
  };
  const auto text_audio = study("notes.txt", "a.bvh", 2);
  EXPECT_EQ(text_audio.exit_code, 2) << text_audio.output;
  EXPECT_TRUE(Contains(text_audio.output, "notes.txt")) << text_audio.output;
  const auto wav_mocap = study("a.wav", "b.wav", 2);
  EXPECT_EQ(wav_mocap.exit_code, 2) << wav_mocap.output;
  EXPECT_TRUE(Contains(wav_mocap.output, "b.wav")) << wav_mocap.output;
  EXPECT_FALSE(fs::exists(dir / "plan"));
  const auto huge = study("a.wav", "a.bvh", 1000000);
  EXPECT_EQ(huge.exit_code, 2) << huge.output;
  EXPECT_TRUE(Contains(huge.output, "participants")) << huge.output;
  EXPECT_FALSE(fs::exists(dir / "plan"));
}

// Runs `command` in the background and sends it SIG`sig` once it catches SIGINT and SIGTERM
// (its handlers are installed: SigCgt in /proc/PID/status; a loaded machine can take seconds to
// start a large binary) and the shell condition `ready` holds (evidence that the work to
// interrupt is under way; polled, never a fixed delay). Prints "ready" when both held before
// the command ended, then "exit=<status>".
std::string InterruptWhenReady(const std::string& command, const std::string& sig,
                               const std::string& ready = "true") {
  return "ulimit -v 6000000; " + command +
         " & pid=$!; for i in $(seq 6000); do m=$(awk '/^State/{z=($2==\"Z\")} "
         "/^SigCgt/{c=$2} END{if(!z)print c}' /proc/$pid/status 2>/dev/null); "
         "[ -z \"$m\" ] && break; [ $(( 0x$m & 0x4002 )) -eq 16386 ] && { " +
         ready + "; } && { echo ready; break; }; sleep 0.05; done; kill -" + sig +
         " $pid; wait $pid; echo exit=$?";
}

// Message item 8: an interrupted command exits 130 (SIGINT) or 143 (SIGTERM), never 2, and
// leaves no part file.
TEST(HostileInput, InterruptedCommandsExit130Or143WithoutPartFiles) {
  TempDir dir;
  WriteFloatWav(dir / "long.wav", 16000, 600.0, 0.5);
  for (const std::string sig : {"INT", "TERM"}) {
    const auto r = RunCommand(InterruptWhenReady(
        Cli() + " features " + (dir / "long.wav").string() + " -o " + (dir / "f.csv").string(),
        sig));
    ASSERT_TRUE(Contains(r.output, "ready")) << r.output;
    EXPECT_TRUE(Contains(r.output, sig == "INT" ? "exit=130" : "exit=143")) << r.output;
    EXPECT_FALSE(fs::exists(dir / "f.csv"));
    EXPECT_TRUE(PartFiles(dir.path()).empty()) << r.output;
  }
}

// Message item 8: a 5 ms WAV in a corpus was blamed on the motion; a one-item corpus
// reported "pooled -100 %".
TEST(HostileInput, CorpusMessages) {
  TempDir dir;
  WriteFloatWav(dir / "a.wav", 16000, 20.0, 0.5);
  WriteFloatWav(dir / "short.wav", 16000, 0.005, 0.5);
  WriteText(dir / "good.bvh", Bvh(2000));
  WriteText(dir / "short.json",
            R"({"format": "headwarp-corpus", "version": 1, "name": "t", "items": [
                {"id": "a", "audio": "a.wav", "motion": "good.bvh"},
                {"id": "s", "audio": "short.wav", "motion": "good.bvh"}]})");
  const auto s =
      RunCli("train " + (dir / "short.json").string() + " -o " + (dir / "m.json").string());
  EXPECT_EQ(s.exit_code, 2) << s.output;
  EXPECT_TRUE(Contains(ErrorLine(s.output), "short.wav")) << s.output;

  WriteText(dir / "one.json",
            R"({"format": "headwarp-corpus", "version": 1, "name": "t", "items": [
                {"id": "a", "audio": "a.wav", "motion": "good.bvh"}]})");
  const auto o =
      RunCli("train " + (dir / "one.json").string() + " -o " + (dir / "m.json").string());
  EXPECT_FALSE(Contains(o.output, "-100 %")) << o.output;
  EXPECT_TRUE(o.exit_code == 0 || o.exit_code == 2) << o.output;
}

// Finding 2: render-compare on a float WAV peaking at 1e10 spun in the AAC encoder for 15+
// minutes (and at the default size was an internal error); SIGTERM did not stop it.
TEST(HostileInput, RenderCompareOnAnAbsurdlyLoudStoryFinishes) {
  TempDir dir;
  WriteFloatWav(dir / "loud.wav", 16000, 3.0, 1e10);
  const auto r = RunCli("render-compare " + (dir / "loud.wav").string() +
                            " --segment-s 2 --size 64x72 --out " + (dir / "out").string(),
                        300);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Contains(r.output, "clipped")) << r.output;
  EXPECT_TRUE(fs::exists(dir / "out" / "segment_000" / "template.mp4")) << r.output;
  EXPECT_TRUE(PartFiles(dir.path()).empty());
}

// Finding 5: after template.mp4 was truncated, a re-run said "segment_000 is complete; kept".
TEST(HostileInput, RenderCompareChecksKeptFiles) {
  TempDir dir;
  WriteFloatWav(dir / "a.wav", 16000, 3.0, 0.5);
  const std::string args = "render-compare " + (dir / "a.wav").string() +
                           " --segment-s 2 --size 64x72 --out " + (dir / "out").string();
  const auto first = RunCli(args, 300);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const auto video = dir / "out" / "segment_000" / "template.mp4";
  const auto size = fs::file_size(video);
  fs::resize_file(video, size / 2);
  const auto again = RunCli(args, 300);
  EXPECT_EQ(again.exit_code, 0) << again.output;
  EXPECT_FALSE(Contains(again.output, "is complete; kept")) << again.output;
  EXPECT_GE(fs::file_size(video), size * 9 / 10) << again.output;
  EXPECT_TRUE(study::InspectMp4(video).ok());
}

// Interruption: SIGTERM while render-compare encodes a video exits 143, removes the part files
// and leaves no truncated file at a final name. The story is long (2 x 60 s segments, each
// 1,500 frames per system) and the signal is sent only once a video's part file exists, so
// rendering is under way whatever the machine's speed.
TEST(HostileInput, RenderCompareStopsOnSigtermWhileRendering) {
  TempDir dir;
  WriteFloatWav(dir / "long.wav", 16000, 120.0, 0.5);
  const auto out = dir / "out";
  const auto term = RunCommand(InterruptWhenReady(
      Cli() + " render-compare " + (dir / "long.wav").string() +
          " --segment-s 60 --size 64x72 --out " + out.string(),
      "TERM", "[ -n \"$(find " + out.string() + " -name '*.mp4.part' 2>/dev/null)\" ]"));
  ASSERT_TRUE(Contains(term.output, "ready")) << term.output;
  EXPECT_TRUE(Contains(term.output, "exit=143")) << term.output;
  EXPECT_TRUE(PartFiles(dir.path()).empty()) << term.output;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(out, ec);
       it != fs::recursive_directory_iterator(); ++it) {
    if (it->path().extension() == ".mp4") {
      EXPECT_TRUE(study::InspectMp4(it->path()).ok()) << it->path() << " is not complete";
    }
  }
}

}  // namespace
}  // namespace headwarp
