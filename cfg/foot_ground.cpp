#include "cfg/foot_ground.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace bvhfit {
namespace {

bool InSubtree(const Skeleton& s, int node, int root) {
  for (int a = node; a != kNoParent; a = s.parents[a]) {
    if (a == root) return true;
  }
  return false;
}

// Whether the foot's vertices reach below the allowed height for world poses `world` (the
// threshold query of src/skinned_mesh.h: it stops at the first vertex below, and groups that
// cannot reach below are never skinned). The grounding needs only this answer.
bool FootBelow(const FootGround& g, const GroundedFoot& foot, const std::vector<Transform>& world) {
  return SkinnedBelow(*g.mesh, foot.search, world, g.up, g.lowest_allowed);
}

// The foot's world rotation made flat: its rest world rotation turned about `up` by the
// heading part (twist about up) of its change from rest.
Quat Flat(const Quat& now, const Quat& rest, const Vec3& up) {
  const Quat change = (now * rest.conjugate()).normalized();
  const Vec3 along = up * change.vec().dot(up);
  Quat twist(change.w(), along.x(), along.y(), along.z());
  if (twist.norm() < 1e-12) return rest;  // a half turn about a horizontal axis: no heading
  return (twist.normalized() * rest).normalized();
}

}  // namespace

double KeptFloorHeight(double placed, double rest_floor, double leg) {
  if (!std::isfinite(placed)) return rest_floor;
  if (!std::isfinite(rest_floor)) return placed;
  // Half a leg: a rest pose that stands does so within a few hundredths of a leg of the
  // ground the output is placed on; one that floats is a whole leg off.
  if (std::abs(placed - rest_floor) <= 0.5 * std::abs(leg)) return rest_floor;
  return std::min(placed, rest_floor);
}

std::vector<int> BodyMoveNodes(const Skeleton& s, int translation_node) {
  std::vector<int> out;
  if (translation_node < 0 || translation_node >= s.size()) return out;
  for (int j = 0; j < s.size(); ++j) {
    const int p = s.parents[j];
    const bool top_level_moving = p == kNoParent && j == translation_node;
    const bool below_still_top = p != kNoParent && s.parents[p] == kNoParent && p != translation_node;
    if (top_level_moving || below_still_top) out.push_back(j);
  }
  return out;
}

namespace {

// Mesh vertices whose heaviest joint is `nodes` or below one of them.
std::vector<int> VerticesUnder(const SkinnedMesh& mesh, const Skeleton& s, const std::vector<int>& nodes) {
  std::vector<bool> in(s.size(), false);
  for (int n : nodes) {
    if (n >= 0 && n < s.size()) in[n] = true;
  }
  for (int j = 0; j < s.size(); ++j) {
    if (s.parents[j] != kNoParent && in[s.parents[j]]) in[j] = true;  // parents come first
  }
  std::vector<int> out;
  for (size_t v = 0; v < mesh.weights.size(); ++v) {
    const int j = HeaviestJoint(mesh, static_cast<int>(v));
    if (j >= 0 && j < s.size() && in[j]) out.push_back(static_cast<int>(v));
  }
  return out;
}

// FootGround::posed for `g` (every other member filled); empty when the mesh was skinned
// for another joint count (the searches then fall back to the reference, which reads every
// joint's row).
std::vector<int> PosedNodes(const FootGround& g, const Skeleton& s) {
  if (g.mesh->joint_from_bind.size() != static_cast<size_t>(s.size())) return {};
  std::vector<bool> read(s.size(), false);
  auto mark = [&](int j) {
    if (j >= 0 && j < s.size()) read[j] = true;
  };
  for (const GroundedFoot& foot : g.feet) {
    for (int j : foot.search.joints) mark(j);
    mark(s.parents[foot.node]);
    for (int j : foot.subtree) mark(j);
  }
  if (!g.lifted.empty()) {
    for (int j : g.legs.joints) mark(j);
  }
  for (int j = s.size() - 1; j >= 0; --j) {  // children after parents: one pass from the end
    if (read[j] && s.parents[j] != kNoParent) read[s.parents[j]] = true;
  }
  std::vector<int> out;
  for (int j = 0; j < s.size(); ++j) {
    if (read[j]) out.push_back(j);
  }
  return out;
}

// world_from_joint of the nodes in `posed` (index order), as LocalToWorld computes them; the
// other entries are left as they were and never read.
void PoseNodes(const Skeleton& s, const std::vector<Transform>& local, const std::vector<int>& posed,
               std::vector<Transform>* world) {
  world->resize(s.size());
  for (int j : posed) {
    const int p = s.parents[j];
    (*world)[j] = p == kNoParent ? local[j] : (*world)[p] * local[j];
  }
}

}  // namespace

std::shared_ptr<const FootGround> PrepareFootGround(const Skeleton& skeleton, std::shared_ptr<const SkinnedMesh> mesh,
                                                    const Vec3& up, double floor, double allowance,
                                                    const std::vector<int>& foot_nodes,
                                                    const std::vector<int>& leg_nodes, int translation_node) {
  if (!mesh || !std::isfinite(floor)) return nullptr;
  auto g = std::make_shared<FootGround>();
  g->mesh = mesh;
  g->up = up.normalized();
  g->floor = floor;
  g->lowest_allowed = floor - std::max(0.0, allowance);
  g->rest_world = RestWorld(skeleton);
  for (int node : foot_nodes) {
    if (node < 0 || node >= skeleton.size()) continue;
    GroundedFoot foot;
    foot.node = node;
    for (int j = 0; j < skeleton.size(); ++j) {
      if (InSubtree(skeleton, j, node)) foot.subtree.push_back(j);  // index order: parents first
    }
    foot.vertices = VerticesUnder(*mesh, skeleton, {node});
    if (foot.vertices.empty()) continue;
    foot.search = PrepareLowestVertexSearch(*mesh, &foot.vertices);
    g->feet.push_back(std::move(foot));
  }
  g->leg_vertices = VerticesUnder(*mesh, skeleton, leg_nodes);
  if (!g->leg_vertices.empty()) g->lifted = BodyMoveNodes(skeleton, translation_node);
  if (!g->lifted.empty()) {
    g->parents = skeleton.parents;
    g->legs = PrepareLowestVertexSearch(*mesh, &g->leg_vertices);
  }
  if (g->feet.empty() && g->lifted.empty()) return nullptr;
  g->posed = PosedNodes(*g, skeleton);
  return g;
}

void GroundFeet(const FootGround& g, const Skeleton& skeleton, std::vector<Transform>* local, double* lift_out) {
  if (lift_out) *lift_out = 0.0;
  thread_local std::vector<Transform> world;
  if (g.posed.empty()) {
    LocalToWorld(skeleton, *local, &world);
  } else {
    PoseNodes(skeleton, *local, g.posed, &world);
  }
  for (const GroundedFoot& foot : g.feet) {
    if (!FootBelow(g, foot, world)) continue;
    const int parent = skeleton.parents[foot.node];
    const Quat parent_world = parent == kNoParent ? Quat::Identity() : world[parent].rotation;
    const Quat now = world[foot.node].rotation;
    const Quat flat = Flat(now, g.rest_world[foot.node].rotation, g.up);
    // Pose with the foot turned a fraction t of the way to flat; its subtree follows.
    auto pose = [&](double t, std::vector<Transform>* w) {
      (*w)[foot.node].rotation = now.slerp(t, flat).normalized();
      for (size_t i = 1; i < foot.subtree.size(); ++i) {
        const int j = foot.subtree[i];
        (*w)[j] = (*w)[skeleton.parents[j]] * (*local)[j];
      }
    };
    // The smallest t that lifts the foot's vertices to the allowed height (bisection; the
    // lowest point rises as the foot turns flat), else flat.
    thread_local std::vector<Transform> trial;  // no allocation per frame
    trial = world;
    double lo = 0.0, hi = 1.0;
    pose(hi, &trial);
    if (!FootBelow(g, foot, trial)) {
      for (int it = 0; it < 12; ++it) {
        const double mid = 0.5 * (lo + hi);
        pose(mid, &trial);
        (FootBelow(g, foot, trial) ? lo : hi) = mid;
      }
    }
    pose(hi, &world);
    (*local)[foot.node].rotation = (parent_world.conjugate() * world[foot.node].rotation).normalized();
  }
  if (g.lifted.empty()) return;
  // `world` holds the turned feet: the legs' lowest vertex as the output has it.
  // Exact only when below the allowed height, the one case it is used in.
  const double lowest = LowestSkinnedHeightBelow(*g.mesh, g.legs, world, g.up, g.lowest_allowed);
  if (!(lowest < g.lowest_allowed)) return;  // also NaN: nothing measurable to lift
  const double lift = g.lowest_allowed - lowest;
  const Vec3 offset_world = lift * g.up;
  for (int j : g.lifted) {
    const int p = g.parents[j];
    (*local)[j].translation += p == kNoParent ? offset_world : Vec3((*local)[p].rotation.conjugate() * offset_world);
  }
  if (lift_out) *lift_out = lift;
}

}  // namespace bvhfit
