// daemon/control_protocol.h — the control socket's wire format: one JSON
// object per line each way (README "Control protocol" is the user-facing text).
//
// Requests (one line, at most ControlConfig::max_line_bytes bytes before '\n'):
//   {"cmd":"capture"}                  trigger a scan; answer at once
//   {"cmd":"capture","wait":true}      trigger a scan; answer when it is written
//   {"cmd":"status"}                   state, background, last scan
//   {"cmd":"list"}                     every complete scan, oldest first
//   {"cmd":"get","id":"<id>|latest"}   one scan's directory
//   {"cmd":"calibrate"}                record the empty booth's background depth
// Any field other than "cmd" and the command's own fields is bad_request (a
// typo such as "wiat" is reported, not ignored).
//
// Responses: {"ok":true,...} or {"ok":false,"error":CODE,"message":TEXT}, one
// line each, always ending in '\n'. CODE is one of error_code_name()'s strings;
// TEXT is for people and may change.
//
// Everything here is a pure function of its arguments: no I/O, no globals, no
// exceptions escape (nlohmann's are caught). Safe to call from any thread.
#pragma once

#include <cstdint>
#include <expected>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/error.h"

namespace boothscan::daemon {

// ------------------------------------------------------------------ requests

enum class Command { Capture, Status, List, Get, Calibrate };

// The command's wire name ("capture", ...).
const char* command_name(Command command) noexcept;

struct Request {
  Command cmd = Command::Status;
  bool wait = false;  // capture only: reply when the scan is written (or failed)
  // get only: a scan id, or "latest". A scan id is 1..kMaxScanIdBytes of
  // [A-Za-z0-9._-], not starting with '.', so it is always a single path
  // component inside the scans directory (never "..", never a '/').
  std::string id;
};

inline constexpr std::size_t kMaxScanIdBytes = 128;

// True when `id` is a well-formed scan id as defined above ("latest" is not an
// id: the parser accepts it separately for get).
bool is_valid_scan_id(std::string_view id) noexcept;

// ------------------------------------------------------------------ errors

enum class ErrorCode {
  BadJson,           // bad_json: the line is not a JSON object
  BadRequest,        // bad_request: missing "cmd", a field of the wrong type, an unknown field, a bad id
  UnknownCommand,    // unknown_command: "cmd" names no command
  TooLong,           // too_long: the line exceeds max_line_bytes (the line is dropped)
  TooManyClients,    // too_many_clients: max_clients connections are open (then closed)
  PermissionDenied,  // permission_denied: the peer is not root, the daemon's user or in the socket's group (then closed)
  Timeout,           // timeout: no request within idle_timeout_ms (then closed)
  Busy,              // busy: a scan or calibration is already running; nothing was queued
  NotFound,          // not_found: no scan with that id (or no scan at all for "latest")
  NotReady,          // not_ready: the daemon cannot capture now (starting, degraded: a camera is lost)
  ScanFailed,        // scan_failed: the capture ran and failed (message says which stage and why)
  Io,                // io: storage could not be read or written (disk full, permissions)
  ShuttingDown,      // shutting_down: the daemon is stopping; a waiting capture was cancelled
  Internal,          // internal: a bug, or a response larger than the server's output buffer
};

// The wire name ("bad_json", ...). Stable: clients switch on it.
const char* error_code_name(ErrorCode code) noexcept;

// The code a failed capture or calibration reports for a core error:
// Busy -> busy, Io -> io, Cancelled -> shutting_down, Internal -> internal,
// anything else (InvalidInput, LimitExceeded, Device, Solver) -> scan_failed.
ErrorCode error_code_for(core::Errc code) noexcept;

struct ProtocolError {
  ErrorCode code = ErrorCode::Internal;
  std::string message;
};

// ------------------------------------------------------------------ parsing

struct ParseLimits {
  std::size_t max_line_bytes = 4096;  // config: control.max_line_bytes
};

// Parses one request line (without its '\n'; a trailing '\r' is tolerated).
// Errors: too_long (line.size() > max_line_bytes, checked before parsing),
// bad_json (not JSON, a NUL byte anywhere, or JSON but not an object), bad_request (no "cmd", "cmd"
// not a string, "wait" not a boolean, "id" missing or not a valid id, an
// unknown field), unknown_command. Never throws.
std::expected<Request, ProtocolError> parse_request(std::string_view line, const ParseLimits& limits = {});

// ------------------------------------------------------------------ responses
// Every builder returns one line: compact JSON plus '\n'. Strings are escaped
// by nlohmann (invalid UTF-8 in a message is replaced, never thrown).

// {"ok":false,"error":CODE,"message":TEXT}
std::string error_response(ErrorCode code, std::string_view message);
inline std::string error_response(const ProtocolError& error) { return error_response(error.code, error.message); }

// {"ok":true} merged with `fields` (an object; "ok" in it is overwritten).
// The escape hatch for answers the typed builders below do not cover.
std::string ok_response(const nlohmann::json& fields);

// One complete scan, as list/get/capture report it.
struct ScanReply {
  std::string id;
  std::string path;  // absolute path of the scan directory (never the `latest` symlink)
  std::string time;  // ISO 8601 UTC, "2024-05-01T12:00:00Z"; "" = omitted
  std::vector<std::pair<std::string, double>> timings_ms;  // stage name -> ms, in pipeline order; empty = omitted
  long long vertices = -1;  // -1 = omitted
  long long faces = -1;     // -1 = omitted
};

// capture (wait=false), accepted: {"ok":true,"accepted":true,"scan":ID}
// (`scan_id` "" = the id is not known yet: "scan" omitted).
std::string capture_accepted_response(std::string_view scan_id);

// capture (wait=true), done: {"ok":true,"scan":ID,"path":P,"time":T,"timings_ms":{...},"vertices":N,"faces":N}
std::string capture_done_response(const ScanReply& scan);

struct StatusInfo {
  std::string state;       // starting, ready, capturing, reconstructing, writing, degraded, stopping
  bool busy = false;       // a scan or calibration is running: capture would answer busy
  std::string detail;      // why degraded / what is running; "" = omitted
  bool background_set = false;
  double background_age_s = -1;  // seconds since calibrate; -1 = omitted (no background)
  std::string last_scan;   // id of the newest complete scan; "" = null
  long long scans = 0;     // complete scans stored
  double uptime_s = 0;
  std::string version;     // software version
  // The newest failed scan since start-up (disk full, no person, ...); scan "" = null.
  std::string last_failure_scan;
  std::string last_failure_error;    // protocol error code, e.g. "io", "scan_failed"
  std::string last_failure_message;  // what failed and where
  double last_failure_age_s = 0;     // seconds since it failed
  // Camera faults going on now, one per stream ("depth: 3 bad frame(s) ..."); empty = healthy.
  std::vector<std::string> camera_faults;
};

// {"ok":true,"state":S,"busy":B,"detail":D,"background":{"set":B,"age_s":X},
//  "last_scan":ID|null,"scans":N,"uptime_s":X,"version":V,
//  "last_failure":{"scan":ID,"error":CODE,"message":M,"age_s":X}|null,
//  "camera_faults":[TEXT,...]}
std::string status_response(const StatusInfo& status);

// {"ok":true,"scans":[{"id":..,"path":..,"time":..},...]}  (timings omitted in the list)
std::string list_response(const std::vector<ScanReply>& scans);

// {"ok":true,"scan":ID,"path":P,"time":T,...}  (same fields as capture_done_response)
std::string get_response(const ScanReply& scan);

struct CalibrationInfo {
  int frames = 0;         // depth frames averaged
  double duration_s = 0;  // time span they covered
  std::string path;       // where the background is kept (state directory)
  double valid_fraction = 0;  // share of pixels with depth in the average, 0..1
};

// {"ok":true,"background":{"frames":N,"duration_s":X,"path":P,"valid_fraction":X}}
std::string calibrate_response(const CalibrationInfo& calibration);

}  // namespace boothscan::daemon
