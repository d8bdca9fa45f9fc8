// tests/fuzz/control_protocol_fuzz.cpp — one control-socket line through the
// parser, then answered the way the daemon's dispatcher answers each command
// (every response builder), with fields taken from the request. Every
// response must be one JSON object line.
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "daemon/control_protocol.h"

using namespace boothscan::daemon;

namespace {

void check_line(const std::string& response) {
  if (response.empty() || response.back() != '\n' || response.find('\n') != response.size() - 1) std::abort();
  const auto j = nlohmann::json::parse(response, nullptr, false);
  if (!j.is_object() || !j.contains("ok")) std::abort();
}

std::string dispatch(const Request& r) {
  ScanReply scan;
  scan.id = r.id.empty() ? "20261214-223015-042" : r.id;
  scan.path = "/var/lib/boothscan/scans/" + scan.id;
  switch (r.cmd) {
    case Command::Capture:
      if (!r.wait) return capture_accepted_response(scan.id);
      scan.timings_ms = {{"filter", 1.5}, {"segment", 2.0}};
      scan.vertices = 10;
      scan.faces = 12;
      return capture_done_response(scan);
    case Command::Status: {
      StatusInfo s;
      s.state = "ready";
      s.detail = r.id;
      s.last_scan = r.id;
      return status_response(s);
    }
    case Command::List: return list_response({scan, scan});
    case Command::Get:
      if (!is_valid_scan_id(r.id) && r.id != "latest") std::abort();  // the parser must have refused it
      return get_response(scan);
    case Command::Calibrate: return calibrate_response({10, 0.5, "/var/lib/boothscan/background.png", 0.9});
  }
  return error_response(ErrorCode::Internal, "unreachable");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  ParseLimits limits;
  limits.max_line_bytes = 4096;
  auto r = parse_request(line, limits);
  if (!r) {
    check_line(error_response(r.error()));
    return 0;
  }
  check_line(dispatch(*r));
  return 0;
}
