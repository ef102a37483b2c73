"""pealab: a Python client of the pealab lab server (REST API over HTTP).

    import pealab
    lab = pealab.Lab("http://127.0.0.1:8080", token=None)
    run = lab.run("sine_1hz")                   # waits; run.metrics, run.status, run.reason
    tr = lab.trace(run.id, channels=["xd", "x"])
"""
from .data import Comparison, Run, RunList, Study, Trace
from .errors import PealabError
from .lab import Lab

__all__ = ["Lab", "PealabError", "Run", "RunList", "Trace", "Comparison", "Study"]
__version__ = "0.1.0"
