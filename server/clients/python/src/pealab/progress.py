"""Progress of long work on stderr: one line redrawn in a terminal, a few lines in a log."""
import sys
import time


class Progress:
    """progress=True draws on stderr, False is silent, a callable gets every update (a dict)."""

    def __init__(self, progress, label):
        self.callback = progress if callable(progress) else None
        self.enabled = bool(progress) and self.callback is None
        self.label = label
        self.tty = self.enabled and hasattr(sys.stderr, "isatty") and sys.stderr.isatty()
        self.last_decile = -1
        self.last_line = ""
        self.started = time.monotonic()

    def update(self, fraction, detail="", **info):
        if self.callback is not None:
            self.callback(dict(info, fraction=fraction, detail=detail, label=self.label))
            return
        if not self.enabled:
            return
        f = 0.0 if fraction is None else min(max(float(fraction), 0.0), 1.0)
        bar = "#" * int(f * 24) + "." * (24 - int(f * 24))
        line = f"{self.label} [{bar}] {f * 100:5.1f}% {detail}".rstrip()
        if self.tty:
            sys.stderr.write("\r" + line.ljust(len(self.last_line)))
            sys.stderr.flush()
            self.last_line = line
        elif int(f * 10) > self.last_decile:  # a log gets a line per tenth, not a line per poll
            self.last_decile = int(f * 10)
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

    def done(self, detail=""):
        if self.callback is not None:
            self.callback({"fraction": 1.0, "detail": detail, "label": self.label, "done": True})
            return
        if not self.enabled:
            return
        line = f"{self.label}: {detail} ({time.monotonic() - self.started:.1f} s)"
        if self.tty:
            sys.stderr.write("\r" + line.ljust(len(self.last_line)) + "\n")
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()
