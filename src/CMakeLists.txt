# Core: formats, skeleton, math conventions, kinematics. No Ceres here. No Assimp either:
# src/assimp/ (not globbed here) is part of the module libbvhfit_assimp.so (tools/).
file(GLOB BVHFIT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(bvhfit_core STATIC ${BVHFIT_CORE_SOURCES})
# BUILD_INTERFACE: the internal headers are not installed (include/bvhfit/ is the public API).
target_include_directories(bvhfit_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(bvhfit_core PUBLIC Eigen3::Eigen PRIVATE fmt::fmt FastFloat::fast_float
  TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
# src/module.cpp looks for the modules (tools/CMakeLists.txt) beside the executable, in its
# ../lib and ../<libdir>, then in the configured install's libdir.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/module.cpp PROPERTIES COMPILE_DEFINITIONS
  "BVHFIT_INSTALL_LIBDIR=\"${CMAKE_INSTALL_LIBDIR}\";BVHFIT_INSTALL_FULL_LIBDIR=\"${CMAKE_INSTALL_FULL_LIBDIR}\"")
