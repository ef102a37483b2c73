pealab_test(router_test router_test.cpp pealab_server)
pealab_test(ws_budget_test ws_budget_test.cpp pealab_server)
pealab_test(work_pool_test work_pool_test.cpp pealab_server)
# The session over a real socket with a Service of the test's own: transport only.
pealab_test(websocket_session_test websocket_session_test.cpp pealab_http)
pealab_test(buffer_pool_test buffer_pool_test.cpp pealab_http)
pealab_test(answer_budget_test answer_budget_test.cpp pealab_http)
