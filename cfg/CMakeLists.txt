# The classic Torque cfg format and Torque's Euler convention. Depends on src/ only.
file(GLOB BVHFIT_CFG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(bvhfit_cfg STATIC ${BVHFIT_CFG_SOURCES})
target_link_libraries(bvhfit_cfg PUBLIC bvhfit_core PRIVATE fmt::fmt FastFloat::fast_float)
