#include "render/image_io.h"

#include <OpenImageIO/imageio.h>

#include <system_error>

#include "core/file_util.h"

namespace headwarp::render {

namespace fs = std::filesystem;

Status WriteImage(const fs::path& path, const ImageU8& image) {
  if (image.empty()) return InvalidInput(path.string(), "the image to write is empty");
  std::error_code ec;
  if (!path.parent_path().empty()) fs::create_directories(path.parent_path(), ec);
  // The part file keeps the real extension at the end's front so OIIO picks the format:
  // "frame.png" is written as "frame.png.part" with the PNG writer named explicitly.
  const fs::path part = PartPath(path);
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) return Unsupported(path.string(), "no image writer for this extension", "use .png");
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
  if (path.extension() == ".png") spec.attribute("png:compressionLevel", 3);
  if (!out->open(part.string(), spec)) {
    return IoError(path.string(), "cannot open for writing: " + out->geterror(),
                   "check the folder exists and is writable");
  }
  const bool ok = out->write_image(OIIO::TypeDesc::UINT8, image.data.data());
  const bool closed = out->close();
  if (!ok || !closed) {
    fs::remove(part, ec);
    return IoError(path.string(), "writing the image failed: " + out->geterror());
  }
  fs::rename(part, path, ec);
  if (ec) {
    fs::remove(part, ec);
    return IoError(path.string(), "cannot rename the finished image: " + ec.message());
  }
  return Status::Ok();
}

Result<ImageU8> ReadImage(const fs::path& path) {
  HW_RETURN_IF_ERROR(CheckReadableFile(path));
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) return InvalidInput(path.string(), "cannot decode the image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  std::vector<uint8_t> px(size_t(spec.width) * spec.height * spec.nchannels);
  const bool ok = in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, px.data());
  in->close();
  if (!ok) return InvalidInput(path.string(), "cannot read the image's pixels");
  ImageU8 img(spec.width, spec.height);
  for (size_t i = 0; i < size_t(spec.width) * spec.height; ++i)
    for (int c = 0; c < 3; ++c)
      img.data[i * 3 + c] = px[i * spec.nchannels + (spec.nchannels >= 3 ? c : 0)];
  return img;
}

}  // namespace headwarp::render
