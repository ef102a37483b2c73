# Controllers of the paper (issue 3), one test file per class.
pealab_test(filters_test filters_test.cpp pealab_core)
pealab_test(pid_dob_test pid_dob_test.cpp pealab_core)
pealab_test(asmc_test asmc_test.cpp pealab_core)
pealab_test(online_neural_network_test online_neural_network_test.cpp pealab_core)
pealab_test(olnn_smc_test olnn_smc_test.cpp pealab_core)
pealab_test(controller_registry_test controller_registry_test.cpp pealab_core)
pealab_test(paper_suite_test paper_suite_test.cpp pealab_core)
pealab_test(tuning_test tuning_test.cpp pealab_server)
# Own binary: it replaces the global operator new to count allocations.
pealab_test(control_alloc_test control_alloc_test.cpp pealab_core)
pealab_test(olnn_sta_test olnn_sta_test.cpp pealab_core)
pealab_test(feedforward_test feedforward_test.cpp pealab_core)
