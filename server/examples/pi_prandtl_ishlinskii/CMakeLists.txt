# An out-of-tree pealab plugin: built against the installed SDK only.
#   cmake --install build --prefix $HOME/pealab-sdk
#   cmake -S server/examples/pi_prandtl_ishlinskii -B pi-build -DCMAKE_PREFIX_PATH=$HOME/pealab-sdk
#   cmake --build pi-build
#   build/pealab run --plugin pi-build/pi_prandtl_ishlinskii.so experiment.json
cmake_minimum_required(VERSION 3.20)
project(pi_prandtl_ishlinskii LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(pealab REQUIRED)

pealab_add_plugin(pi_prandtl_ishlinskii pi_prandtl_ishlinskii.cpp)

# The least-squares fit of the model from an open-loop trace (CSV).
add_executable(pi_fit pi_fit.cpp)
target_link_libraries(pi_fit PRIVATE pealab::core)
