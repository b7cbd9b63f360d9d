// The one status convention of every bimloc result that can fail or be ambiguous:
//   ok         one consistent answer;
//   ambiguous  several answers the data cannot tell apart (the result lists them);
//   failed     no answer, and the result's `reason` says why in the concept's own terms.
// Results carry `Status status` and `std::string reason` (empty when ok).
#pragma once

#include <string_view>

namespace bimloc::core {

enum class Status { ok, ambiguous, failed };

constexpr std::string_view to_string(Status s) {
  switch (s) {
    case Status::ok: return "ok";
    case Status::ambiguous: return "ambiguous";
    case Status::failed: return "failed";
  }
  return "failed";
}

}  // namespace bimloc::core
