# Core: formats, skeleton, math conventions, kinematics. No Ceres here.
file(GLOB BVHFIT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
find_package(assimp REQUIRED)  # target rigs in FBX, COLLADA, .x, ... (src/rig_assimp.cpp)
add_library(bvhfit_core STATIC ${BVHFIT_CORE_SOURCES})
# BUILD_INTERFACE: the internal headers are not installed (include/bvhfit/ is the public API).
target_include_directories(bvhfit_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(bvhfit_core PUBLIC Eigen3::Eigen PRIVATE fmt::fmt FastFloat::fast_float
  TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json assimp::assimp)
