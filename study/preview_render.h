// Placeholder stimuli: a test pattern with the story's real audio segment, made by the ffmpeg
// CLI, so that a plan, its test page, a browser run and the analysis can be tried end to end
// before (or without) the real renderer. `headwarp stimuli render --preview` uses it; the
// real videos come from RenderStimulus (pipeline/render_compare.h).
//
// The video is `testsrc2` at the job's fps, 320×240 (640×240 for a side-by-side job), H.264
// yuv420p + AAC, faststart, exactly job.duration_s long (audio padded with silence past the
// story's end). Written to `<output>.part.mp4` and renamed, so an interrupted job leaves no
// file under the final name. Nothing in it depends on the system: previews are for testing
// the pipeline, not for showing participants.
#pragma once

#include "core/status.h"
#include "study/plan.h"

namespace headwarp::study {

// The renderer id of preview videos in job fingerprints (RenderJobsOptions::renderer_id): a
// preview is never taken for a real video, nor a real one for a preview.
inline constexpr const char* kPreviewRendererId = "preview|testsrc2|ultrafast|aac-64k";
Status RenderPreviewStimulus(const StimulusJob& job);

}  // namespace headwarp::study
