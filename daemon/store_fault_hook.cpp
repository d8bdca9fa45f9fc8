// daemon/store_fault_hook.cpp — see the header for the grammar.
#include "daemon/store_fault_hook.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <vector>

namespace boothscan::daemon {
namespace {

using core::Errc;

constexpr StoreStep kSteps[] = {StoreStep::CheckSpace, StoreStep::CreateDir,  StoreStep::WriteFile,
                                StoreStep::SyncDir,    StoreStep::Rename,     StoreStep::SyncParent,
                                StoreStep::LinkLatest, StoreStep::Retention,  StoreStep::WriteFailedRecord};

constexpr int kKill = -1;  // action: SIGKILL ourselves

struct Rule {
  StoreStep step{};
  std::string what;  // "" = any target
  int action = 0;    // an errno, or kKill
  long nth = 0;      // 0 = every time
  long seen = 0;     // matching steps so far
};

std::optional<StoreStep> step_named(std::string_view name) {
  for (StoreStep s : kSteps)
    if (name == store_step_name(s)) return s;
  return std::nullopt;
}

std::optional<int> action_named(std::string_view name) {
  if (name == "kill") return kKill;
  if (name == "ENOSPC") return ENOSPC;
  if (name == "EIO") return EIO;
  if (name == "EROFS") return EROFS;
  if (name == "EDQUOT") return EDQUOT;
  return std::nullopt;
}

class RuleInjector final : public FaultInjector {
 public:
  explicit RuleInjector(std::vector<Rule> rules) : rules_(std::move(rules)) {}

  int before(StoreStep step, std::string_view what) override {
    std::lock_guard lock(mutex_);
    for (Rule& r : rules_) {
      if (r.step != step || (!r.what.empty() && r.what != what)) continue;
      ++r.seen;
      if (r.nth != 0 && r.seen != r.nth) continue;
      if (r.action == kKill) ::kill(::getpid(), SIGKILL);
      return r.action;
    }
    return 0;
  }

 private:
  std::mutex mutex_;  // the worker and the loop may both write (failed records)
  std::vector<Rule> rules_;
};

}  // namespace

core::Result<std::unique_ptr<FaultInjector>> parse_store_faults(std::string_view spec) {
  std::vector<Rule> rules;
  while (!spec.empty()) {
    const std::size_t comma = spec.find(',');
    const std::string_view text = spec.substr(0, comma);
    spec = comma == std::string_view::npos ? std::string_view{} : spec.substr(comma + 1);
    auto bad = [&](const char* why) {
      return core::fail(Errc::InvalidInput, "store fault rule \"" + std::string(text) + "\": " + why);
    };
    const std::size_t colon = text.find(':');
    if (colon == std::string_view::npos) return bad("expected STEP[/WHAT]:ACTION[@N]");
    std::string_view target = text.substr(0, colon);
    std::string_view action = text.substr(colon + 1);
    Rule r;
    if (const std::size_t slash = target.find('/'); slash != std::string_view::npos) {
      r.what = std::string(target.substr(slash + 1));
      target = target.substr(0, slash);
      if (r.what.empty()) return bad("empty WHAT after '/'");
    }
    const auto step = step_named(target);
    if (!step) return bad("unknown step (expected check_space, create_dir, write_file, sync_dir, rename, "
                          "sync_parent, link_latest, retention or write_failed_record)");
    r.step = *step;
    if (const std::size_t at = action.find('@'); at != std::string_view::npos) {
      const std::string_view n = action.substr(at + 1);
      const auto [end, ec] = std::from_chars(n.data(), n.data() + n.size(), r.nth);
      if (ec != std::errc{} || end != n.data() + n.size() || r.nth < 1) return bad("N after '@' must be 1 or more");
      action = action.substr(0, at);
    }
    const auto act = action_named(action);
    if (!act) return bad("unknown action (expected ENOSPC, EIO, EROFS, EDQUOT or kill)");
    r.action = *act;
    rules.push_back(std::move(r));
  }
  if (rules.empty()) return std::unique_ptr<FaultInjector>();
  return std::unique_ptr<FaultInjector>(std::make_unique<RuleInjector>(std::move(rules)));
}

core::Result<std::unique_ptr<FaultInjector>> store_faults_from_env() {
  const char* env = std::getenv(kStoreFaultEnv);
  if (!env || !*env) return std::unique_ptr<FaultInjector>();
  auto r = parse_store_faults(env);
  if (!r) return core::fail(r.error().code, std::string(kStoreFaultEnv) + ": " + r.error().message);
  return r;
}

}  // namespace boothscan::daemon
