// hal/replay_camera.h — plays a recording directory (core/recording.h) as
// cameras, so the daemon runs on any machine.
//
// Shape: one ReplaySource (the parsed recording and a shared clock) feeds two
// cameras, a ReplayDepthCamera and a ReplayColorCamera, each with its own
// timerfd as fd(). Two cameras rather than one paired source keep the daemon's
// loop and FramePairer identical for live and replayed input; the shared clock
// keeps both streams on the recording's relative timing.
//
// Timing: frames play in t_us order. Frame k is due at
//   epoch + (t_k - t_first) + lap * lap_us,
// where epoch is the monotonic time of the first start() of either camera
// (kept while at least one runs; a start() while the other camera runs joins
// the clock and skips what was due meanwhile) and lap_us = t_last - t_first plus the mean
// frame interval (33 333 us for a single frame). That due time is also the
// frame's t_us. Realtime mode arms the timerfd at the due time; as-fast-as-
// possible mode keeps it readable, so each read() gives the next frame at
// once (timestamps still spaced as recorded). Frames are delivered one by
// one in order, never skipped to catch up (dropped stays 0). Without loop,
// the last frame is followed by nothing: the timer is disarmed, finished() is
// true and read() says Again.
//
// read(): Ok; Again (not due yet, or finished); BadFrame (an image failed to
// load: the frame is skipped, last_error() names the file); NoDevice (an image
// failed to load and the recording's recording.json is gone too: the
// recording was removed or its disk unmounted — reported once, then
// Unsupported until close() and open(), as a lost V4L2 device); Unsupported
// (not started, or the slot is smaller than the recording's intrinsics). Loading
// decodes one PNG/JPEG per frame through core/image_io (libpng/libjpeg
// allocate internally per file; our code allocates nothing per frame).
// check_stall() is always Ok: a file does not stall.
//
// open() errors: those of core::read_recording (Io, InvalidInput naming
// recording.json and the field), InvalidInput when the recording has no frame
// for this stream, Device while the recording is lost and the other stream of
// the same source is still open (the recording is read again only once both
// are closed, so no stream plays from a half-replaced one).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/recording.h"
#include "hal/camera.h"

namespace boothscan::hal {

struct ReplayParams {
  std::filesystem::path dir;  // config: camera.replay.dir
  bool realtime = true;       // config: camera.replay.realtime (false: as fast as read)
  bool loop = false;          // config: camera.replay.loop
};

class ReplaySource {
 public:
  explicit ReplaySource(ReplayParams params);

  // Reads recording.json. A successful load is kept (later calls return at
  // once) until mark_lost(); a failed one is retried by the next call.
  // Errors: those of core::read_recording; Device when lost and a stream is open.
  core::Result<void> load();
  // The recording vanished under a stream: the next load() with no stream
  // open reads it again.
  void mark_lost() noexcept { lost_ = true; }
  // Streams between their open() and close(), counted by ReplayStream.
  void stream_opened() noexcept { ++open_streams_; }
  void stream_closed() noexcept {
    if (open_streams_ > 0) --open_streams_;
  }
  const core::Recording& recording() const noexcept { return recording_; }
  const ReplayParams& params() const noexcept { return params_; }

  // Play order (indices into recording().frames, sorted by t_us) of the frames with depth / colour.
  const std::vector<int>& depth_order() const noexcept { return depth_order_; }
  const std::vector<int>& color_order() const noexcept { return color_order_; }

  // Shared clock: the first acquire() sets the epoch to now_us; release() undoes one acquire.
  std::int64_t acquire(std::int64_t now_us) noexcept;
  void release() noexcept;
  std::int64_t due_us(int frame, std::int64_t lap) const noexcept;
  std::int64_t lap_us() const noexcept { return lap_us_; }

 private:
  ReplayParams params_;
  bool loaded_ = false;
  bool lost_ = false;
  int open_streams_ = 0;
  core::Recording recording_;
  std::vector<int> depth_order_, color_order_;
  std::int64_t t_first_us_ = 0;
  std::int64_t lap_us_ = 0;
  std::int64_t epoch_us_ = 0;
  int running_ = 0;
};

// The part both replay cameras share: cursor, timerfd, counters.
class ReplayStream {
 public:
  ReplayStream(std::shared_ptr<ReplaySource> source, bool depth) noexcept;
  ~ReplayStream();
  ReplayStream(const ReplayStream&) = delete;
  ReplayStream& operator=(const ReplayStream&) = delete;

  core::Result<void> open();
  core::Result<void> start();
  void stop() noexcept;
  void close() noexcept;
  int fd() const noexcept { return timer_fd_; }
  bool finished() const noexcept { return finished_; }
  const CameraStats& stats() const noexcept { return stats_; }
  const std::string& last_error() const noexcept { return last_error_; }
  const std::string& name() const noexcept { return name_; }

  // Due frame (index into recording().frames) or -1 with the status to return.
  int due(std::int64_t now_us, FrameStatus& status) noexcept;
  std::int64_t current_due_us() const noexcept;
  // After the frame was (or failed to be) loaded: advance and re-arm.
  void advance(bool ok, const core::Error* error) noexcept;
  // The recording is gone: last_error() says so, the source is marked lost,
  // the stream stops (read() then gives Unsupported until close()+open()).
  void lose(const core::Error& error) noexcept;
  std::uint32_t sequence() const noexcept { return sequence_; }
  const ReplaySource& source() const noexcept { return *source_; }

 private:
  const std::vector<int>& order() const noexcept;
  void arm() noexcept;
  std::shared_ptr<ReplaySource> source_;
  bool depth_;
  std::string name_;
  int timer_fd_ = -1;
  bool started_ = false;
  bool finished_ = false;
  bool opened_ = false;  // counted in the source's open_streams_
  std::size_t pos_ = 0;
  std::int64_t lap_ = 0;
  std::uint32_t sequence_ = 0;
  CameraStats stats_;
  std::string last_error_;
};

class ReplayDepthCamera final : public DepthCamera {
 public:
  explicit ReplayDepthCamera(std::shared_ptr<ReplaySource> source) noexcept : stream_(std::move(source), true) {}

  core::Result<void> open() override { return stream_.open(); }
  core::Result<void> start() override { return stream_.start(); }
  void stop() override { stream_.stop(); }
  void close() override { stream_.close(); }
  core::Result<void> restart() override;
  int fd() const noexcept override { return stream_.fd(); }
  FrameStatus check_stall(std::int64_t) noexcept override { return FrameStatus::Ok; }
  CameraStats stats() const noexcept override { return stream_.stats(); }
  std::string_view last_error() const noexcept override { return stream_.last_error(); }
  std::string_view name() const noexcept override { return stream_.name(); }
  FrameStatus read(core::DepthFrame& into) noexcept override;
  bool finished() const noexcept { return stream_.finished(); }

 private:
  ReplayStream stream_;
};

class ReplayColorCamera final : public ColorCamera {
 public:
  explicit ReplayColorCamera(std::shared_ptr<ReplaySource> source) noexcept : stream_(std::move(source), false) {}

  core::Result<void> open() override { return stream_.open(); }
  core::Result<void> start() override { return stream_.start(); }
  void stop() override { stream_.stop(); }
  void close() override { stream_.close(); }
  core::Result<void> restart() override;
  int fd() const noexcept override { return stream_.fd(); }
  FrameStatus check_stall(std::int64_t) noexcept override { return FrameStatus::Ok; }
  CameraStats stats() const noexcept override { return stream_.stats(); }
  std::string_view last_error() const noexcept override { return stream_.last_error(); }
  std::string_view name() const noexcept override { return stream_.name(); }
  FrameStatus read(core::ColorFrame& into) noexcept override;
  bool finished() const noexcept { return stream_.finished(); }

 private:
  ReplayStream stream_;
};

}  // namespace boothscan::hal
