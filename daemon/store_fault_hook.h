// daemon/store_fault_hook.h — the scan store's FaultInjector driven from the
// environment, so system tests can make the real boothscand fail (or die) at
// one chosen write step. Unset in production: then no injector exists and
// the store runs its system calls untouched.
//
// BOOTHSCAN_TEST_STORE_FAULT = RULE[,RULE...]
//   RULE   = STEP[/WHAT]:ACTION[@N]
//   STEP   = a store_step_name(): check_space, create_dir, write_file, sync_dir,
//            rename, sync_parent, link_latest, retention, write_failed_record
//   WHAT   = only when the step's target is exactly this (e.g. write_file/scan.json)
//   ACTION = ENOSPC | EIO | EROFS | EDQUOT  (the step fails with that errno)
//          | kill                            (the process SIGKILLs itself there:
//                                             a power cut at that moment)
//   N      = act on the N-th matching step of this process only (1-based);
//            without @N on every one.
// Example: "rename:kill@2" dies just before the second scan's rename.
//
// Who can set the daemon's environment can already run anything as it, so
// the hook widens nothing; a malformed value is a start-up error (never
// silently ignored).
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "core/error.h"
#include "daemon/scan_store.h"

namespace boothscan::daemon {

inline constexpr const char* kStoreFaultEnv = "BOOTHSCAN_TEST_STORE_FAULT";

// Parses a rule list. Errors: InvalidInput naming the rule and what is wrong.
core::Result<std::unique_ptr<FaultInjector>> parse_store_faults(std::string_view spec);

// The injector for $BOOTHSCAN_TEST_STORE_FAULT: null when unset or empty.
// Errors: those of parse_store_faults, prefixed with the variable's name.
core::Result<std::unique_ptr<FaultInjector>> store_faults_from_env();

}  // namespace boothscan::daemon
