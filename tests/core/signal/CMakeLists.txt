pealab_test(reference_test reference_test.cpp pealab_core)
pealab_test(frf_test frf_test.cpp pealab_core)
