# The client libraries against a live server: the Python package installed offline into a venv
# (Debian's python3, which sees python3-numpy), the MATLAB/Octave +pealab package in octave-cli.
# Debian's interpreter on purpose: a python3 of its own (pyenv, conda) does not see Debian's numpy.
find_program(PEALAB_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME client_python_test
         COMMAND ${PEALAB_DEBIAN_PYTHON3} -B ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py)
set_tests_properties(client_python_test PROPERTIES
  ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>;PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web;PEALAB_CLIENT_SRC=${PROJECT_SOURCE_DIR}/server/clients/python;PIP_NO_INDEX=1"
  TIMEOUT 180
  LABELS "server;clients")

add_test(NAME client_octave_test
         COMMAND ${PEALAB_DEBIAN_PYTHON3} -B ${CMAKE_CURRENT_SOURCE_DIR}/octave_client_test.py -v)
set_tests_properties(client_octave_test PROPERTIES
  ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>;PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web;PEALAB_MATLAB_CLIENT=${PROJECT_SOURCE_DIR}/server/clients/matlab"
  TIMEOUT 300
  LABELS "server;clients")
