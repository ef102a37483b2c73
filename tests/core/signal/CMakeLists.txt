pealab_test(reference_test reference_test.cpp pealab_core)
pealab_test(frf_test frf_test.cpp pealab_core)
pealab_test(loop_response_test loop_response_test.cpp pealab_core)
