// hal/fault_camera (each injected fault as a caller sees it), hal/stream_monitor
// (fault episodes from read results) and the [replay.fault] keys.
#include "hal/fault_camera.h"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "config/load.h"
#include "config/print.h"
#include "daemon/camera_setup.h"
#include "hal/clock.h"
#include "hal/stream_monitor.h"
#include "tests/support/temp_dir.h"

namespace boothscan::hal {
namespace {

constexpr int kW = 8, kH = 6;
constexpr std::int64_t kPeriodUs = 33'333;

// A camera with a frame always ready: frame k has t_us = k * period and every
// depth pixel = k + 1. Its fd (an eventfd holding 1) is always readable.
class ScriptedDepthCamera final : public DepthCamera {
 public:
  core::Result<void> open() override {
    fd_ = ::eventfd(1, EFD_CLOEXEC | EFD_NONBLOCK);
    ++opens;
    return {};
  }
  core::Result<void> start() override { return {}; }
  void stop() override {}
  void close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  core::Result<void> restart() override { return {}; }
  int fd() const noexcept override { return fd_; }
  FrameStatus check_stall(std::int64_t) noexcept override { return FrameStatus::Ok; }
  CameraStats stats() const noexcept override { return {}; }
  std::string_view last_error() const noexcept override { return ""; }
  std::string_view name() const noexcept override { return "scripted"; }
  FrameStatus read(core::DepthFrame& into) noexcept override {
    if (fd_ < 0) return FrameStatus::Unsupported;
    if (!into.depth_mm.reshape(kW, kH)) return FrameStatus::Unsupported;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) into.depth_mm.at(x, y) = static_cast<std::uint16_t>(next + 1);
    into.t_us = first_t_us + next * kPeriodUs;
    ++next;
    return FrameStatus::Ok;
  }
  ~ScriptedDepthCamera() override { close(); }

  int next = 0;
  int opens = 0;
  std::int64_t first_t_us = 1'000'000;

 private:
  int fd_ = -1;
};

struct Rig {
  explicit Rig(FaultParams p) {
    auto inner = std::make_unique<ScriptedDepthCamera>();
    scripted = inner.get();
    camera = std::make_unique<FaultDepthCamera>(std::move(inner), std::move(p));
    frame.depth_mm.allocate(kW, kH);
    EXPECT_TRUE(camera->open());
    EXPECT_TRUE(camera->start());
  }
  FrameStatus read() { return camera->read(frame); }
  bool readable(int timeout_ms) {
    pollfd p{camera->fd(), POLLIN, 0};
    return ::poll(&p, 1, timeout_ms) == 1;
  }
  ScriptedDepthCamera* scripted = nullptr;
  std::unique_ptr<FaultDepthCamera> camera;
  core::DepthFrame frame;
};

FaultParams fault(FaultKind kind, int after_frames) {
  FaultParams p;
  p.kind = kind;
  p.after_frames = after_frames;
  return p;
}

TEST(FaultCamera, TruncatedFramesComeOutAsBadFramesFromTheHalConverterNeverAsImages) {
  for (const int keep : {0, 50, 99}) {
    FaultParams p = fault(FaultKind::Truncate, 2);
    p.frames = 3;
    p.keep_percent = keep;
    Rig rig(p);
    ASSERT_TRUE(rig.readable(0)) << "the fault layer's fd must be readable when the inner camera is";
    EXPECT_EQ(rig.read(), FrameStatus::Ok);
    EXPECT_EQ(rig.read(), FrameStatus::Ok);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(rig.read(), FrameStatus::BadFrame) << "truncated frame " << i << " at keep_percent " << keep;
      EXPECT_NE(rig.camera->last_error().find("truncated"), std::string_view::npos) << rig.camera->last_error();
      EXPECT_NE(rig.camera->last_error().find("scripted"), std::string_view::npos) << "names the camera";
    }
    EXPECT_EQ(rig.read(), FrameStatus::Ok) << "the fault ends after `frames` frames";
    EXPECT_EQ(rig.frame.depth_mm.at(0, 0), 6) << "the frame after the fault is the inner camera's sixth";
    EXPECT_EQ(rig.camera->stats().bad_frames, 3u);
    EXPECT_EQ(rig.camera->stats().frames, 3u);
  }
}

TEST(FaultCamera, ReorderedFramesAreStampedBeforeTheirPredecessor) {
  FaultParams p = fault(FaultKind::Reorder, 3);
  p.frames = 2;
  Rig rig(p);
  std::vector<std::int64_t> t;
  for (int i = 0; i < 7; ++i) {
    ASSERT_EQ(rig.read(), FrameStatus::Ok);
    t.push_back(rig.frame.t_us);
  }
  EXPECT_GT(t[2], t[1]);
  EXPECT_LT(t[3], t[2]) << "the first reordered frame goes back in time";
  EXPECT_LT(t[4], t[3]) << "and the second further";
  EXPECT_GT(t[5], t[2]) << "then the real timestamps again";
  EXPECT_EQ(t[6] - t[5], kPeriodUs);
}

TEST(FaultCamera, AVanishedCameraSaysNoDeviceThenRefusesToOpenUntilItsDurationPassed) {
  FaultParams p = fault(FaultKind::Vanish, 2);
  p.duration_ms = 150;
  Rig rig(p);
  EXPECT_EQ(rig.read(), FrameStatus::Ok);
  EXPECT_EQ(rig.read(), FrameStatus::Ok);
  EXPECT_EQ(rig.read(), FrameStatus::NoDevice);
  EXPECT_NE(rig.camera->last_error().find("vanished"), std::string_view::npos) << rig.camera->last_error();
  EXPECT_EQ(rig.read(), FrameStatus::Unsupported) << "a lost device stays lost until close() and open()";
  rig.camera->close();
  auto refused = rig.camera->open();
  ASSERT_FALSE(refused) << "open() while the camera is gone";
  EXPECT_EQ(refused.error().code, core::Errc::Device);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(rig.camera->open());
  ASSERT_TRUE(rig.camera->start());
  EXPECT_EQ(rig.read(), FrameStatus::Ok) << "the camera is back after duration_ms";
  EXPECT_EQ(rig.read(), FrameStatus::Ok) << "and the fault does not repeat";
}

TEST(FaultCamera, AStoppedStreamDropsFramesReportsOneStallPerTimeoutAndResumes) {
  FaultParams p = fault(FaultKind::Stop, 1);
  p.duration_ms = 400;
  p.stall_timeout_ms = 100;
  Rig rig(p);
  EXPECT_EQ(rig.read(), FrameStatus::Ok);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(rig.read(), FrameStatus::Again) << "frames are dropped while stopped";
  EXPECT_EQ(rig.camera->check_stall(monotonic_now_us()), FrameStatus::Ok) << "not yet silent for the timeout";
  std::this_thread::sleep_for(std::chrono::milliseconds(130));
  EXPECT_EQ(rig.read(), FrameStatus::Again);
  EXPECT_EQ(rig.camera->check_stall(monotonic_now_us()), FrameStatus::Timeout);
  EXPECT_NE(rig.camera->last_error().find("no frame for"), std::string_view::npos) << rig.camera->last_error();
  EXPECT_EQ(rig.camera->check_stall(monotonic_now_us()), FrameStatus::Ok) << "one Timeout per stall";
  ASSERT_TRUE(rig.camera->restart());
  std::this_thread::sleep_for(std::chrono::milliseconds(130));
  EXPECT_EQ(rig.camera->check_stall(monotonic_now_us()), FrameStatus::Timeout)
      << "restart() re-arms the stall, and does not end the fault";
  FrameStatus st = FrameStatus::Again;
  while (st == FrameStatus::Again && std::chrono::steady_clock::now() - start < std::chrono::seconds(3)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    st = rig.read();
  }
  EXPECT_EQ(st, FrameStatus::Ok) << "frames flow again after duration_ms";
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(400));
  EXPECT_GE(rig.camera->stats().dropped, 3u);
  EXPECT_EQ(rig.camera->stats().stalls, 2u);
}

TEST(FaultCamera, ALateStreamIsSilentForItsDelayThenDeliversFramesWithTheirOwnTimes) {
  FaultParams p = fault(FaultKind::Late, 1);
  p.delay_ms = 200;
  Rig rig(p);
  EXPECT_EQ(rig.read(), FrameStatus::Ok);
  const std::int64_t held_from = monotonic_now_us();
  EXPECT_EQ(rig.read(), FrameStatus::Again) << "held";
  EXPECT_FALSE(rig.readable(100)) << "the fd must not wake the caller while held (the inner fd is readable)";
  EXPECT_TRUE(rig.readable(1000)) << "the delay's end wakes the caller";
  EXPECT_GE(monotonic_now_us() - held_from, 190'000);
  const int before = rig.scripted->next;
  EXPECT_EQ(rig.read(), FrameStatus::Ok);
  EXPECT_EQ(rig.scripted->next, before + 1) << "the queued frame, not a skipped one";
  EXPECT_EQ(rig.read(), FrameStatus::Ok);
}

TEST(FaultCamera, WithAStartFileTheCountBeginsWhenTheFileAppears) {
  boothscan::test::TempDir dir("fault-start");
  FaultParams p = fault(FaultKind::Truncate, 1);
  p.start_file = dir / "go";
  Rig rig(p);
  for (int i = 0; i < 10; ++i) ASSERT_EQ(rig.read(), FrameStatus::Ok) << "no fault before the file exists";
  std::ofstream(dir / "go").put('1');
  EXPECT_EQ(rig.read(), FrameStatus::Ok) << "after_frames = 1 after the file appeared";
  EXPECT_EQ(rig.read(), FrameStatus::BadFrame);
  EXPECT_EQ(rig.read(), FrameStatus::Ok);
}

// ---------------------------------------------------------------- stream monitor

TEST(StreamMonitor, RejectsAFrameStampedAtOrBeforeThePreviousAndOpensAnEpisode) {
  StreamMonitor m;
  EXPECT_EQ(m.frame(1000, 1000), StreamMonitor::Verdict::Accept);
  EXPECT_EQ(m.frame(2000, 2000), StreamMonitor::Verdict::Accept);
  EXPECT_FALSE(m.faulty());
  EXPECT_EQ(m.frame(2000, 2100), StreamMonitor::Verdict::Reject) << "equal timestamps";
  EXPECT_EQ(m.frame(1500, 2200), StreamMonitor::Verdict::Reject) << "earlier timestamp";
  EXPECT_TRUE(m.faulty());
  EXPECT_EQ(m.faults(), kFaultOutOfOrder);
  EXPECT_EQ(m.take_new(), kFaultOutOfOrder);
  EXPECT_EQ(m.take_new(), 0u) << "reported once";
  m.bad_frame(2300);
  EXPECT_EQ(m.take_new(), kFaultBadFrame) << "a new kind joining the episode is reported too";
  EXPECT_NE(m.describe(m.faults()).find("2 out-of-order"), std::string::npos) << m.describe(m.faults());
  EXPECT_EQ(m.frame(3000, 3000), StreamMonitor::Verdict::Accept) << "the next in-order frame is taken";
}

TEST(StreamMonitor, AnEpisodeEndsAfterRecoverFramesGoodFramesAndStaysVisibleToCapturesItOverlapped) {
  StreamMonitor m({.late_us = 100'000, .recover_frames = 3});
  std::int64_t t = 1'000'000;
  m.frame(t, t);
  t += kPeriodUs;
  m.frame(t, t + 150'000);  // late
  EXPECT_EQ(m.faults(), kFaultLate);
  m.bad_frame(t + 160'000);
  EXPECT_EQ(m.faults(), kFaultLate | kFaultBadFrame);
  EXPECT_NE(m.describe(m.faults()).find("150 ms late"), std::string::npos) << m.describe(m.faults());
  for (int i = 0; i < 2; ++i) {
    t += kPeriodUs;
    m.frame(t, t);
  }
  EXPECT_TRUE(m.faulty()) << "two good frames of three";
  t += kPeriodUs;
  m.frame(t, t);
  const std::int64_t ended = t;
  EXPECT_FALSE(m.faulty());
  EXPECT_TRUE(m.take_ended());
  EXPECT_EQ(m.faults(), 0u);
  EXPECT_EQ(m.faults_since(ended - 500'000), kFaultLate | kFaultBadFrame) << "a capture reaching back into it";
  EXPECT_EQ(m.faults_since(ended + 1), 0u) << "a capture entirely after it";
}

TEST(StreamMonitor, FramesStampedBeforeTheStreamWasStartedAreNotLate) {
  StreamMonitor m({.late_us = 100'000, .recover_frames = 2});
  m.started(2'000'000);
  EXPECT_EQ(m.frame(1'000'000, 2'100'000), StreamMonitor::Verdict::Accept);
  EXPECT_FALSE(m.faulty()) << "queued before anyone read the stream";
  m.frame(2'000'100, 2'300'000);
  EXPECT_EQ(m.faults(), kFaultLate) << "stamped after the start and 300 ms old";
}

TEST(StreamMonitor, AStallOrLossBreaksOnlyCapturesReachingBackToIt) {
  StreamMonitor m({.late_us = 100'000, .recover_frames = 2});
  m.bad_frame(1'000'000);
  EXPECT_FALSE(m.break_since(0)) << "a bad frame does not break a capture";
  m.lost(2'000'000);
  EXPECT_TRUE(m.break_since(1'500'000)) << "frames from before the loss";
  EXPECT_FALSE(m.break_since(2'000'001)) << "frames all after it";
  EXPECT_EQ(m.faults(), kFaultBadFrame | kFaultLost);
}

TEST(StreamMonitor, ALateFrameDoesNotCountTowardsRecovery) {
  StreamMonitor m({.late_us = 100'000, .recover_frames = 2});
  m.stall(0);
  std::int64_t t = 1'000'000;
  for (int i = 0; i < 5; ++i, t += kPeriodUs) m.frame(t, t + 200'000);
  EXPECT_TRUE(m.faulty());
  EXPECT_EQ(m.faults(), kFaultStall | kFaultLate);
  m.frame(t, t);
  m.frame(t + kPeriodUs, t + kPeriodUs);
  EXPECT_FALSE(m.faulty());
}

// ---------------------------------------------------------------- config

TEST(ReplayFaultConfig, TheTableMapsOntoTheFaultLayerWithTheStreamsTimeout) {
  auto c = config::parse_config(R"(
[camera.depth]
backend = "replay"
[camera.color]
backend = "replay"
timeout_ms = 750
[replay]
recording = "/rec"
[replay.fault]
kind = "truncate"
stream = "color"
start_file = "/run/go"
after_frames = 5
frames = 7
duration_ms = 0
delay_ms = 900
keep_percent = 10
)",
                                "fault.toml");
  ASSERT_TRUE(c) << c.error().message;
  const FaultParams p = daemon::camera_setup(*c).fault;
  EXPECT_EQ(p.kind, FaultKind::Truncate);
  EXPECT_EQ(p.stream, FaultStream::Color);
  EXPECT_EQ(p.start_file, "/run/go");
  EXPECT_EQ(p.after_frames, 5);
  EXPECT_EQ(p.frames, 7);
  EXPECT_EQ(p.duration_ms, 0);
  EXPECT_EQ(p.delay_ms, 900);
  EXPECT_EQ(p.keep_percent, 10);
  EXPECT_EQ(p.stall_timeout_ms, 750);
  auto cams = make_cameras(daemon::camera_setup(*c));
  ASSERT_TRUE(cams) << cams.error().message;
  EXPECT_NE(dynamic_cast<FaultColorCamera*>(cams->color.get()), nullptr) << "the colour stream is wrapped";
  EXPECT_EQ(dynamic_cast<FaultDepthCamera*>(cams->depth.get()), nullptr) << "the depth stream is not";
}

TEST(ReplayFaultConfig, UnknownKindsAndLiveCamerasAreRefusedNamingTheKey) {
  auto bad = config::parse_config("[camera.depth]\nbackend = \"replay\"\n[camera.color]\nbackend = \"replay\"\n"
                                  "[replay]\nrecording = \"/rec\"\n[replay.fault]\nkind = \"melt\"\n",
                                  "f.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("replay.fault.kind"), std::string::npos) << bad.error().message;
  EXPECT_NE(bad.error().message.find("truncate"), std::string::npos) << "lists the kinds: " << bad.error().message;
  auto live = config::parse_config(
      "[camera.depth]\ndevice = \"/dev/video0\"\n[camera.depth.intrinsics]\nfx = 500.0\nfy = 500.0\n"
      "[camera.color]\ndevice = \"/dev/video1\"\n[camera.color.intrinsics]\nfx = 500.0\nfy = 500.0\n"
      "[replay.fault]\nkind = \"stop\"\n",
      "f.toml");
  ASSERT_FALSE(live) << "a fault on live cameras";
  EXPECT_NE(live.error().message.find("replay.fault.kind"), std::string::npos) << live.error().message;
}

TEST(ReplayFaultConfig, FaultKeysWithoutAKindAreDefaultsSoThePrintedConfigReadsBackTheSame) {
  auto c = config::parse_config("[camera.depth]\nbackend = \"replay\"\n[camera.color]\nbackend = \"replay\"\n"
                                "[replay]\nrecording = \"/rec\"\n[replay.fault]\nafter_frames = 5\n",
                                "f.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(c->replay.fault == config::ReplayFaultConfig{}) << "after_frames " << c->replay.fault.after_frames;
  auto again = config::parse_config(config::print_config(*c), "printed.toml");
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_TRUE(*again == *c);
}

TEST(ReplayFaultConfig, AConfigWithoutAFaultPrintsNoFaultTable) {
  auto c = config::parse_config("[camera.depth]\nbackend = \"replay\"\n[camera.color]\nbackend = \"replay\"\n"
                                "[replay]\nrecording = \"/rec\"\n",
                                "f.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(daemon::camera_setup(*c).fault.kind, FaultKind::None);
  EXPECT_EQ(config::print_config(*c).find("[replay.fault]"), std::string::npos)
      << "the digest of a booth without a fault must not change";
  auto cams = make_cameras(daemon::camera_setup(*c));
  ASSERT_TRUE(cams);
  EXPECT_EQ(dynamic_cast<FaultDepthCamera*>(cams->depth.get()), nullptr);
  c->replay.fault.kind = config::FaultKind::Late;
  c->replay.fault.delay_ms = 321;
  const std::string text = config::print_config(*c);
  EXPECT_NE(text.find("[replay.fault]\nkind = \"late\""), std::string::npos) << text;
  auto again = config::parse_config(text, "printed.toml");
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_TRUE(*again == *c) << "the fault table round-trips:\n" << text;
}

}  // namespace
}  // namespace boothscan::hal
