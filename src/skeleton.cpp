#include "src/skeleton.h"

#include <cassert>

namespace bvhfit {

int Skeleton::Find(const std::string& name) const {
  for (int i = 0; i < size(); ++i) {
    if (names[i] == name) return i;
  }
  return -1;
}

std::vector<int> Skeleton::Children(int joint) const {
  std::vector<int> out;
  for (int i = joint + 1; i < size(); ++i) {
    if (parents[i] == joint) out.push_back(i);
  }
  return out;
}

int Skeleton::Add(std::string name, int parent, const Transform& rest) {
  const int index = size();
  assert(parent < index);
  names.push_back(std::move(name));
  parents.push_back(parent);
  rest_local.push_back(rest);
  end_sites.emplace_back();
  return index;
}

void LocalToWorld(const Skeleton& skeleton, const std::vector<Transform>& parent_from_joint,
                  std::vector<Transform>* world_from_joint) {
  assert(static_cast<int>(parent_from_joint.size()) == skeleton.size());
  LocalToWorld(skeleton, parent_from_joint.data(), world_from_joint);
}

void LocalToWorld(const Skeleton& skeleton, const Transform* parent_from_joint,
                  std::vector<Transform>* world_from_joint) {
  const int n = skeleton.size();
  world_from_joint->resize(n);
  for (int i = 0; i < n; ++i) {
    const int p = skeleton.parents[i];
    (*world_from_joint)[i] = p == kNoParent ? parent_from_joint[i] : (*world_from_joint)[p] * parent_from_joint[i];
  }
}

std::vector<Transform> RestWorld(const Skeleton& skeleton) {
  std::vector<Transform> world;
  LocalToWorld(skeleton, skeleton.rest_local, &world);
  return world;
}

std::vector<Vec3> RestWorldPositions(const Skeleton& skeleton) {
  std::vector<Vec3> out;
  for (const Transform& t : RestWorld(skeleton)) out.push_back(t.translation);
  return out;
}

}  // namespace bvhfit
