pealab_test(router_test router_test.cpp pealab_server)
pealab_test(ws_budget_test ws_budget_test.cpp pealab_server)
pealab_test(work_pool_test work_pool_test.cpp pealab_server)
