// core/error.h — the one error type that crosses module boundaries.
//
// Every fallible function across a module boundary returns Result<T>
// (std::expected<T, Error>). Error::message names what and where, e.g.
// "depth/000012.png: 8-bit PNG where 16-bit depth is expected". Messages are
// built only on failure; hot paths return small status values instead.
#pragma once

#include <expected>
#include <string>
#include <utility>

namespace boothscan::core {

enum class Errc {
  InvalidInput,   // malformed or inconsistent input (file, image, parameter)
  LimitExceeded,  // input larger than a configured limit (message names the config key)
  Io,             // a file or directory could not be read or written
  Device,         // a device failed (hal/)
  Solver,         // a numerical solver failed
  Busy,           // the resource is in use
  Cancelled,      // the caller asked to stop
  Internal,       // a broken invariant: a bug
};

// Short lower-case name of a code, stable for logs and the control protocol.
const char* errc_name(Errc code) noexcept;

struct Error {
  Errc code = Errc::Internal;
  std::string message;
};

template <class T>
using Result = std::expected<T, Error>;

// Convenience: `return fail(Errc::Io, path + ": cannot open");`
inline std::unexpected<Error> fail(Errc code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}

}  // namespace boothscan::core
