// Override files (`source_name = target_name`) and skeletons built in code: topology
// and geometry without names, Y-up versus Z-up, facing, name/geometry conflicts,
// missing limbs, a quadruped.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "heuristics/mapping.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

// A T-pose humanoid, Y-up, facing +Z, in centimetres. The character's left is +X
// (left = up x forward = Y x Z = X). `names` may be empty for an unnamed rig.
Skeleton MakeHumanoid(bool named, const Quat& world_from_rig = Quat::Identity()) {
  Skeleton s;
  struct J {
    const char* name;
    const char* parent;
    Vec3 world;
  };
  const std::vector<J> joints = {
      {"Hips", nullptr, {0, 100, 0}},          {"Spine", "Hips", {0, 112, 0}},
      {"Chest", "Spine", {0, 130, 0}},         {"Neck", "Chest", {0, 150, 0}},
      {"Head", "Neck", {0, 160, 0}},           {"LeftShoulder", "Chest", {4, 146, 0}},
      {"LeftUpperArm", "LeftShoulder", {17, 146, 0}}, {"LeftLowerArm", "LeftUpperArm", {45, 146, 0}},
      {"LeftHand", "LeftLowerArm", {70, 146, 0}},     {"RightShoulder", "Chest", {-4, 146, 0}},
      {"RightUpperArm", "RightShoulder", {-17, 146, 0}}, {"RightLowerArm", "RightUpperArm", {-45, 146, 0}},
      {"RightHand", "RightLowerArm", {-70, 146, 0}},  {"LeftUpperLeg", "Hips", {10, 95, 0}},
      {"LeftLowerLeg", "LeftUpperLeg", {10, 52, 1}},  {"LeftFoot", "LeftLowerLeg", {10, 8, 0}},
      {"LeftToes", "LeftFoot", {10, 1, 13}},          {"RightUpperLeg", "Hips", {-10, 95, 0}},
      {"RightLowerLeg", "RightUpperLeg", {-10, 52, 1}}, {"RightFoot", "RightLowerLeg", {-10, 8, 0}},
      {"RightToes", "RightFoot", {-10, 1, 13}},
  };
  std::vector<Vec3> world;
  for (size_t i = 0; i < joints.size(); ++i) {
    int parent = -1;
    if (joints[i].parent) parent = s.Find(joints[i].parent);
    Transform t;
    t.translation = parent < 0 ? Vec3(world_from_rig * joints[i].world)
                               : Vec3(world_from_rig * (joints[i].world - joints[parent].world));
    if (parent < 0) t.rotation = Quat::Identity();
    s.Add(joints[i].name, parent, t);
    world.push_back(joints[i].world);
  }
  if (!named) {
    for (int j = 0; j < s.size(); ++j) s.names[j] = "j" + std::to_string(j);
  }
  return s;
}

TEST(MappingOverridesTest, ParsesCommentsBlankLinesSpacesAndCrlf) {
  std::vector<MapOverride> out;
  const std::string text =
      "# a comment\n"
      "\n"
      "Bip01 L Thigh = UpperLeg.L   # names may hold spaces\r\n"
      "  LeftArm=UpperArm.L\n";
  ASSERT_TRUE(ParseMapOverrides(text, "ov.txt", &out).ok());
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].source_name, "Bip01 L Thigh");
  EXPECT_EQ(out[0].target_name, "UpperLeg.L");
  EXPECT_EQ(out[0].line_number, 3);
  EXPECT_EQ(out[1].source_name, "LeftArm");
  EXPECT_EQ(out[1].target_name, "UpperArm.L");
  EXPECT_EQ(out[1].line_number, 4);
  EXPECT_EQ(out[1].file_name, "ov.txt");
}

TEST(MappingOverridesTest, BadLinesAreErrorsNamingTheLine) {
  struct Case {
    const char* text;
    const char* location;
  };
  const Case cases[] = {
      {"a = b\nno equals sign here\n", "ov.txt:2:1:"},
      {"# c\n\nleft =\n", "ov.txt:3:"},
      {"= right\n", "ov.txt:1:1:"},
      {"a = b\nc = d = e\n", "ov.txt:2:"},
      {"a = b\na = c\n", "ov.txt:2:"},   // source twice
      {"a = b\nc = b\n", "ov.txt:2:"},   // target twice
  };
  for (const Case& c : cases) {
    std::vector<MapOverride> out;
    const Status s = ParseMapOverrides(c.text, "ov.txt", &out);
    ASSERT_FALSE(s.ok()) << c.text;
    EXPECT_NE(s.message().find(c.location), std::string::npos) << s.message();
  }
}

TEST(MappingOverridesTest, UnknownNamesAreErrorsNamingTheLine) {
  const Skeleton a = MakeHumanoid(true), b = MakeHumanoid(true);
  for (const char* text : {"Hips = Hips\nNoSuchJoint = Head\n", "Hips = Hips\nHead = NoSuchNode\n"}) {
    MapOptions options;
    ASSERT_TRUE(ParseMapOverrides(text, "ov.txt", &options.overrides).ok());
    Mapping m;
    const Status s = MapSkeletons(a, b, options, &m);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("ov.txt:2"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("NoSuch"), std::string::npos) << s.message();
  }
}

TEST(MappingOverridesTest, OverridesWinOverGuesses) {
  const Skeleton a = MakeHumanoid(true), b = MakeHumanoid(true);
  MapOptions options;
  // Deliberately cross the legs: the override must win and the guesses for those
  // four joints must not reappear.
  ASSERT_TRUE(ParseMapOverrides("LeftUpperLeg = RightUpperLeg\nRightUpperLeg = LeftUpperLeg\n", "ov.txt",
                                &options.overrides)
                  .ok());
  Mapping m;
  ASSERT_TRUE(MapSkeletons(a, b, options, &m).ok());
  int overridden = 0;
  for (const BonePair& p : m.pairs) {
    const std::string s = a.names[p.source], t = b.names[p.target];
    if (s == "LeftUpperLeg") {
      EXPECT_EQ(t, "RightUpperLeg");
      EXPECT_EQ(p.confidence, 1.0);
      EXPECT_NE(p.reason.find("override (ov.txt:1)"), std::string::npos) << p.reason;
      ++overridden;
    } else if (s == "RightUpperLeg") {
      EXPECT_EQ(t, "LeftUpperLeg");
      ++overridden;
    } else {
      EXPECT_EQ(s, t) << "a guessed pair";
    }
  }
  EXPECT_EQ(overridden, 2);
  EXPECT_EQ(m.pairs.size(), static_cast<size_t>(a.size()));
}

TEST(MappingOverridesTest, ReadMissingFileFails) {
  std::vector<MapOverride> out;
  EXPECT_FALSE(ReadMapOverrides("/nonexistent/ov.txt", &out).ok());
}

TEST(MappingTopologyTest, UnnamedRigInAnyUpAxisAndFacing) {
  // The same unnamed T-pose turned Z-up (90 degrees about X), turned round (180 about
  // the up axis) and both: roles come from the hierarchy, sides from the toes.
  const Quat turns[] = {Quat::Identity(), RotX(kPi / 2), RotY(kPi), RotX(kPi / 2) * RotY(kPi),
                        RotZ(0.7) * RotX(-kPi / 2)};
  const Skeleton named = MakeHumanoid(true);
  for (const Quat& q : turns) {
    const Skeleton s = MakeHumanoid(false, q);
    const SkeletonRoles roles = AnalyseSkeleton(s);
    EXPECT_TRUE(roles.is_humanoid);
    EXPECT_TRUE(roles.facing_known);
    for (int j = 0; j < s.size(); ++j) {
      EXPECT_EQ(roles.role[j], named.names[j]) << "joint " << j << ": " << roles.reason[j];
    }
  }
}

TEST(MappingTopologyTest, NamesWinOverGeometryButTheConflictIsReported) {
  // Left/right names swapped relative to the geometry (a mislabelled rig): the names
  // are kept and a warning says the geometry disagrees.
  Skeleton s = MakeHumanoid(true);
  for (std::string& n : s.names) {
    if (n.rfind("Left", 0) == 0) n = "Right" + n.substr(4);
    else if (n.rfind("Right", 0) == 0) n = "Left" + n.substr(5);
  }
  const SkeletonRoles roles = AnalyseSkeleton(s);
  for (int j = 0; j < s.size(); ++j) EXPECT_EQ(roles.role[j], s.names[j]);
  int conflicts = 0;
  for (const std::string& w : roles.warnings) conflicts += w.find("other side") != std::string::npos;
  EXPECT_EQ(conflicts, 2);  // legs and arms
}

TEST(MappingTopologyTest, MissingArmsMapWhatExists) {
  Skeleton full = MakeHumanoid(true);
  Skeleton s;
  for (int j = 0; j < full.size(); ++j) {
    const std::string& n = full.names[j];
    if (n.find("Arm") != std::string::npos || n.find("Hand") != std::string::npos ||
        n.find("Shoulder") != std::string::npos) {
      continue;
    }
    const int parent = full.parents[j] < 0 ? -1 : s.Find(full.names[full.parents[j]]);
    s.Add(n, parent, full.rest_local[j]);
  }
  Mapping m;
  ASSERT_TRUE(MapSkeletons(full, s, MapOptions{}, &m).ok());
  EXPECT_TRUE(m.target_is_humanoid);
  for (const BonePair& p : m.pairs) EXPECT_EQ(full.names[p.source], s.names[p.target]);
  // Everything the armless rig has is mapped, except "Chest" which without arms is
  // simply the last spine joint below the neck and still pairs as Chest.
  EXPECT_EQ(m.pairs.size(), static_cast<size_t>(s.size()));
  EXPECT_EQ(m.unmapped_source.size(), static_cast<size_t>(full.size() - s.size()));
}

TEST(MappingTopologyTest, CodeBuiltQuadrupedIsNotHumanoid) {
  // Spine horizontal (+Z), four legs down: the humanoid test must refuse it even
  // though every name is a humanoid name.
  Skeleton s;
  auto add = [&](const char* name, const char* parent, Vec3 offset) {
    Transform t;
    t.translation = offset;
    s.Add(name, parent ? s.Find(parent) : -1, t);
  };
  add("Hips", nullptr, {0, 50, 0});
  add("Spine", "Hips", {0, 0, 15});
  add("Chest", "Spine", {0, 0, 15});
  add("Neck", "Chest", {0, 5, 8});
  add("Head", "Neck", {0, 5, 8});
  add("LeftUpperArm", "Chest", {6, -4, 0});
  add("LeftLowerArm", "LeftUpperArm", {0, -22, 0});
  add("LeftHand", "LeftLowerArm", {0, -20, 0});
  add("RightUpperArm", "Chest", {-6, -4, 0});
  add("RightLowerArm", "RightUpperArm", {0, -22, 0});
  add("RightHand", "RightLowerArm", {0, -20, 0});
  add("LeftUpperLeg", "Hips", {6, -4, 0});
  add("LeftLowerLeg", "LeftUpperLeg", {0, -22, 0});
  add("LeftFoot", "LeftLowerLeg", {0, -20, 0});
  add("RightUpperLeg", "Hips", {-6, -4, 0});
  add("RightLowerLeg", "RightUpperLeg", {0, -22, 0});
  add("RightFoot", "RightLowerLeg", {0, -20, 0});
  const SkeletonRoles roles = AnalyseSkeleton(s);
  EXPECT_FALSE(roles.is_humanoid);
  Mapping m;
  ASSERT_TRUE(MapSkeletons(MakeHumanoid(true), s, MapOptions{}, &m).ok());
  EXPECT_FALSE(m.target_is_humanoid);
  for (const BonePair& p : m.pairs) EXPECT_LE(p.confidence, kNonHumanoidConfidence);
}

}  // namespace
}  // namespace bvhfit
