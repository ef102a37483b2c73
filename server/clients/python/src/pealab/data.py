"""What the client hands back: server JSON kept as dicts, numbers as numpy arrays."""
import numpy as np

# Run statuses after which nothing changes (the server's vocabulary; GET /api/schema "statuses").
ENDED = ("completed", "diverged", "stopped", "failed", "interrupted", "faulted")


def _pandas():
    try:
        import pandas
    except ImportError:
        raise ImportError("this needs pandas (Debian: apt-get install python3-pandas; the client itself does not)") from None
    return pandas


def column(values):
    """A JSON number list (null for a non-finite sample) as a float array (NaN there)."""
    return np.array([np.nan if v is None else v for v in values], dtype=float)


class Record(dict):
    """A JSON object from the server; its keys also read as attributes (run.status, run.metrics)."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no field {name!r} (fields: {', '.join(self)})") from None


class Run(Record):
    """A stored run: the server's run detail (``GET /api/runs/{id}``) plus ``warnings`` from its submission."""

    @property
    def ok(self):
        return self.get("status") == "completed"

    @property
    def ended(self):
        return self.get("status") in ENDED


class Trace(dict):
    """Channel name -> numpy array, ``t`` first. ``units`` maps a channel to its unit
    (um, V, s; ``-`` for a controller internal without one)."""

    def __init__(self, run_id, columns, channels, decimated=False, units=None):
        super().__init__((c, column(columns[c])) for c in channels if c in columns)
        self.id = run_id
        self.channels = [c for c in channels if c in columns]
        self.decimated = bool(decimated)
        self.units = {c: (units or {}).get(c, "") for c in self.channels}

    def __repr__(self):
        n = len(self["t"]) if "t" in self else 0
        return f"<Trace of run {self.id}: {n} samples of {', '.join(self.channels)}{' (decimated)' if self.decimated else ''}>"

    def to_frame(self):
        """A pandas DataFrame, one column per channel (needs pandas)."""
        return _pandas().DataFrame({c: self[c] for c in self.channels})


class Comparison(Record):
    """``GET /api/compare``: ``runs`` (details), ``table`` ({metric: {run id: value}}),
    ``units`` ({metric: unit}), ``traces`` ({run id: Trace or None})."""

    def to_frame(self):
        """The metrics table as a DataFrame: one row per metric, one column per run id."""
        pd = _pandas()
        return pd.DataFrame({m: {int(k): v for k, v in vals.items()} for m, vals in self["table"].items()}).T


class Study(Record):
    """``GET /api/studies/{id}``: ``runs`` holds one entry per point (``point``, ``status``, ``metrics``)."""

    def rows(self):
        """One flat dict per point: the point's axis values, then its metrics, status and run id."""
        out = []
        for r in self.get("runs", []):
            row = {"index": r.get("index")}
            row.update(r.get("point") or {})
            for k, v in (r.get("metrics") or {}).items():
                if not isinstance(v, (dict, list)):
                    row[k] = v
            warnings = ((r.get("metrics") or {}).get("diagnostics") or {}).get("warnings") or []
            row["warnings"] = ",".join(warnings)
            row["status"] = r.get("status")
            row["run_id"] = r.get("run_id")
            out.append(row)
        return out

    def to_frame(self):
        return _pandas().DataFrame(self.rows())


class RunList(list):
    """Run summaries (``GET /api/runs`` entries) in the server's order."""

    def to_frame(self):
        """One row per run: id, name, status, controller, gain set, then every scalar metric."""
        rows = []
        for r in self:
            row = {k: v for k, v in r.items() if not isinstance(v, (dict, list))}
            for k, v in (r.get("metrics") or {}).items():
                if not isinstance(v, (dict, list)):
                    row[k] = v
            rows.append(row)
        return _pandas().DataFrame(rows)


def arrays(obj, keys):
    """A Record of a JSON answer with the listed list-valued fields as numpy arrays."""
    out = Record(obj)
    for k in keys:
        if isinstance(out.get(k), list):
            out[k] = column(out[k])
    return out
