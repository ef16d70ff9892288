#include "study/preview_render.h"

#include <algorithm>
#include <system_error>

#include "core/csv.h"
#include "study/subprocess.h"

namespace headwarp::study {

namespace fs = std::filesystem;

Status RenderPreviewStimulus(const StimulusJob& job) {
  const fs::path out = job.output_path;
  fs::path part = out;
  part += ".part.mp4";  // ffmpeg picks the muxer from the extension
  std::error_code ec;
  fs::create_directories(out.parent_path(), ec);
  const std::string size = job.right_system.empty() ? "320x240" : "640x240";
  const std::string dur = FormatDouble(job.duration_s);
  std::vector<std::string> argv = {"ffmpeg",    "-nostdin", "-hide_banner",
                                   "-loglevel", "error",    "-y"};
  if (!job.audio_path.empty()) {
    argv.insert(argv.end(),
                {"-ss", FormatDouble(job.start_s), "-t", dur, "-i", job.audio_path.string()});
  } else {
    argv.insert(argv.end(), {"-f", "lavfi", "-i", "anullsrc=r=16000:cl=mono"});
  }
  argv.insert(argv.end(),
              {"-f",         "lavfi",
               "-i",         "testsrc2=s=" + size + ":r=" + FormatDouble(job.fps) + ":d=" + dur,
               "-map",       "1:v",
               "-map",       "0:a",
               "-af",        "apad",
               "-t",         dur,
               "-c:v",       "libx264",
               "-preset",    "ultrafast",
               "-pix_fmt",   "yuv420p",
               "-c:a",       "aac",
               "-b:a",       "64k",
               "-threads",   std::to_string(std::max(1, job.threads)),
               "-movflags",  "+faststart",
               part.string()});
  Status s = RunProgram(argv);
  if (!s.ok()) {
    fs::remove(part, ec);
    return s.WithContext("preview of " + job.id);
  }
  fs::rename(part, out, ec);
  if (ec) return IoError(out.string(), "cannot rename the finished video: " + ec.message());
  return Status::Ok();
}

}  // namespace headwarp::study
