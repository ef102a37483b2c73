pealab_test(metrics_test metrics_test.cpp pealab_core)
pealab_test(experiment_test experiment_test.cpp pealab_core)
pealab_test(paper_scenarios_test paper_scenarios_test.cpp pealab_core)
# Own binary: it replaces the global operator new to count allocations.
pealab_test(experiment_alloc_test experiment_alloc_test.cpp pealab_core)
pealab_test(diagnostics_test diagnostics_test.cpp pealab_core)
pealab_test(study_test study_test.cpp pealab_core)
pealab_test(stage_variants_test stage_variants_test.cpp pealab_core)
pealab_test(probe_test probe_test.cpp pealab_core)
