pealab_test(router_test router_test.cpp pealab_server)
