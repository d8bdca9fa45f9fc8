#include "daemon/control_protocol.h"

#include <nlohmann/json.hpp>

namespace boothscan::daemon {

using nlohmann::json;
// Answers keep their keys in the order written ("ok" first, timings in
// pipeline order): easier to read in a terminal than nlohmann's sorted keys.
using ojson = nlohmann::ordered_json;

namespace {

std::unexpected<ProtocolError> protocol_fail(ErrorCode code, std::string message) {
  return std::unexpected<ProtocolError>(ProtocolError{code, std::move(message)});
}

// Names a JSON value's type the way a user would ("a number", "a string").
std::string type_phrase(const json& value) {
  switch (value.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::string: return "a string";
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    case json::value_t::binary: return "binary";
    case json::value_t::discarded: return "nothing";
    default: return "a number";
  }
}

// A request echoed into an error message is cut short: messages stay one
// readable line even for a 1 MB request.
std::string quoted_prefix(std::string_view text) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  out.append(text.substr(0, kMax));
  if (text.size() > kMax) out += "...";
  out += "'";
  return out;
}

// Replacing invalid UTF-8 instead of throwing: a message may quote client
// bytes, and a reply must never fail to serialise.
std::string dump_line(const ojson& value) {
  std::string line = value.dump(-1, ' ', false, json::error_handler_t::replace);
  line += '\n';
  return line;
}

ojson scan_json(const ScanReply& scan, bool with_details) {
  ojson out = ojson::object();
  out["scan"] = scan.id;
  out["path"] = scan.path;
  if (!scan.time.empty()) out["time"] = scan.time;
  if (with_details) {
    if (!scan.timings_ms.empty()) {
      ojson timings = ojson::object();
      for (const auto& [stage, ms] : scan.timings_ms) timings[stage] = ms;
      out["timings_ms"] = std::move(timings);
    }
    if (scan.vertices >= 0) out["vertices"] = scan.vertices;
    if (scan.faces >= 0) out["faces"] = scan.faces;
  }
  return out;
}

struct CommandSpec {
  Command cmd;
  const char* name;
  const char* fields[2];  // allowed fields besides "cmd"
};

constexpr CommandSpec kCommands[] = {
    {Command::Capture, "capture", {"wait", nullptr}},
    {Command::Status, "status", {nullptr, nullptr}},
    {Command::List, "list", {nullptr, nullptr}},
    {Command::Get, "get", {"id", nullptr}},
    {Command::Calibrate, "calibrate", {nullptr, nullptr}},
};

}  // namespace

const char* command_name(Command command) noexcept {
  for (const auto& spec : kCommands)
    if (spec.cmd == command) return spec.name;
  return "unknown";
}

bool is_valid_scan_id(std::string_view id) noexcept {
  if (id.empty() || id.size() > kMaxScanIdBytes || id.front() == '.') return false;
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

const char* error_code_name(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::BadJson: return "bad_json";
    case ErrorCode::BadRequest: return "bad_request";
    case ErrorCode::UnknownCommand: return "unknown_command";
    case ErrorCode::TooLong: return "too_long";
    case ErrorCode::TooManyClients: return "too_many_clients";
    case ErrorCode::PermissionDenied: return "permission_denied";
    case ErrorCode::Timeout: return "timeout";
    case ErrorCode::Busy: return "busy";
    case ErrorCode::NotFound: return "not_found";
    case ErrorCode::NotReady: return "not_ready";
    case ErrorCode::ScanFailed: return "scan_failed";
    case ErrorCode::Io: return "io";
    case ErrorCode::ShuttingDown: return "shutting_down";
    case ErrorCode::Internal: return "internal";
  }
  return "internal";
}

ErrorCode error_code_for(core::Errc code) noexcept {
  switch (code) {
    case core::Errc::Busy: return ErrorCode::Busy;
    case core::Errc::Io: return ErrorCode::Io;
    case core::Errc::Cancelled: return ErrorCode::ShuttingDown;
    case core::Errc::Internal: return ErrorCode::Internal;
    case core::Errc::InvalidInput:
    case core::Errc::LimitExceeded:
    case core::Errc::Device:
    case core::Errc::Solver: return ErrorCode::ScanFailed;
  }
  return ErrorCode::Internal;
}

namespace {

std::expected<Request, ProtocolError> parse_request_unchecked(std::string_view line, const ParseLimits& limits) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.size() > limits.max_line_bytes)
    return protocol_fail(ErrorCode::TooLong, "request of " + std::to_string(line.size()) +
                                                 " bytes exceeds control.max_line_bytes = " +
                                                 std::to_string(limits.max_line_bytes));
  // nlohmann's lexer takes a NUL byte for the end of input, so
  // '{"cmd":"status"}\0anything' would parse as status: refuse NUL outright.
  if (const auto nul = line.find('\0'); nul != std::string_view::npos)
    return protocol_fail(ErrorCode::BadJson, "not JSON: a NUL byte at offset " + std::to_string(nul));
  // The non-throwing overload: a parse error yields a discarded value.
  json doc = json::parse(line.begin(), line.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return protocol_fail(ErrorCode::BadJson, "not JSON: " + quoted_prefix(line));
  if (!doc.is_object())
    return protocol_fail(ErrorCode::BadJson, "expected a JSON object such as {\"cmd\":\"status\"}, got " +
                                                 type_phrase(doc));
  const auto cmd_it = doc.find("cmd");
  if (cmd_it == doc.end())
    return protocol_fail(ErrorCode::BadRequest, "missing \"cmd\" (one of capture, status, list, get, calibrate)");
  if (!cmd_it->is_string())
    return protocol_fail(ErrorCode::BadRequest, "\"cmd\" must be a string, got " + type_phrase(*cmd_it));
  const auto& name = cmd_it->get_ref<const std::string&>();
  const CommandSpec* spec = nullptr;
  for (const auto& candidate : kCommands)
    if (name == candidate.name) spec = &candidate;
  if (!spec)
    return protocol_fail(ErrorCode::UnknownCommand, "unknown command " + quoted_prefix(name) +
                                                        " (commands: capture, status, list, get, calibrate)");

  for (const auto& [key, value] : doc.items()) {
    if (key == "cmd") continue;
    bool allowed = false;
    for (const char* field : spec->fields)
      if (field && key == field) allowed = true;
    if (!allowed)
      return protocol_fail(ErrorCode::BadRequest,
                           std::string(spec->name) + ": unknown field " + quoted_prefix(key));
  }

  Request request;
  request.cmd = spec->cmd;
  if (spec->cmd == Command::Capture) {
    if (auto it = doc.find("wait"); it != doc.end()) {
      if (!it->is_boolean())
        return protocol_fail(ErrorCode::BadRequest, "capture: \"wait\" must be true or false, got " + type_phrase(*it));
      request.wait = it->get<bool>();
    }
  } else if (spec->cmd == Command::Get) {
    const auto it = doc.find("id");
    if (it == doc.end())
      return protocol_fail(ErrorCode::BadRequest, "get: missing \"id\" (a scan id or \"latest\")");
    if (!it->is_string())
      return protocol_fail(ErrorCode::BadRequest, "get: \"id\" must be a string, got " + type_phrase(*it));
    const auto& id = it->get_ref<const std::string&>();
    if (id != "latest" && !is_valid_scan_id(id))
      return protocol_fail(ErrorCode::BadRequest,
                           "get: \"id\" " + quoted_prefix(id) +
                               " is not a scan id (1-128 of A-Z a-z 0-9 . _ -, not starting with '.') or \"latest\"");
    request.id = id;
  }
  return request;
}

}  // namespace

std::expected<Request, ProtocolError> parse_request(std::string_view line, const ParseLimits& limits) {
  // Nothing above should throw once parsing is non-throwing; out of memory is
  // the one way left, and a request must not take the daemon down.
  try {
    return parse_request_unchecked(line, limits);
  } catch (const std::exception& e) {
    return protocol_fail(ErrorCode::Internal, std::string("request not parsed: ") + e.what());
  }
}

std::string error_response(ErrorCode code, std::string_view message) {
  ojson out = ojson::object();
  out["ok"] = false;
  out["error"] = error_code_name(code);
  out["message"] = std::string(message);
  return dump_line(out);
}

namespace {

ojson with_ok(ojson fields) {
  ojson out = ojson::object();
  out["ok"] = true;
  for (auto& [key, value] : fields.items())
    if (key != "ok") out[key] = std::move(value);
  return out;
}

}  // namespace

std::string ok_response(const json& fields) {
  return dump_line(with_ok(fields.is_object() ? ojson(fields) : ojson::object()));
}

std::string capture_accepted_response(std::string_view scan_id) {
  ojson out = ojson::object();
  out["accepted"] = true;
  if (!scan_id.empty()) out["scan"] = std::string(scan_id);
  return dump_line(with_ok(std::move(out)));
}

std::string capture_done_response(const ScanReply& scan) { return dump_line(with_ok(scan_json(scan, true))); }

std::string get_response(const ScanReply& scan) { return dump_line(with_ok(scan_json(scan, true))); }

std::string status_response(const StatusInfo& status) {
  ojson out = ojson::object();
  out["state"] = status.state;
  out["busy"] = status.busy;
  if (!status.detail.empty()) out["detail"] = status.detail;
  ojson background = ojson::object();
  background["set"] = status.background_set;
  if (status.background_set && status.background_age_s >= 0) background["age_s"] = status.background_age_s;
  out["background"] = std::move(background);
  out["last_scan"] = status.last_scan.empty() ? ojson(nullptr) : ojson(status.last_scan);
  out["scans"] = status.scans;
  out["uptime_s"] = status.uptime_s;
  out["version"] = status.version;
  if (status.last_failure_scan.empty()) {
    out["last_failure"] = nullptr;
  } else {
    ojson failure = ojson::object();
    failure["scan"] = status.last_failure_scan;
    failure["error"] = status.last_failure_error;
    failure["message"] = status.last_failure_message;
    failure["age_s"] = status.last_failure_age_s;
    out["last_failure"] = std::move(failure);
  }
  out["camera_faults"] = status.camera_faults;
  return dump_line(with_ok(std::move(out)));
}

std::string list_response(const std::vector<ScanReply>& scans) {
  ojson list = ojson::array();
  for (const auto& scan : scans) {
    ojson entry = scan_json(scan, false);
    // In a list the id is the entry's name, not "the scan" of the answer.
    entry["id"] = entry["scan"];
    entry.erase("scan");
    list.push_back(std::move(entry));
  }
  ojson out = ojson::object();
  out["scans"] = std::move(list);
  return dump_line(with_ok(std::move(out)));
}

std::string calibrate_response(const CalibrationInfo& calibration) {
  ojson background = ojson::object();
  background["frames"] = calibration.frames;
  background["duration_s"] = calibration.duration_s;
  background["path"] = calibration.path;
  background["valid_fraction"] = calibration.valid_fraction;
  ojson out = ojson::object();
  out["background"] = std::move(background);
  return dump_line(with_ok(std::move(out)));
}

}  // namespace boothscan::daemon
