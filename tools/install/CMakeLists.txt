# Install rules: `cmake --install build --prefix P` gives
#   P/lib/libbvhfit_*.a, P/include/bvhfit/bvhfit.h, P/bin/bvhfit,
#   P/lib/cmake/bvhfit/ (find_package(bvhfit) -> bvhfit::bvhfit) and P/lib/pkgconfig/bvhfit.pc.
# Both package files are relocatable: they find the prefix from where they sit.
include(CMakePackageConfigHelpers)

# bvhfit::bvhfit: the public API and every static library under it, in link order
# (CMake orders them from their own dependencies).
add_library(bvhfit_lib INTERFACE)
set_target_properties(bvhfit_lib PROPERTIES EXPORT_NAME bvhfit)
target_link_libraries(bvhfit_lib INTERFACE bvhfit_app)
target_include_directories(bvhfit_lib INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
add_library(bvhfit::bvhfit ALIAS bvhfit_lib)

set(BVHFIT_STATIC_LIBS bvhfit_app bvhfit_solver bvhfit_render bvhfit_heuristics bvhfit_cfg bvhfit_core)
install(TARGETS ${BVHFIT_STATIC_LIBS} bvhfit_lib EXPORT bvhfitTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS bvhfit RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The modules bvhfit loads on first use (src/module.h finds them in ../<libdir> of the CLI).
install(TARGETS bvhfit_assimp bvhfit_draw bvhfit_ceres LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/bvhfit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

set(BVHFIT_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/bvhfit)
install(EXPORT bvhfitTargets NAMESPACE bvhfit:: DESTINATION ${BVHFIT_CMAKE_DIR})
configure_package_config_file(bvhfitConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/bvhfitConfig.cmake
  INSTALL_DESTINATION ${BVHFIT_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/bvhfitConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/bvhfitConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/bvhfitConfigVersion.cmake
  DESTINATION ${BVHFIT_CMAKE_DIR})

# pkg-config: prefix relative to the .pc file (${pcfiledir}), so the install can move.
set(BVHFIT_PC_DIR ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
set(BVHFIT_PC_PREFIX "\${pcfiledir}")
string(REPLACE "/" ";" pc_dir_parts "${BVHFIT_PC_DIR}")
foreach(part ${pc_dir_parts})
  string(APPEND BVHFIT_PC_PREFIX "/..")
endforeach()
set(BVHFIT_PC_LIBS "")
foreach(lib ${BVHFIT_STATIC_LIBS})
  string(APPEND BVHFIT_PC_LIBS " -l${lib}")
endforeach()
configure_file(bvhfit.pc.in ${CMAKE_CURRENT_BINARY_DIR}/bvhfit.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/bvhfit.pc DESTINATION ${BVHFIT_PC_DIR})

# Position-independent, so the archives also link into shared objects: an engine plugin,
# or the Python module (tools/python).
set_target_properties(${BVHFIT_STATIC_LIBS} PROPERTIES POSITION_INDEPENDENT_CODE ON)
