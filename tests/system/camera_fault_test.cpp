// tests/system/camera_fault_test.cpp — the real boothscand with a camera
// fault injected into one replayed stream ([replay.fault], hal/fault_camera.h)
// while a capture is under way: the trigger is accepted, and during its
// countdown the test creates the fault's start_file, so the fault strikes
// after the capture began and before its frames are frozen.
// Each fault must be reported (log line naming the camera, status
// camera_faults), the capture must either fail with its failed-scan record
// saying why or be written with capture_warnings in scan.json, and the booth
// must recover and scan cleanly afterwards.
#include <gtest/gtest.h>

#include "tests/system/booth.h"

namespace {

using namespace boothscan::system_test;

struct Outcome {
  std::string id;
  json status;                // the status that showed a camera fault
  json failed;                // <id>.failed.json, or null
  json scan;                  // <id>/scan.json, or null
};

class FaultBooth {
 public:
  FaultBooth(const std::string& kind, const std::string& stream, Keys extra)
      : start_dir_("camera-fault-start") {
    Keys keys = {{"replay.fault.kind", "\"" + kind + "\""},
                 {"replay.fault.stream", "\"" + stream + "\""},
                 {"replay.fault.start_file", "\"" + (start_dir_ / "go").string() + "\""},
                 {"replay.fault.after_frames", "0"},
                 {"trigger.countdown_s", "1"}};
    for (auto& [k, v] : extra) keys[k] = v;
    booth_ = std::make_unique<Booth>(keys);
  }
  Booth& b() { return *booth_; }

  // Trigger, strike the fault `strike_after` into the countdown, wait for the
  // scan's end.
  Outcome capture_through_fault(std::chrono::milliseconds strike_after = std::chrono::milliseconds(0)) {
    Outcome out;
    const json accepted = b().request(R"({"cmd":"capture"})");
    EXPECT_TRUE(accepted.value("accepted", false)) << accepted.dump() << "\nlog:\n" << b().log();
    out.id = accepted.value("scan", "");
    std::this_thread::sleep_for(strike_after);
    std::ofstream(start_dir_ / "go").put('1');
    const auto end = Clock::now() + std::chrono::seconds(20);
    bool settled = false;
    while (Clock::now() < end && !settled) {
      const json s = b().request(R"({"cmd":"status"})", std::chrono::milliseconds(2000));
      if (s.is_object() && !s["camera_faults"].empty() && out.status.is_null()) out.status = s;
      settled = s.is_object() && !s.value("busy", true) &&
                (s.value("last_scan", json()) == out.id ||
                 (s["last_failure"].is_object() && s["last_failure"].value("scan", "") == out.id));
      if (!settled) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    EXPECT_TRUE(settled) << "scan " << out.id << " neither written nor failed\nlog:\n" << b().log();
    const fs::path record = b().scans() / (out.id + ".failed.json");
    if (fs::exists(record)) out.failed = json::parse(read_file(record), nullptr, false);
    const fs::path scan = b().scans() / out.id / "scan.json";
    if (fs::exists(scan)) out.scan = json::parse(read_file(scan), nullptr, false);
    return out;
  }

  // Waits until no camera fault is reported and the booth is ready, then
  // lets the ring refill with frames from after the fault; a capture then
  // must be written without warnings.
  void expect_clean_scan_after_recovery() {
    const auto end = Clock::now() + std::chrono::seconds(20);
    json s;
    while (Clock::now() < end) {
      s = b().request(R"({"cmd":"status"})", std::chrono::milliseconds(2000));
      if (s.is_object() && s["camera_faults"].empty() && s.value("state", "") == "ready") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(s.is_object() && s["camera_faults"].empty() && s.value("state", "") == "ready")
        << "not recovered: " << s.dump() << "\nlog:\n" << b().log();
    EXPECT_NE(b().log().find("recovered from a camera fault"), std::string::npos) << b().log();
    std::this_thread::sleep_for(std::chrono::milliseconds(1200));
    const json r = capture_wait(b());
    ASSERT_TRUE(r.value("ok", false)) << "a capture after recovery: " << r.dump() << "\nlog:\n" << b().log();
    const json scan = json::parse(read_file(b().scans() / r.value("scan", "") / "scan.json"), nullptr, false);
    EXPECT_FALSE(scan.contains("capture_warnings")) << "a clean capture with warnings: " << scan.dump();
  }

 private:
  boothscan::test::TempDir start_dir_;
  std::unique_ptr<Booth> booth_;
};

// The log's "camera fault" line for `stream` names the recording (the camera).
void expect_fault_logged(Booth& b, const std::string& stream, const std::string& what) {
  const std::string log = b.log();
  const std::string head = stream + " (" + recording().string() + "): camera fault: ";
  const auto at = log.find(head);
  ASSERT_NE(at, std::string::npos) << "no line starting '" << head << "'; log:\n" << log;
  const std::string line = log.substr(at, log.find('\n', at) - at);
  EXPECT_NE(line.find(what), std::string::npos) << "expected '" << what << "' in: " << line;
}

void expect_failed_saying(const Outcome& o, const std::string& why, Booth& b) {
  EXPECT_TRUE(o.scan.is_null()) << "a scan was written from a broken capture: " << o.scan.dump();
  ASSERT_TRUE(o.failed.is_object()) << "no failed-scan record for " << o.id << "\nlog:\n" << b.log();
  EXPECT_EQ(o.failed.value("id", ""), o.id);
  const std::string message = o.failed.value("message", "");
  EXPECT_NE(message.find(why), std::string::npos) << "the record says: " << message;
}

void expect_written_warning(const Outcome& o, const std::string& stream, const std::string& what, Booth& b) {
  EXPECT_TRUE(o.failed.is_null()) << "failed: " << o.failed.dump() << "\nlog:\n" << b.log();
  ASSERT_TRUE(o.scan.is_object()) << "no scan.json for " << o.id << "\nlog:\n" << b.log();
  ASSERT_TRUE(o.scan.contains("capture_warnings")) << "a scan from a faulty capture without a warning: "
                                                   << o.scan.dump();
  bool found = false;
  for (const auto& w : o.scan["capture_warnings"]) {
    const std::string text = w.get<std::string>();
    found = found || (text.starts_with(stream) && text.find(what) != std::string::npos);
  }
  EXPECT_TRUE(found) << "expected a '" << stream << "' warning with '" << what
                     << "': " << o.scan["capture_warnings"].dump();
}

void expect_status_named(const Outcome& o, const std::string& stream, const std::string& what) {
  ASSERT_TRUE(o.status.is_object()) << "status never listed a camera fault";
  const std::string faults = o.status["camera_faults"].dump();
  EXPECT_NE(faults.find(stream + ": "), std::string::npos) << faults;
  EXPECT_NE(faults.find(what), std::string::npos) << faults;
}

TEST(CameraFault, ADepthCameraVanishingMidCaptureFailsTheScanWithItsRecordAndComesBack) {
  FaultBooth f("vanish", "depth", {{"replay.fault.duration_ms", "1000"}});
  ASSERT_NO_FATAL_FAILURE(f.b().start_ready());
  const Outcome o = f.capture_through_fault();
  expect_failed_saying(o, "vanished", f.b());
  expect_status_named(o, "depth", "lost");
  expect_fault_logged(f.b(), "depth", "lost");
  f.expect_clean_scan_after_recovery();
  EXPECT_EQ(count_of(f.b().log(), "cameras back"), 1) << "reopened once the camera was back:\n" << f.b().log();
  EXPECT_EQ(f.b().stop(), 0) << f.b().log();
}

TEST(CameraFault, ADepthStreamThatStopsFailsTheScanRefusesTriggersAndResumes) {
  FaultBooth f("stop", "depth", {{"replay.fault.duration_ms", "2500"}, {"camera.depth.timeout_ms", "600"}});
  ASSERT_NO_FATAL_FAILURE(f.b().start_ready());
  const Outcome o = f.capture_through_fault();
  expect_failed_saying(o, "no frame for", f.b());
  expect_status_named(o, "depth", "stalled");
  expect_fault_logged(f.b(), "depth", "stalled");
  // The operator's view, through the real CLI, while the stream is still stopped.
  const CommandResult cli = run_command(cli_bin().string() + " status --socket " + f.b().socket().string());
  EXPECT_EQ(cli.rc, 0) << cli.output;
  EXPECT_NE(cli.output.find("camera fault: depth: stalled"), std::string::npos) << cli.output;
  const json refused = f.b().request(R"({"cmd":"capture"})");
  if (refused.value("error", "") != "not_ready")  // the stop may already be over on a slow machine
    EXPECT_TRUE(refused.value("accepted", false)) << refused.dump();
  else
    EXPECT_NE(refused.value("message", "").find("stalled"), std::string::npos) << refused.dump();
  if (refused.value("accepted", false)) {
    std::this_thread::sleep_for(std::chrono::seconds(2));  // let that capture end before the next
  }
  f.expect_clean_scan_after_recovery();
  EXPECT_EQ(f.b().stop(), 0) << f.b().log();
}

TEST(CameraFault, LateDepthFramesAreReportedAndTheScanCarriesAWarning) {
  FaultBooth f("late", "depth", {{"replay.fault.delay_ms", "800"}});
  ASSERT_NO_FATAL_FAILURE(f.b().start_ready());
  const Outcome o = f.capture_through_fault();
  expect_written_warning(o, "depth", "ms late", f.b());
  expect_status_named(o, "depth", "ms late");
  expect_fault_logged(f.b(), "depth", "ms late");
  f.expect_clean_scan_after_recovery();
  EXPECT_EQ(f.b().stop(), 0) << f.b().log();
}

TEST(CameraFault, TruncatedColourFramesAreBadFramesNeverImagesAndTheScanCarriesAWarning) {
  // The fault strikes 1.6 s into a 2 s countdown: its frames are among the
  // capture's (ring.capture_frames = 10, a third of a second). Placed by time,
  // not by a frame count, as a slow build (TSan) replays below 30 fps.
  FaultBooth f("truncate", "color",
               {{"replay.fault.frames", "10"}, {"replay.fault.keep_percent", "60"}, {"trigger.countdown_s", "2"}});
  ASSERT_NO_FATAL_FAILURE(f.b().start_ready());
  const Outcome o = f.capture_through_fault(std::chrono::milliseconds(1600));
  expect_written_warning(o, "colour", "bad frame(s)", f.b());
  expect_status_named(o, "colour", "bad frame");
  expect_fault_logged(f.b(), "colour", "bad frame");
  EXPECT_NE(f.b().log().find("truncated buffer"), std::string::npos) << "the hal's reason:\n" << f.b().log();
  f.expect_clean_scan_after_recovery();
  EXPECT_EQ(f.b().stop(), 0) << f.b().log();
}

TEST(CameraFault, OutOfOrderDepthTimestampsAreDroppedReportedAndTheScanCarriesAWarning) {
  FaultBooth f("reorder", "depth", {{"replay.fault.frames", "10"}, {"trigger.countdown_s", "2"}});
  ASSERT_NO_FATAL_FAILURE(f.b().start_ready());
  const Outcome o = f.capture_through_fault(std::chrono::milliseconds(1600));
  expect_written_warning(o, "depth", "out-of-order", f.b());
  expect_status_named(o, "depth", "out-of-order");
  expect_fault_logged(f.b(), "depth", "out-of-order");
  f.expect_clean_scan_after_recovery();
  EXPECT_EQ(f.b().stop(), 0) << f.b().log();
}

}  // namespace
