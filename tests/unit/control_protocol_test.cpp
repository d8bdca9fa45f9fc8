// The control protocol's parser and response builders (daemon/control_protocol.h).
#include "daemon/control_protocol.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>

namespace boothscan::daemon {
namespace {

using nlohmann::json;

// Every response is exactly one line of JSON object ending in '\n'.
json parse_line(const std::string& line) {
  EXPECT_FALSE(line.empty());
  EXPECT_EQ(line.back(), '\n') << "response does not end in a newline: " << line;
  EXPECT_EQ(line.find('\n'), line.size() - 1) << "response spans several lines: " << line;
  json doc = json::parse(line, nullptr, false);
  EXPECT_TRUE(doc.is_object()) << "response is not a JSON object: " << line;
  return doc;
}

ErrorCode error_of(std::string_view line) {
  auto request = parse_request(line);
  EXPECT_FALSE(request.has_value()) << "expected an error for " << line;
  return request ? ErrorCode::Internal : request.error().code;
}

TEST(ControlProtocol, ParsesEveryCommand) {
  struct Case {
    const char* line;
    Command cmd;
  } cases[] = {{R"({"cmd":"capture"})", Command::Capture},
               {R"({"cmd":"status"})", Command::Status},
               {R"({"cmd":"list"})", Command::List},
               {R"({"cmd":"get","id":"latest"})", Command::Get},
               {R"({"cmd":"calibrate"})", Command::Calibrate}};
  for (const auto& c : cases) {
    auto request = parse_request(c.line);
    ASSERT_TRUE(request.has_value()) << c.line << ": " << request.error().message;
    EXPECT_EQ(request->cmd, c.cmd) << c.line;
    EXPECT_STREQ(command_name(request->cmd), json::parse(c.line)["cmd"].get<std::string>().c_str());
  }
}

TEST(ControlProtocol, CaptureWaitDefaultsToFalseAndReadsTrue) {
  auto plain = parse_request(R"({"cmd":"capture"})");
  auto waiting = parse_request(R"({"cmd":"capture","wait":true})");
  auto not_waiting = parse_request(R"({"wait":false,"cmd":"capture"})");
  ASSERT_TRUE(plain && waiting && not_waiting);
  EXPECT_FALSE(plain->wait);
  EXPECT_TRUE(waiting->wait);
  EXPECT_FALSE(not_waiting->wait);
}

TEST(ControlProtocol, GetKeepsAWellFormedId) {
  auto request = parse_request(R"({"cmd":"get","id":"20240501-120000-0042"})");
  ASSERT_TRUE(request.has_value()) << request.error().message;
  EXPECT_EQ(request->id, "20240501-120000-0042");
}

TEST(ControlProtocol, GetRefusesIdsThatCouldLeaveTheScansDirectory) {
  for (const char* line : {R"({"cmd":"get","id":"../etc"})", R"({"cmd":"get","id":"a/b"})",
                           R"({"cmd":"get","id":".."})", R"({"cmd":"get","id":".hidden"})",
                           R"({"cmd":"get","id":""})", R"({"cmd":"get","id":"a b"})"})
    EXPECT_EQ(error_of(line), ErrorCode::BadRequest) << line;
  EXPECT_FALSE(is_valid_scan_id(std::string(kMaxScanIdBytes + 1, 'a')));
  EXPECT_TRUE(is_valid_scan_id(std::string(kMaxScanIdBytes, 'a')));
}

TEST(ControlProtocol, BadJsonIsReportedAsBadJson) {
  for (const char* line : {"", "{", "cmd=status", R"({"cmd":"status",})", "\xff\xfe", "[1,2]", "\"status\"", "42"})
    EXPECT_EQ(error_of(line), ErrorCode::BadJson) << "line: " << line;
}

TEST(ControlProtocol, WrongTypesAndMissingFieldsAreBadRequest) {
  for (const char* line : {R"({})", R"({"cmd":42})", R"({"cmd":null})", R"({"cmd":["status"]})",
                           R"({"cmd":"capture","wait":"yes"})", R"({"cmd":"capture","wait":1})",
                           R"({"cmd":"get"})", R"({"cmd":"get","id":7})"})
    EXPECT_EQ(error_of(line), ErrorCode::BadRequest) << line;
}

TEST(ControlProtocol, UnknownFieldIsBadRequestNamingTheField) {
  auto request = parse_request(R"({"cmd":"capture","wiat":true})");
  ASSERT_FALSE(request.has_value());
  EXPECT_EQ(request.error().code, ErrorCode::BadRequest);
  EXPECT_NE(request.error().message.find("wiat"), std::string::npos) << request.error().message;
  // A field that belongs to another command is unknown here too.
  EXPECT_EQ(error_of(R"({"cmd":"status","id":"x"})"), ErrorCode::BadRequest);
}

TEST(ControlProtocol, UnknownCommandIsReported) {
  auto request = parse_request(R"({"cmd":"reboot"})");
  ASSERT_FALSE(request.has_value());
  EXPECT_EQ(request.error().code, ErrorCode::UnknownCommand);
  EXPECT_NE(request.error().message.find("reboot"), std::string::npos) << request.error().message;
  EXPECT_EQ(error_of(R"({"cmd":"Status"})"), ErrorCode::UnknownCommand);  // names are case-sensitive
}

TEST(ControlProtocol, OversizedLineIsTooLongWhateverItContains) {
  const ParseLimits limits{64};
  std::string line = R"({"cmd":"status","pad":")" + std::string(100, 'x') + "\"}";
  auto request = parse_request(line, limits);
  ASSERT_FALSE(request.has_value());
  EXPECT_EQ(request.error().code, ErrorCode::TooLong);
  // Exactly at the limit is accepted (padding with spaces keeps it valid JSON).
  std::string at_limit = R"({"cmd":"status"})";
  at_limit.append(limits.max_line_bytes - at_limit.size(), ' ');
  EXPECT_TRUE(parse_request(at_limit, limits).has_value());
  EXPECT_EQ(parse_request(at_limit + " ", limits).error().code, ErrorCode::TooLong);
}

TEST(ControlProtocol, ANulByteAnywhereIsBadJsonNotTheEndOfTheLine) {
  using namespace std::string_literals;
  // The JSON parser alone would stop at the NUL and accept the first two.
  for (const std::string& line : {"{\"cmd\":\"status\"}\0"s, "{\"cmd\":\"status\"}\0{\"cmd\":\"capture\"}"s,
                                 "\0{\"cmd\":\"status\"}"s, "{\"cmd\":\"st\0atus\"}"s}) {
    auto request = parse_request(line);
    ASSERT_FALSE(request.has_value()) << "accepted " << ::testing::PrintToString(line);
    EXPECT_EQ(request.error().code, ErrorCode::BadJson) << request.error().message;
    EXPECT_NE(request.error().message.find("NUL"), std::string::npos) << request.error().message;
  }
}

TEST(ControlProtocol, TrailingCarriageReturnIsTolerated) {
  auto request = parse_request("{\"cmd\":\"list\"}\r");
  ASSERT_TRUE(request.has_value()) << request.error().message;
  EXPECT_EQ(request->cmd, Command::List);
}

TEST(ControlProtocol, ErrorMessagesQuotingHugeInputStayShort) {
  const std::string junk(3000, 'z');
  auto request = parse_request(junk, ParseLimits{4096});
  ASSERT_FALSE(request.has_value());
  EXPECT_LT(request.error().message.size(), 200u) << request.error().message;
}

TEST(ControlProtocol, ErrorResponseIsOneWellFormedLine) {
  const std::string line = error_response(ErrorCode::Busy, "a scan is running\nsecond line \xff");
  json doc = parse_line(line);
  EXPECT_EQ(doc["ok"], false);
  EXPECT_EQ(doc["error"], "busy");
  EXPECT_TRUE(doc["message"].is_string());
  EXPECT_EQ(line.rfind("{\"ok\":false", 0), 0u) << "\"ok\" is not the first key: " << line;
}

TEST(ControlProtocol, EveryErrorCodeHasADistinctLowerCaseName) {
  const ErrorCode all[] = {ErrorCode::BadJson,       ErrorCode::BadRequest, ErrorCode::UnknownCommand,
                           ErrorCode::TooLong,       ErrorCode::TooManyClients, ErrorCode::PermissionDenied,
                           ErrorCode::Timeout,       ErrorCode::Busy,       ErrorCode::NotFound,
                           ErrorCode::NotReady,      ErrorCode::ScanFailed, ErrorCode::Io,
                           ErrorCode::ShuttingDown,  ErrorCode::Internal};
  std::set<std::string> names;
  for (auto code : all) {
    const std::string name = error_code_name(code);
    EXPECT_EQ(name.find_first_not_of("abcdefghijklmnopqrstuvwxyz_"), std::string::npos) << name;
    names.insert(name);
  }
  EXPECT_EQ(names.size(), std::size(all));
}

TEST(ControlProtocol, CoreErrorsMapToScanCodes) {
  EXPECT_EQ(error_code_for(core::Errc::Busy), ErrorCode::Busy);
  EXPECT_EQ(error_code_for(core::Errc::Io), ErrorCode::Io);
  EXPECT_EQ(error_code_for(core::Errc::Cancelled), ErrorCode::ShuttingDown);
  EXPECT_EQ(error_code_for(core::Errc::Solver), ErrorCode::ScanFailed);
  EXPECT_EQ(error_code_for(core::Errc::LimitExceeded), ErrorCode::ScanFailed);
}

TEST(ControlProtocol, CaptureDoneCarriesScanPathAndTimingsInOrder) {
  ScanReply scan{"s1", "/scans/s1", "2024-05-01T12:00:00Z", {{"filter", 3.5}, {"segment", 1.0}, {"bridge", 2}}, 1000, 1900};
  const std::string line = capture_done_response(scan);
  json doc = parse_line(line);
  EXPECT_EQ(doc["ok"], true);
  EXPECT_EQ(doc["scan"], "s1");
  EXPECT_EQ(doc["path"], "/scans/s1");
  EXPECT_EQ(doc["time"], "2024-05-01T12:00:00Z");
  EXPECT_DOUBLE_EQ(doc["timings_ms"]["filter"].get<double>(), 3.5);
  EXPECT_EQ(doc["vertices"], 1000);
  EXPECT_EQ(doc["faces"], 1900);
  EXPECT_LT(line.find("\"filter\""), line.find("\"segment\"")) << "timings not in pipeline order: " << line;
  EXPECT_LT(line.find("\"segment\""), line.find("\"bridge\"")) << "timings not in pipeline order: " << line;
}

TEST(ControlProtocol, OptionalScanFieldsAreOmittedNotFaked) {
  json doc = parse_line(get_response(ScanReply{"s2", "/scans/s2"}));
  EXPECT_FALSE(doc.contains("time"));
  EXPECT_FALSE(doc.contains("timings_ms"));
  EXPECT_FALSE(doc.contains("vertices"));
  EXPECT_EQ(doc["scan"], "s2");
}

TEST(ControlProtocol, CaptureAcceptedNamesTheScanWhenKnown) {
  json known = parse_line(capture_accepted_response("s3"));
  json unknown = parse_line(capture_accepted_response(""));
  EXPECT_EQ(known["accepted"], true);
  EXPECT_EQ(known["scan"], "s3");
  EXPECT_FALSE(unknown.contains("scan"));
}

TEST(ControlProtocol, StatusReportsBackgroundAgeOnlyWhenSet) {
  StatusInfo status;
  status.state = "ready";
  status.version = "1.2.3";
  json none = parse_line(status_response(status));
  EXPECT_EQ(none["background"]["set"], false);
  EXPECT_FALSE(none["background"].contains("age_s"));
  EXPECT_TRUE(none["last_scan"].is_null());
  status.background_set = true;
  status.background_age_s = 125.5;
  status.last_scan = "s4";
  status.busy = true;
  status.state = "reconstructing";
  json set = parse_line(status_response(status));
  EXPECT_EQ(set["background"]["set"], true);
  EXPECT_DOUBLE_EQ(set["background"]["age_s"].get<double>(), 125.5);
  EXPECT_EQ(set["last_scan"], "s4");
  EXPECT_EQ(set["busy"], true);
  EXPECT_EQ(set["state"], "reconstructing");
  EXPECT_EQ(set["version"], "1.2.3");
}

TEST(ControlProtocol, ListGivesIdAndPathPerScan) {
  json doc = parse_line(list_response({ScanReply{"a", "/s/a", "t1"}, ScanReply{"b", "/s/b"}}));
  ASSERT_TRUE(doc["scans"].is_array());
  ASSERT_EQ(doc["scans"].size(), 2u);
  EXPECT_EQ(doc["scans"][0]["id"], "a");
  EXPECT_EQ(doc["scans"][0]["path"], "/s/a");
  EXPECT_EQ(doc["scans"][0]["time"], "t1");
  EXPECT_FALSE(doc["scans"][0].contains("scan"));
  EXPECT_EQ(doc["scans"][1]["id"], "b");
  EXPECT_EQ(parse_line(list_response({}))["scans"].size(), 0u);
}

TEST(ControlProtocol, CalibrateReportsTheBackground) {
  json doc = parse_line(calibrate_response(CalibrationInfo{30, 1.0, "/state/background.png", 0.93}));
  EXPECT_EQ(doc["background"]["frames"], 30);
  EXPECT_EQ(doc["background"]["path"], "/state/background.png");
  EXPECT_DOUBLE_EQ(doc["background"]["valid_fraction"].get<double>(), 0.93);
}

TEST(ControlProtocol, OkResponseForcesOkTrueFirst) {
  const std::string line = ok_response(json{{"ok", false}, {"extra", 1}});
  json doc = parse_line(line);
  EXPECT_EQ(doc["ok"], true);
  EXPECT_EQ(doc["extra"], 1);
  EXPECT_EQ(line.rfind("{\"ok\":true", 0), 0u) << line;
}

}  // namespace
}  // namespace boothscan::daemon
