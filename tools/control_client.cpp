#include "tools/control_client.h"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "tools/commands.h"

namespace boothscan::tools {

namespace {

// A list of thousands of scans is a few hundred KiB; anything near this is
// not a response from boothscand.
constexpr std::size_t kMaxResponseBytes = 16u << 20;

std::int64_t now_ms() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

std::unexpected<ClientError> client_fail(int exit_code, std::string message) {
  return std::unexpected<ClientError>(ClientError{exit_code, std::move(message)});
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

// Waits for `events` on fd until the deadline (-1: none). False on timeout.
bool wait_for(int fd, short events, std::int64_t deadline_ms) {
  for (;;) {
    int timeout = -1;
    if (deadline_ms >= 0) {
      const std::int64_t left = deadline_ms - now_ms();
      if (left <= 0) return false;
      timeout = static_cast<int>(std::min<std::int64_t>(left, 1 << 30));
    }
    pollfd p{fd, events, 0};
    const int rc = ::poll(&p, 1, timeout);
    if (rc > 0) return true;
    if (rc == 0) return false;
    if (errno != EINTR) return true;  // let the following read/write report the error
  }
}

}  // namespace

const char* const kCommonOptionsHelp =
    "  --socket PATH    the daemon's control socket (default $BOOTHSCAN_SOCKET, else /run/boothscan/control.sock)\n"
    "  --timeout S      give up after S seconds without an answer\n"
    "  --json           print the daemon's JSON response as is\n"
    "  -h, --help       this text\n";

int exit_code_for_error(std::string_view code) {
  if (code == "busy") return kExitBusy;
  if (code == "scan_failed") return kExitScanFailed;
  if (code == "too_many_clients" || code == "permission_denied") return kExitUnreachable;
  return kExitFailure;
}

std::expected<nlohmann::json, ClientError> call(const nlohmann::json& request, const CallOptions& options) {
  const std::int64_t deadline = options.timeout_ms > 0 ? now_ms() + options.timeout_ms : -1;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (options.socket.empty() || options.socket.size() >= sizeof(addr.sun_path))
    return client_fail(kExitUsage, "socket path '" + options.socket + "' is empty or too long");
  std::memcpy(addr.sun_path, options.socket.c_str(), options.socket.size() + 1);

  Fd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (fd.get() < 0) return client_fail(kExitFailure, std::string("socket(): ") + std::strerror(errno));
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    const int err = errno;
    std::string hint;
    if (err == ENOENT || err == ECONNREFUSED) hint = " (is boothscand running?)";
    if (err == EACCES) hint = " (be root or a member of the socket's group, usually 'boothscan')";
    return client_fail(kExitUnreachable, "cannot connect to " + options.socket + ": " + std::strerror(err) + hint);
  }

  const std::string line = request.dump() + "\n";
  std::size_t sent = 0;
  while (sent < line.size()) {
    if (!wait_for(fd.get(), POLLOUT, deadline))
      return client_fail(kExitFailure, "no answer from " + options.socket + " within the timeout");
    const ssize_t n = ::send(fd.get(), line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      return client_fail(kExitUnreachable, "lost the connection to " + options.socket + ": " + std::strerror(errno));
    sent += static_cast<std::size_t>(n);
  }

  std::string response;
  char buffer[4096];
  for (;;) {
    const auto nl = response.find('\n');
    if (nl != std::string::npos) {
      response.resize(nl);
      break;
    }
    if (response.size() > kMaxResponseBytes)
      return client_fail(kExitFailure, "response from " + options.socket + " longer than 16 MiB");
    if (!wait_for(fd.get(), POLLIN, deadline))
      return client_fail(kExitFailure, "no answer from " + options.socket + " within " +
                                           std::to_string(options.timeout_ms / 1000) + " s (--timeout)");
    const ssize_t n = ::recv(fd.get(), buffer, sizeof(buffer), 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0)
      return client_fail(kExitUnreachable, "lost the connection to " + options.socket + ": " + std::strerror(errno));
    if (n == 0) {
      if (response.empty())
        return client_fail(kExitUnreachable, "the daemon closed the connection without answering");
      break;  // a last line without '\n'
    }
    response.append(buffer, static_cast<std::size_t>(n));
  }
  nlohmann::json doc = nlohmann::json::parse(response, nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("ok") || !doc["ok"].is_boolean())
    return client_fail(kExitFailure, "not a boothscand response: '" + response.substr(0, 80) + "'");
  return doc;
}

std::expected<nlohmann::json, ClientError> call_ok(const nlohmann::json& request, const CallOptions& options) {
  auto response = call(request, options);
  if (!response) return response;
  if ((*response)["ok"].get<bool>()) return response;
  const std::string code = response->value("error", std::string("unknown"));
  const std::string message = response->value("message", std::string());
  return client_fail(exit_code_for_error(code), "daemon: " + code + (message.empty() ? "" : ": " + message));
}

std::expected<void, std::string> parse_common_options(std::span<char*> args, int default_timeout_ms,
                                                      CommonOptions& options, std::vector<std::string>& rest) {
  const char* env = std::getenv(kSocketEnv);
  options.call.socket = env && *env ? env : kDefaultSocket;
  options.call.timeout_ms = default_timeout_ms;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string_view arg = args[i];
    auto value = [&](std::string_view name) -> std::expected<std::string, std::string> {
      if (arg.size() > name.size() && arg.substr(0, name.size()) == name && arg[name.size()] == '=')
        return std::string(arg.substr(name.size() + 1));
      if (i + 1 >= args.size()) return std::unexpected(std::string(name) + " needs a value");
      return std::string(args[++i]);
    };
    auto is = [&](std::string_view name) {
      return arg == name || (arg.size() > name.size() && arg.substr(0, name.size()) == name && arg[name.size()] == '=');
    };
    if (arg == "-h" || arg == "--help") {
      options.help = true;
    } else if (arg == "--json") {
      options.json = true;
    } else if (is("--socket")) {
      auto v = value("--socket");
      if (!v) return std::unexpected(v.error());
      options.call.socket = *v;
    } else if (is("--timeout")) {
      auto v = value("--timeout");
      if (!v) return std::unexpected(v.error());
      char* end = nullptr;
      const double seconds = std::strtod(v->c_str(), &end);
      if (v->empty() || *end != '\0' || !(seconds > 0) || seconds > 1e6)
        return std::unexpected("--timeout: '" + *v + "' is not a number of seconds in (0, 1e6]");
      options.call.timeout_ms = static_cast<int>(seconds * 1000);
    } else {
      rest.emplace_back(arg);
    }
  }
  return {};
}

int report_error(const char* command, const ClientError& error) {
  std::fprintf(stderr, "boothscan %s: %s\n", command, error.message.c_str());
  return error.exit_code;
}

int usage_error(const char* command, const std::string& message) {
  std::fprintf(stderr, "boothscan %s: %s (try boothscan %s --help)\n", command, message.c_str(), command);
  return kExitUsage;
}

}  // namespace boothscan::tools
