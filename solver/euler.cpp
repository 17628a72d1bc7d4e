// Writing solved rotations as readable pairs of Torque Euler triples.
#include <array>
#include <cmath>

#include "solver/solve.h"

namespace bvhfit {
namespace {

// toEuler loses precision as |x| approaches 90 degrees (y and z become one angle).
constexpr double kSafeAbsXDeg = 80.0;

bool Safe(const EulerDeg& e) { return std::abs(e.x) < kSafeAbsXDeg; }

double ErrorDeg(const EulerDeg& a, const EulerDeg& b, const Mat3& rotation) {
  const Mat3 m = TorqueEulerMatrix(a) * TorqueEulerMatrix(b);
  return RadToDeg(AngleBetween(Quat(m), Quat(rotation)));
}

double Margin(const EulerDeg& a, const EulerDeg& b) {
  return kSafeAbsXDeg - std::max(std::abs(a.x), std::abs(b.x));
}

void Snap(const Mat3& rotation, double budget_deg, EulerDeg* a, EulerDeg* b) {
  std::array<double*, 6> values = {&a->x, &a->y, &a->z, &b->x, &b->y, &b->z};
  for (double* v : values) {
    const double whole = std::round(*v);
    if (std::abs(*v - whole) >= 0.01 || *v == whole) continue;
    const double old = *v;
    *v = whole;
    if (ErrorDeg(*a, *b, rotation) >= budget_deg) *v = old;
  }
  for (double* v : values) {
    if (*v == 0.0) *v = 0.0;  // no "-0.0" in the file
  }
}

}  // namespace

void ReadableEulerPair(const Mat3& rotation, const Mat3* first_hint, double snap_budget_deg, EulerDeg* first,
                       EulerDeg* second) {
  EulerDeg a, b;
  bool done = false;
  if (first_hint != nullptr) {
    a = TorqueToEuler(*first_hint);
    b = TorqueToEuler(TorqueEulerMatrix(a).transpose() * rotation);
    done = Safe(a) && Safe(b) && ErrorDeg(a, b, rotation) < 1e-6;
  }
  if (!done) {
    a = EulerDeg{};
    b = TorqueToEuler(rotation);
    done = Safe(b) && ErrorDeg(a, b, rotation) < 1e-6;
  }
  if (!done) {
    // Gimbal-singular: |x| near 90. A turn about X in the first slot moves the second
    // slot's x away from 90 (turns about Y or Z alone would not: they leave row 1 alone).
    const EulerDeg candidates[] = {{45, 0, 0}, {-45, 0, 0}, {0, 0, 90}, {0, 0, -90}, {30, 0, 90}, {-30, 0, 90}};
    double best_margin = -1e9;
    for (const EulerDeg& c : candidates) {
      const EulerDeg rest = TorqueToEuler(TorqueEulerMatrix(c).transpose() * rotation);
      if (ErrorDeg(c, rest, rotation) > 1e-6) continue;
      if (Margin(c, rest) > best_margin) best_margin = Margin(c, rest), a = c, b = rest;
    }
  }
  Snap(rotation, snap_budget_deg, &a, &b);
  *first = a;
  *second = b;
}

}  // namespace bvhfit
