// tools/control_client.h — the CLI's side of boothscand's control socket: one
// request line out, one response line back (protocol: README "Control
// protocol"; the daemon's side is daemon/control_protocol.h, which the CLI
// does not include: tools/ depends on core/ and config/ only).
#pragma once

#include <expected>
#include <span>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace boothscan::tools {

inline constexpr const char* kDefaultSocket = "/run/boothscan/control.sock";
inline constexpr const char* kSocketEnv = "BOOTHSCAN_SOCKET";

// A failed call: the exit code the command should return (tools/commands.h)
// and a message for stderr.
struct ClientError {
  int exit_code = 1;
  std::string message;
};

struct CallOptions {
  std::string socket = kDefaultSocket;
  int timeout_ms = 10000;  // for the whole exchange; <= 0 waits without limit
};

// Sends `request` (a JSON object) as one line and reads one response line.
// Returns the response object whether "ok" is true or false; errors only for
// transport failures: exit 4 (socket missing, refused, permission denied on
// the socket file, connection lost before an answer), exit 1 (timeout, a
// response that is not a JSON object or is longer than 16 MiB).
std::expected<nlohmann::json, ClientError> call(const nlohmann::json& request, const CallOptions& options);

// call() and then: an {"ok":false} response becomes a ClientError with
// exit_code_for_error(error) and "daemon: <error>: <message>".
std::expected<nlohmann::json, ClientError> call_ok(const nlohmann::json& request, const CallOptions& options);

// The CLI exit code for a protocol error code: busy -> 3, scan_failed -> 5,
// too_many_clients and permission_denied -> 4, anything else -> 1.
int exit_code_for_error(std::string_view code);

// Options every daemon command shares, taken out of its argument list:
//   --socket PATH | --socket=PATH   (default $BOOTHSCAN_SOCKET, else kDefaultSocket)
//   --timeout SECONDS               (default: the command's)
//   --json                          print the daemon's response as is
//   -h | --help
struct CommonOptions {
  CallOptions call;
  bool json = false;
  bool help = false;
};

// Parses args[1..] (args[0] is the command name). Arguments this does not know
// are collected in `rest` in order. Returns a usage message on error (a
// missing value, a bad number).
std::expected<void, std::string> parse_common_options(std::span<char*> args, int default_timeout_ms,
                                                      CommonOptions& options, std::vector<std::string>& rest);

// Prints "boothscan <command>: <message>" on stderr and returns exit_code.
int report_error(const char* command, const ClientError& error);
int usage_error(const char* command, const std::string& message);

// The help text lines every daemon command shares.
extern const char* const kCommonOptionsHelp;

}  // namespace boothscan::tools
