// The one skeleton model for every source and target (BVH, glTF, ASF, generated rigs).
#pragma once

#include <string>
#include <vector>

#include "src/conventions.h"

namespace bvhfit {

// A skeleton in its rest pose, depth-first (parent < index, kNoParent for roots).
// Lengths in the units of the file it came from.
struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;
  // parent_from_joint at rest. For BVH the rotation is identity and the translation the OFFSET.
  std::vector<Transform> rest_local;
  // Leaf end points (BVH End Sites, glTF leaf tips when known) in the joint's own frame.
  // Usually empty or one entry per joint; they give leaf bones a direction.
  std::vector<std::vector<Vec3>> end_sites;

  int size() const { return static_cast<int>(names.size()); }
  // Index of the joint with this exact name, or -1.
  int Find(const std::string& name) const;
  // Children of `joint` in index order.
  std::vector<int> Children(int joint) const;
  // Appends a joint; returns its index. `parent` must be < the new index.
  int Add(std::string name, int parent, const Transform& rest);
};

// world_from_joint for every joint given parent_from_joint for every joint (one loop).
void LocalToWorld(const Skeleton& skeleton, const std::vector<Transform>& parent_from_joint,
                  std::vector<Transform>* world_from_joint);
// The same from skeleton.size() transforms at `parent_from_joint` (a frame held elsewhere).
void LocalToWorld(const Skeleton& skeleton, const Transform* parent_from_joint,
                  std::vector<Transform>* world_from_joint);

// The rest pose in world space.
std::vector<Transform> RestWorld(const Skeleton& skeleton);

// Rest world positions of the joints (translation part of RestWorld).
std::vector<Vec3> RestWorldPositions(const Skeleton& skeleton);

}  // namespace bvhfit
