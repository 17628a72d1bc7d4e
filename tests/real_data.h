// The files of ../shared/datasets (paths for testing::SharedDataset) that several tests
// drive, named by what the tests use them for.
#pragma once

namespace bvhfit::testing::data {

// CMU 01_01 (Y up, T-pose rest).
inline constexpr const char* kCmu = "bvh/assimp_cmu/01_01.bvh";
// MHX walk, Z up.
inline constexpr const char* kZUpWalk = "bvh/makehuman_rigs/walk1_mhx_dummy.bvh";
// CMU with Daz/Poser names.
inline constexpr const char* kDaz = "bvh/makehuman_cmu/02_02_cmu_daz.bvh";
// Bandai Namco walk: its zero pose is not a standing figure.
inline constexpr const char* kBandaiWalk = "bvh/bandai_namco/dataset-1_walk_normal_002.bvh";
// RobotExpressive: IK feet under the root.
inline constexpr const char* kRobot = "gltf/quaternius_cc0/RobotExpressive_robot.glb";
// CesiumMan: unnamed joints.
inline constexpr const char* kCesium = "gltf/khronos_cesium/CesiumMan_embedded.gltf";
// Fox: a quadruped in a Y-up scene (level spine ahead of the hips, legs hanging down).
inline constexpr const char* kFox = "gltf/fox_bevy/Fox.glb";

}  // namespace bvhfit::testing::data
