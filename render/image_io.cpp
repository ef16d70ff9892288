#include "render/image_io.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <system_error>

#include "core/file_util.h"

namespace headwarp::render {

namespace fs = std::filesystem;

Status WriteImage(const fs::path& path, const ImageU8& image) {
  if (image.empty()) return InvalidInput(path.string(), "the image to write is empty");
  // Encoded in memory, then written through AtomicFile: every write, the flush and the close
  // are checked there (a full disk is an error naming `path`, never a truncated image), and
  // an interrupt removes the part file.
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) return Unsupported(path.string(), "no image writer for this extension", "use .png");
  if (!out->supports("ioproxy")) {
    return Unsupported(path.string(), "this image format cannot be encoded in memory", "use .png");
  }
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
  if (path.extension() == ".png") spec.attribute("png:compressionLevel", 3);
  OIIO::Filesystem::IOVecOutput encoded;
  out->set_ioproxy(&encoded);
  if (!out->open(path.string(), spec)) {
    return IoError(path.string(), "cannot encode the image: " + out->geterror());
  }
  const bool ok = out->write_image(OIIO::TypeDesc::UINT8, image.data.data());
  const bool closed = out->close();
  if (!ok || !closed)
    return IoError(path.string(), "encoding the image failed: " + out->geterror());
  const std::vector<unsigned char>& bytes = encoded.buffer();
  return WriteFileAtomic(
      path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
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
