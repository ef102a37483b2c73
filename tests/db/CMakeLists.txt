pealab_test(run_store_test run_store_test.cpp pealab_db)
pealab_test(migrations_test migrations_test.cpp pealab_db)
pealab_test(storage_test storage_test.cpp pealab_db)
