# The Ceres fit. The only layer that includes Ceres.
file(GLOB BVHFIT_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(bvhfit_solver STATIC ${BVHFIT_SOLVER_SOURCES})
target_link_libraries(bvhfit_solver PUBLIC bvhfit_core bvhfit_cfg bvhfit_heuristics PRIVATE Ceres::ceres fmt::fmt)
