#include "core/image_io.h"

#include "core/atomic_file.h"

#include <fcntl.h>
#include <png.h>
#include <sys/stat.h>
#include <turbojpeg.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <new>
#include <string>
#include <system_error>
#include <vector>

namespace boothscan::core {
namespace {

namespace fs = std::filesystem;

std::string errno_text(int err) { return std::system_category().message(err); }

std::string size_text(int width, int height) { return std::to_string(width) + "x" + std::to_string(height); }

// ---------------------------------------------------------------- atomic files

struct FileCloser {
  void operator()(std::FILE* fp) const noexcept { std::fclose(fp); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

Result<FilePtr> open_for_reading(const fs::path& path) {
  FilePtr fp(std::fopen(path.c_str(), "rb"));
  if (!fp) return fail(Errc::Io, path.string() + ": cannot open (" + errno_text(errno) + ")");
  return fp;
}

// ---------------------------------------------------------------- destination rule

Result<void> check_size(int width, int height, ExpectedSize expect, const std::string& what) {
  if ((expect.width > 0 && width != expect.width) || (expect.height > 0 && height != expect.height)) {
    return fail(Errc::InvalidInput, what + ": image is " + size_text(width, height) + " but " +
                                        (expect.by != nullptr ? expect.by : std::string("the caller")) +
                                        " say " + size_text(expect.width, expect.height));
  }
  return {};
}

template <class Pixel>
Result<void> fit_destination(Image<Pixel>& into, int width, int height, const std::string& what) {
  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (into.capacity() == 0) {
    if (pixels > kMaxDecodePixels)
      return fail(Errc::LimitExceeded, what + ": image is " + size_text(width, height) + ", more than " +
                                           std::to_string(kMaxDecodePixels) + " pixels");
    try {
      into.allocate(width, height);
    } catch (const std::bad_alloc&) {
      return fail(Errc::LimitExceeded, what + ": out of memory for a " + size_text(width, height) + " image");
    }
    return {};
  }
  if (!into.reshape(width, height))
    return fail(Errc::LimitExceeded, what + ": image is " + size_text(width, height) + " (" + std::to_string(pixels) +
                                         " pixels), more than the preallocated image holds (" +
                                         std::to_string(into.capacity()) + " pixels)");
  return {};
}

// ---------------------------------------------------------------- libpng plumbing
//
// libpng reports errors by calling an error function that must not return;
// the supported way out is longjmp. The functions that call setjmp below hold
// only trivially destructible locals, so the jump skips no destructor, and
// every error string is built by their callers after they return.

constexpr std::size_t kPngMessageBytes = 160;

struct PngErrorSink {
  std::jmp_buf jump;
  char message[kPngMessageBytes];
};

[[noreturn]] void on_png_error(png_structp png, png_const_charp message) {
  auto* sink = static_cast<PngErrorSink*>(png_get_error_ptr(png));
  std::snprintf(sink->message, sizeof sink->message, "%s", message != nullptr ? message : "unknown error");
  std::longjmp(sink->jump, 1);
}

void on_png_warning(png_structp, png_const_charp) {}  // warnings do not make a file unusable

struct PngSource {
  std::FILE* file = nullptr;  // either a file...
  const std::uint8_t* bytes = nullptr;  // ...or a buffer
  std::size_t size = 0;
  std::size_t pos = 0;
};

void read_from_buffer(png_structp png, png_bytep out, std::size_t count) {
  auto* source = static_cast<PngSource*>(png_get_io_ptr(png));
  if (source->size - source->pos < count) png_error(png, "unexpected end of data");
  std::memcpy(out, source->bytes + source->pos, count);
  source->pos += count;
}

enum class PngTarget { Grey16, Grey8, Bgr8 };

enum class PngOutcome { Ok, Corrupt, WrongFormat, OutOfMemory, StoppedAtHeader };

struct PngHeader {
  int width = 0;
  int height = 0;
  int bit_depth = 0;
  int color_type = 0;
};

const char* color_type_name(int color_type) {
  switch (color_type) {
    case PNG_COLOR_TYPE_GRAY: return "grey";
    case PNG_COLOR_TYPE_GRAY_ALPHA: return "grey+alpha";
    case PNG_COLOR_TYPE_RGB: return "RGB";
    case PNG_COLOR_TYPE_RGB_ALPHA: return "RGBA";
    case PNG_COLOR_TYPE_PALETTE: return "palette";
  }
  return "unknown";
}

// Whether `target` can be filled from this header without a lossy or
// meaning-changing conversion; writes the reason into `why` otherwise.
bool png_header_fits(PngTarget target, const PngHeader& h, char (&why)[kPngMessageBytes]) {
  switch (target) {
    case PngTarget::Grey16:
      if (h.color_type == PNG_COLOR_TYPE_GRAY && h.bit_depth == 16) return true;
      if (h.color_type == PNG_COLOR_TYPE_GRAY)
        std::snprintf(why, sizeof why, "%d-bit PNG where 16-bit depth is expected", h.bit_depth);
      else
        std::snprintf(why, sizeof why, "%d-bit %s PNG where 16-bit grey depth is expected", h.bit_depth,
                      color_type_name(h.color_type));
      return false;
    case PngTarget::Grey8:
      if (h.color_type == PNG_COLOR_TYPE_GRAY && h.bit_depth <= 8) return true;
      std::snprintf(why, sizeof why, "%d-bit %s PNG where 8-bit grey is expected", h.bit_depth,
                    color_type_name(h.color_type));
      return false;
    case PngTarget::Bgr8: return true;
  }
  return false;
}

// Callback between the header and the pixels: checks and sizes the
// destination; returns the row base pointer and stride, or nullptr to stop.
struct PngRows {
  std::byte* base = nullptr;
  std::ptrdiff_t stride = 0;
  std::size_t row_bytes = 0;
};
using PngPrepare = PngRows (*)(void* context, const PngHeader& header);

PngOutcome png_decode(PngSource& source, PngTarget target, PngPrepare prepare, void* context, PngHeader& header,
                      char (&message)[kPngMessageBytes]) {
  PngErrorSink sink{};
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &sink, on_png_error, on_png_warning);
  if (png == nullptr) return PngOutcome::OutOfMemory;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return PngOutcome::OutOfMemory;
  }
  if (setjmp(sink.jump) != 0) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::memcpy(message, sink.message, sizeof message);
    return PngOutcome::Corrupt;
  }
  if (source.file != nullptr)
    png_init_io(png, source.file);
  else
    png_set_read_fn(png, &source, read_from_buffer);

  png_read_info(png, info);
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, color_type = 0, interlace = 0;
  png_get_IHDR(png, info, &width, &height, &bit_depth, &color_type, &interlace, nullptr, nullptr);
  // libpng's default user limit (1e6 x 1e6) keeps both within int.
  header = PngHeader{static_cast<int>(width), static_cast<int>(height), bit_depth, color_type};
  if (!png_header_fits(target, header, message)) {
    png_destroy_read_struct(&png, &info, nullptr);
    return PngOutcome::WrongFormat;
  }

  switch (target) {
    case PngTarget::Grey16:
      if constexpr (std::endian::native == std::endian::little) png_set_swap(png);
      break;
    case PngTarget::Grey8:
      if (bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
      break;
    case PngTarget::Bgr8:
      if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
      if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
      if (bit_depth == 16) png_set_scale_16(png);
      if ((color_type & PNG_COLOR_MASK_COLOR) == 0) png_set_gray_to_rgb(png);
      // Palette expansion turns tRNS into an alpha channel as well.
      if ((color_type & PNG_COLOR_MASK_ALPHA) != 0 || png_get_valid(png, info, PNG_INFO_tRNS) != 0)
        png_set_strip_alpha(png);
      png_set_bgr(png);
      break;
  }
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);

  const PngRows rows = prepare(context, header);
  if (rows.base == nullptr) {
    png_destroy_read_struct(&png, &info, nullptr);
    return PngOutcome::StoppedAtHeader;
  }
  if (png_get_rowbytes(png, info) != rows.row_bytes) {
    std::snprintf(message, sizeof message, "unsupported PNG layout (%zu bytes a row, expected %zu)",
                  static_cast<std::size_t>(png_get_rowbytes(png, info)), rows.row_bytes);
    png_destroy_read_struct(&png, &info, nullptr);
    return PngOutcome::WrongFormat;
  }
  // Row by row into the destination: with interlace handling each pass
  // combines into the rows already read, so no row-pointer array is needed.
  for (int pass = 0; pass < passes; ++pass)
    for (png_uint_32 y = 0; y < height; ++y)
      png_read_row(png, reinterpret_cast<png_bytep>(rows.base + static_cast<std::ptrdiff_t>(y) * rows.stride), nullptr);
  // Reads through IEND, so a file cut after its image data is still caught.
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return PngOutcome::Ok;
}

template <class Pixel>
struct PngDestination {
  Image<Pixel>* into;
  ExpectedSize expect;
  const std::string* what;
  Result<void> status;  // the reason prepare() stopped
};

template <class Pixel>
PngRows prepare_image(void* context, const PngHeader& header) {
  auto* dest = static_cast<PngDestination<Pixel>*>(context);
  dest->status = check_size(header.width, header.height, dest->expect, *dest->what);
  if (dest->status) dest->status = fit_destination(*dest->into, header.width, header.height, *dest->what);
  if (!dest->status) return {};
  auto view = dest->into->view();
  return {reinterpret_cast<std::byte*>(view.data), view.stride_bytes,
          static_cast<std::size_t>(header.width) * sizeof(Pixel)};
}

constexpr std::size_t kPngSignatureBytes = 8;

template <class Pixel>
Result<void> decode_png(PngSource& source, PngTarget target, Image<Pixel>& into, ExpectedSize expect,
                        const std::string& what) {
  PngDestination<Pixel> dest{&into, expect, &what, {}};
  PngHeader header;
  char message[kPngMessageBytes] = {};
  switch (png_decode(source, target, prepare_image<Pixel>, &dest, header, message)) {
    case PngOutcome::Ok: return {};
    case PngOutcome::StoppedAtHeader: return dest.status;
    case PngOutcome::WrongFormat: return fail(Errc::InvalidInput, what + ": " + message);
    case PngOutcome::Corrupt:
      return fail(Errc::InvalidInput, what + ": corrupt or truncated PNG (libpng: " + message + ")");
    case PngOutcome::OutOfMemory: break;
  }
  return fail(Errc::Internal, what + ": libpng could not allocate its decoder");
}

bool is_png_signature(const std::uint8_t* bytes, std::size_t size) {
  return size >= kPngSignatureBytes && png_sig_cmp(bytes, 0, kPngSignatureBytes) == 0;
}

bool is_jpeg_signature(const std::uint8_t* bytes, std::size_t size) {
  return size >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF;
}

// Reads the first bytes of an open file and rewinds it.
std::size_t peek_magic(std::FILE* fp, std::uint8_t (&magic)[kPngSignatureBytes]) {
  const std::size_t got = std::fread(magic, 1, sizeof magic, fp);
  std::rewind(fp);
  return got;
}

template <class Pixel>
Result<void> read_png_file(const fs::path& path, PngTarget target, Image<Pixel>& into, ExpectedSize expect) {
  const std::string what = path.string();
  auto fp = open_for_reading(path);
  if (!fp) return std::unexpected(fp.error());
  std::uint8_t magic[kPngSignatureBytes] = {};
  if (!is_png_signature(magic, peek_magic(fp->get(), magic))) return fail(Errc::InvalidInput, what + ": not a PNG file");
  PngSource source;
  source.file = fp->get();
  return decode_png(source, target, into, expect, what);
}

// ---------------------------------------------------------------- PNG writing

struct PngWriteJob {
  const std::byte* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;
  int bit_depth = 8;
  int color_type = PNG_COLOR_TYPE_GRAY;
};

bool png_encode(std::FILE* fp, const PngWriteJob& job, char (&message)[kPngMessageBytes]) {
  PngErrorSink sink{};
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, on_png_error, on_png_warning);
  if (png == nullptr) {
    std::snprintf(message, sizeof message, "libpng could not allocate its encoder");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    std::snprintf(message, sizeof message, "libpng could not allocate its encoder");
    return false;
  }
  if (setjmp(sink.jump) != 0) {
    png_destroy_write_struct(&png, &info);
    std::memcpy(message, sink.message, sizeof message);
    return false;
  }
  png_init_io(png, fp);
  // zlib's fastest level: on a 30-frame 640x480 synth recording the writing
  // took 1.0 s of CPU instead of 5.8 s at the default level 6, for files
  // ~15 % larger; recordings and scans are written on the booth's small CPU.
  png_set_compression_level(png, 1);
  png_set_IHDR(png, info, static_cast<png_uint_32>(job.width), static_cast<png_uint_32>(job.height), job.bit_depth,
               job.color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (job.bit_depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  if (job.color_type == PNG_COLOR_TYPE_RGB) png_set_bgr(png);
  for (int y = 0; y < job.height; ++y) {
    // libpng's row argument is const in practice; png_write_row never writes it.
    png_write_row(png, reinterpret_cast<png_const_bytep>(job.data + static_cast<std::ptrdiff_t>(y) * job.stride));
  }
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

template <class Pixel>
Result<void> check_view(const fs::path& path, ImageView<const Pixel> image) {
  if (image.empty()) return fail(Errc::InvalidInput, path.string() + ": cannot write an empty image");
  if (image.stride_bytes < static_cast<std::ptrdiff_t>(image.width * sizeof(Pixel)))
    return fail(Errc::InvalidInput, path.string() + ": row stride " + std::to_string(image.stride_bytes) +
                                        " bytes is shorter than a row of " + std::to_string(image.width) + " pixels");
  return {};
}

template <class Pixel>
Result<void> write_png(const fs::path& path, ImageView<const Pixel> image, int bit_depth, int color_type) {
  if (auto ok = check_view(path, image); !ok) return ok;
  auto file = AtomicFile::create(path);
  if (!file) return std::unexpected(file.error());
  const PngWriteJob job{reinterpret_cast<const std::byte*>(image.data), image.width, image.height, image.stride_bytes,
                        bit_depth, color_type};
  char message[kPngMessageBytes] = {};
  if (!png_encode(file->stream(), job, message)) {
    // libpng says only "Write Error"; the stream's errno says why (ENOSPC on a full disk).
    const int err = errno;
    std::string why = message;
    if (std::ferror(file->stream()) && err != 0) why += ": " + errno_text(err);
    return fail(Errc::Io, path.string() + ": writing PNG failed (" + why + ")");
  }
  return file->commit();
}

// ---------------------------------------------------------------- libjpeg-turbo

struct TjHandle {
  tjhandle handle = nullptr;
  ~TjHandle() {
    if (handle != nullptr) tjDestroy(handle);
  }
};

// One handle per thread, created on first use: decoding MJPG frames then
// allocates nothing in our code.
tjhandle jpeg_decompressor() {
  thread_local TjHandle decompressor;
  if (decompressor.handle == nullptr) decompressor.handle = tjInitDecompress();
  return decompressor.handle;
}

tjhandle jpeg_compressor() {
  thread_local TjHandle compressor;
  if (compressor.handle == nullptr) compressor.handle = tjInitCompress();
  return compressor.handle;
}

struct JpegHeader {
  int width = 0;
  int height = 0;
};

Result<JpegHeader> jpeg_header(tjhandle tj, std::span<const std::uint8_t> bytes, const std::string& what) {
  if (tj == nullptr) return fail(Errc::Internal, what + ": libjpeg-turbo could not allocate its decoder");
  if (!is_jpeg_signature(bytes.data(), bytes.size())) return fail(Errc::InvalidInput, what + ": not a JPEG");
  JpegHeader header;
  int subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(tj, bytes.data(), static_cast<unsigned long>(bytes.size()), &header.width, &header.height,
                          &subsampling, &colorspace) != 0)
    return fail(Errc::InvalidInput, what + ": corrupt JPEG header (" + tjGetErrorStr2(tj) + ")");
  return header;
}

// Warnings count as errors: libjpeg-turbo warns on truncated data ("Premature
// end of JPEG file") and fills the rest with grey, which must not pass as a frame.
Result<void> jpeg_decode(tjhandle tj, std::span<const std::uint8_t> bytes, Bgr8* data, int width, int height,
                         std::ptrdiff_t stride, const std::string& what) {
  if (tjDecompress2(tj, bytes.data(), static_cast<unsigned long>(bytes.size()), reinterpret_cast<unsigned char*>(data),
                    width, static_cast<int>(stride), height, TJPF_BGR, 0) != 0)
    return fail(Errc::InvalidInput, what + ": corrupt or truncated JPEG (" + tjGetErrorStr2(tj) + ")");
  return {};
}

Result<void> decode_jpeg_image(std::span<const std::uint8_t> bytes, ColorImage& into, ExpectedSize expect,
                               const std::string& what) {
  tjhandle tj = jpeg_decompressor();
  auto header = jpeg_header(tj, bytes, what);
  if (!header) return std::unexpected(header.error());
  if (auto ok = check_size(header->width, header->height, expect, what); !ok) return ok;
  if (auto ok = fit_destination(into, header->width, header->height, what); !ok) return ok;
  auto view = into.view();
  return jpeg_decode(tj, bytes, view.data, view.width, view.height, view.stride_bytes, what);
}

Result<void> read_whole_file(std::FILE* fp, const fs::path& path, std::vector<std::uint8_t>& bytes) {
  struct stat info {};
  if (::fstat(::fileno(fp), &info) != 0)
    return fail(Errc::Io, path.string() + ": cannot stat (" + errno_text(errno) + ")");
  // A JPEG of the largest image we would decode is far smaller than 3 bytes
  // a pixel; anything bigger is not worth holding in memory.
  const auto size = static_cast<std::size_t>(info.st_size);
  if (size > kMaxDecodePixels * sizeof(Bgr8))
    return fail(Errc::LimitExceeded, path.string() + ": " + std::to_string(size) + " bytes is too large for a JPEG");
  try {
    bytes.resize(size);
  } catch (const std::bad_alloc&) {
    return fail(Errc::LimitExceeded, path.string() + ": out of memory for " + std::to_string(size) + " bytes");
  }
  if (std::fread(bytes.data(), 1, bytes.size(), fp) != bytes.size())
    return fail(Errc::Io, path.string() + ": read failed (" + errno_text(errno) + ")");
  return {};
}

}  // namespace

// ---------------------------------------------------------------- public API

Result<void> read_png16(const fs::path& path, DepthImage& into, ExpectedSize expect) {
  return read_png_file(path, PngTarget::Grey16, into, expect);
}

Result<void> read_png8(const fs::path& path, GreyImage& into, ExpectedSize expect) {
  return read_png_file(path, PngTarget::Grey8, into, expect);
}

Result<void> read_color(const fs::path& path, ColorImage& into, ExpectedSize expect) {
  const std::string what = path.string();
  auto fp = open_for_reading(path);
  if (!fp) return std::unexpected(fp.error());
  std::uint8_t magic[kPngSignatureBytes] = {};
  const std::size_t got = peek_magic(fp->get(), magic);
  if (is_png_signature(magic, got)) {
    PngSource source;
    source.file = fp->get();
    return decode_png(source, PngTarget::Bgr8, into, expect, what);
  }
  if (!is_jpeg_signature(magic, got)) return fail(Errc::InvalidInput, what + ": neither a PNG nor a JPEG file");
  // The buffer is kept per thread so replaying a JPEG recording reuses it.
  thread_local std::vector<std::uint8_t> bytes;
  if (auto ok = read_whole_file(fp->get(), path, bytes); !ok) return ok;
  return decode_jpeg_image(bytes, into, expect, what);
}

Result<void> write_png16(const fs::path& path, DepthView image) {
  return write_png(path, image, 16, PNG_COLOR_TYPE_GRAY);
}

Result<void> write_png8(const fs::path& path, GreyView image) { return write_png(path, image, 8, PNG_COLOR_TYPE_GRAY); }

Result<void> write_png_color(const fs::path& path, ColorView image) {
  return write_png(path, image, 8, PNG_COLOR_TYPE_RGB);
}

Result<void> write_jpeg_color(const fs::path& path, ColorView image, int quality) {
  if (auto ok = check_view(path, image); !ok) return ok;
  if (quality < 1 || quality > 100)
    return fail(Errc::InvalidInput, path.string() + ": JPEG quality " + std::to_string(quality) + " is not in 1..100");
  tjhandle tj = jpeg_compressor();
  if (tj == nullptr) return fail(Errc::Internal, path.string() + ": libjpeg-turbo could not allocate its encoder");
  unsigned char* jpeg = nullptr;
  unsigned long jpeg_size = 0;
  if (tjCompress2(tj, reinterpret_cast<const unsigned char*>(image.data), image.width,
                  static_cast<int>(image.stride_bytes), image.height, TJPF_BGR, &jpeg, &jpeg_size, TJSAMP_420, quality,
                  0) != 0) {
    tjFree(jpeg);
    return fail(Errc::Internal, path.string() + ": JPEG compression failed (" + tjGetErrorStr2(tj) + ")");
  }
  auto written = write_file_atomically(path, std::span(reinterpret_cast<const std::byte*>(jpeg), jpeg_size));
  tjFree(jpeg);
  return written;
}

Result<void> decode_png16(std::span<const std::uint8_t> bytes, DepthImage& into, const char* what) {
  if (!is_png_signature(bytes.data(), bytes.size())) return fail(Errc::InvalidInput, std::string(what) + ": not a PNG");
  PngSource source;
  source.bytes = bytes.data();
  source.size = bytes.size();
  return decode_png(source, PngTarget::Grey16, into, {}, what);
}

Result<void> decode_color(std::span<const std::uint8_t> bytes, ColorImage& into, const char* what) {
  if (is_png_signature(bytes.data(), bytes.size())) {
    PngSource source;
    source.bytes = bytes.data();
    source.size = bytes.size();
    return decode_png(source, PngTarget::Bgr8, into, {}, what);
  }
  if (!is_jpeg_signature(bytes.data(), bytes.size()))
    return fail(Errc::InvalidInput, std::string(what) + ": neither a PNG nor a JPEG");
  return decode_jpeg_image(bytes, into, {}, what);
}

Result<void> decode_jpeg_into(std::span<const std::uint8_t> bytes, ColorMutView into, const char* what) {
  const std::string name = what;
  tjhandle tj = jpeg_decompressor();
  auto header = jpeg_header(tj, bytes, name);
  if (!header) return std::unexpected(header.error());
  if (into.empty() || header->width != into.width || header->height != into.height)
    return fail(Errc::InvalidInput, name + ": JPEG is " + size_text(header->width, header->height) +
                                        " but the destination is " + size_text(into.width, into.height));
  if (into.stride_bytes < static_cast<std::ptrdiff_t>(into.width * sizeof(Bgr8)))
    return fail(Errc::InvalidInput, name + ": destination stride " + std::to_string(into.stride_bytes) +
                                        " bytes is shorter than a row");
  return jpeg_decode(tj, bytes, into.data, into.width, into.height, into.stride_bytes, name);
}

}  // namespace boothscan::core
