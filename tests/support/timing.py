"""The marker of tests that assert a time or a ratio of times (a latency bound, a wall-clock
duration, CPU over wall). ctest registers them apart, with the label `timing`: `make test` runs
them after the others, one at a time, and retries a failure once, because the machines that run
the suite are shared and noisy. Everything else must pass on a loaded machine.

    from timing import timing   # tests/support is on sys.path (tests/server/integration/harness.py)

    @timing
    def test_health_answers_within_a_second(self): ..."""


def timing(test):
    test.pealab_timing = True
    return test
