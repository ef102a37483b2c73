# core: pure C++ (signals, plant, control, backend, experiment). Links Eigen only.
# Controllers register themselves from their own source files (ControllerRegistrar), so every
# core/control/*.cpp is compiled in (a new controller is one new file) and the archive is linked
# whole: nothing references a registrar, and a plain static link would drop it.
file(GLOB PEALAB_CONTROL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/control/*.cpp)
add_library(pealab_core_static STATIC
  common/param_schema.cpp common/number_text.cpp
  signal/reference.cpp
  signal/frf.cpp
  signal/excitation.cpp
  signal/loop_response.cpp
  plant/bouc_wen_hysteresis.cpp
  plant/pea_stage.cpp
  plant/structural_mode.cpp
  backend/simulated_stage.cpp
  ${PEALAB_CONTROL_SOURCES}
  experiment/metrics.cpp
  experiment/experiment.cpp
  experiment/probe.cpp
  experiment/loop_probe.cpp
  experiment/paper_scenarios.cpp
  experiment/run_diagnostics.cpp
  experiment/config_warnings.cpp
  experiment/paper_suite.cpp
  experiment/stage_variants.cpp
  experiment/tuning.cpp
  experiment/study.cpp
)
target_include_directories(pealab_core_static PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include/pealab>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pealab_core_static PUBLIC Eigen3::Eigen)
target_compile_features(pealab_core_static PUBLIC cxx_std_20)
# Plugins (shared libraries) link the installed archive: position-independent code.
set_target_properties(pealab_core_static PROPERTIES POSITION_INDEPENDENT_CODE ON
                      OUTPUT_NAME pealab_core EXPORT_NAME core)

# What the rest of the build links: the whole archive (every built-in registers itself).
add_library(pealab_core INTERFACE)
target_link_libraries(pealab_core INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,pealab_core_static>")

# ---- SDK: cmake --install build --prefix P -------------------------------------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pealab
        FILES_MATCHING PATTERN "*.hpp")
install(TARGETS pealab_core_static EXPORT pealabTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT pealabTargets NAMESPACE pealab:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pealab)
configure_package_config_file(${CMAKE_CURRENT_SOURCE_DIR}/pealabConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pealabConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pealab)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pealabConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pealabConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/pealabConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pealab)
