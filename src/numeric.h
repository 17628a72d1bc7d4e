// Number range checks shared by the writers: a value that does not fit the number type
// an output stores is bad input (exit 2), never a silent Infinity in the file.
#pragma once

#include <limits>

namespace bvhfit {

// True when `v` is finite and a float32 holds it without overflow (it may round). NaN
// fails. Checked before the conversion: converting an out-of-range double to float is
// undefined behaviour in C++, not an infinity.
inline bool FitsFloat32(double v) {
  constexpr double kMax = static_cast<double>(std::numeric_limits<float>::max());
  return v >= -kMax && v <= kMax;
}

}  // namespace bvhfit
