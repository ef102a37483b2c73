#pragma once
// The period of a periodic reference, for the metrics window that follows it ("metrics":
// {"periods": N}) and the warning for a window shorter than one period.
#include "signal/reference.hpp"

namespace pealab {

/// The period of a periodic reference (s): 1/f of a sine or triangle, the slowest tone's of a
/// multisine (a bound: their common period may be longer); 0 for step, chirp and samples.
double reference_period(const ReferenceConfig& r) noexcept;

}  // namespace pealab
