#!/usr/bin/env python3
"""Runs the unittest tests of one file, or one kind of them:
  select_tests.py --timing  FILE.py [ARGS]   only the tests marked @timing (they assert a time or
                                             a ratio of times; ctest gives them the label `timing`)
  select_tests.py --untimed FILE.py [ARGS]   every other test of the file
ARGS are what the file finds in sys.argv[1:] (e.g. the pealab binary). The file's directory is on
sys.path, as when it runs as a script. Exit status: unittest's (1 when a test failed)."""
import importlib.util
import os
import sys
import unittest


def marked(test):
    method = getattr(test, test._testMethodName, None)
    return bool(getattr(method, "pealab_timing", False) or getattr(type(test), "pealab_timing", False))


def flatten(suite):
    for t in suite:
        if isinstance(t, unittest.TestSuite):
            yield from flatten(t)
        else:
            yield t


def main():
    if len(sys.argv) < 3 or sys.argv[1] not in ("--timing", "--untimed"):
        print(__doc__, file=sys.stderr)
        return 2
    want_timing = sys.argv[1] == "--timing"
    path = os.path.abspath(sys.argv[2])
    sys.argv = [path] + sys.argv[3:]
    sys.path.insert(0, os.path.dirname(path))
    spec = importlib.util.spec_from_file_location(os.path.splitext(os.path.basename(path))[0], path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    tests = [t for t in flatten(unittest.defaultTestLoader.loadTestsFromModule(module)) if marked(t) == want_timing]
    if not tests:
        print(f"{os.path.basename(path)}: no {'timing' if want_timing else 'untimed'} tests", file=sys.stderr)
        return 1  # registered by mistake: say so rather than pass with nothing run
    result = unittest.TextTestRunner(verbosity=2).run(unittest.TestSuite(tests))
    return 0 if result.wasSuccessful() else 1


if __name__ == "__main__":
    sys.exit(main())
