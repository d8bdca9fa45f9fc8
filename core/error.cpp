#include "core/error.h"

namespace boothscan::core {

const char* errc_name(Errc code) noexcept {
  switch (code) {
    case Errc::InvalidInput: return "invalid_input";
    case Errc::LimitExceeded: return "limit_exceeded";
    case Errc::Io: return "io";
    case Errc::Device: return "device";
    case Errc::Solver: return "solver";
    case Errc::Busy: return "busy";
    case Errc::Cancelled: return "cancelled";
    case Errc::Internal: return "internal";
  }
  return "internal";
}

}  // namespace boothscan::core
