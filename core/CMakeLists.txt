# core: pure C++ (signals, plant, control, backend, experiment). Links Eigen only.
add_library(pealab_core STATIC
  signal/reference.cpp
  signal/frf.cpp
  plant/bouc_wen_hysteresis.cpp
  plant/pea_stage.cpp
  backend/simulated_stage.cpp
  control/open_loop.cpp
  control/pid_dob.cpp
  control/asmc.cpp
  control/online_neural_network.cpp
  control/olnn_smc.cpp
  control/registry.cpp
  experiment/metrics.cpp
  experiment/experiment.cpp
  experiment/paper_scenarios.cpp
  experiment/paper_suite.cpp
  experiment/tuning.cpp
  experiment/study.cpp
)
target_include_directories(pealab_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pealab_core PUBLIC Eigen3::Eigen)
target_compile_features(pealab_core PUBLIC cxx_std_20)
