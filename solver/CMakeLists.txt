# The Ceres fit. The only layer that includes Ceres, and only in solver/ceres/, the module
# libbvhfit_ceres.so (tools/CMakeLists.txt builds it with the other modules).
file(GLOB BVHFIT_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(bvhfit_solver STATIC ${BVHFIT_SOLVER_SOURCES})
target_link_libraries(bvhfit_solver PUBLIC bvhfit_core bvhfit_cfg bvhfit_heuristics PRIVATE fmt::fmt)
