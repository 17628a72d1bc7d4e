// Re-expressing a BVH motion in other axes: a Z-up source (Blender, MakeHuman MHX exports)
// becomes the Y-up source every later stage assumes (src/conventions.h YUpFromZUp), once,
// right after reading, so mapping, solve, apply, check, render and every output agree.
#pragma once

#include <string>

#include "src/bvh.h"
#include "src/status.h"

namespace bvhfit {

// Rotates the whole motion by U = `new_from_old`: every joint's world position p becomes
// U p and its world rotation R becomes U R U^T (the rest pose stays the zero pose).
// U must be a proper signed permutation (one +-1 per row and column, det +1). Then
// U Ra(t) U^T = Rb(s t) for the axis b and sign s with U e_a = s e_b, so each channel is
// relabelled (a -> b) and its values multiplied by s in place: exact, no Euler
// re-decomposition, same column layout. OFFSETs and End Sites are rotated; scale channels
// are relabelled only. Errors (nothing changed) when U is not such a matrix.
Status ChangeBvhAxes(const Mat3& new_from_old, RawBvh* bvh);

// `--source-up y|z|auto`: y keeps the motion; z applies YUpFromZUp(); auto applies it when
// GuessBvhUpAxis (the head-above-feet test `info` prints) says +Z, else keeps the motion
// (a figure that frame 0 shows lying along X or -Y is a pose, not an axis convention).
// `note` (optional) says what was chosen and why.
Status ApplySourceUp(const std::string& source_up, RawBvh* bvh, std::string* note = nullptr);

}  // namespace bvhfit
