// PNG (and any format OpenImageIO knows) input and output of 8-bit sRGB images.
// Writing is atomic (`name.part`, then rename): a crash never leaves a half-written frame.
#pragma once

#include <filesystem>

#include "core/image.h"
#include "core/status.h"

namespace headwarp::render {

// Writes an 8-bit RGB image; the format follows the extension (.png, .jpg, .tif ...).
Status WriteImage(const std::filesystem::path& path, const ImageU8& image);
// Reads an image as 8-bit RGB (grey is expanded, alpha dropped).
Result<ImageU8> ReadImage(const std::filesystem::path& path);

}  // namespace headwarp::render
