# Bone mapping: source bones to target nodes by name and topology.
file(GLOB BVHFIT_HEURISTICS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(bvhfit_heuristics STATIC ${BVHFIT_HEURISTICS_SOURCES})
target_link_libraries(bvhfit_heuristics PUBLIC bvhfit_core PRIVATE fmt::fmt)
