"""Lab: one pealab server, its runs, traces, studies and tuning jobs."""
import json
import os
import time
import urllib.parse

import numpy as np

from ._http import Transport
from .data import ENDED, Comparison, Record, Run, RunList, Study, Trace, arrays
from .errors import PealabError
from .progress import Progress

STUDY_ENDED = ("completed", "completed_with_failures", "stopped", "interrupted", "failed")
TUNE_ENDED = ("completed", "cancelled", "failed", "interrupted")


def _load(spec, what):
    """A dict as is; a str naming a file: its JSON."""
    if isinstance(spec, dict):
        return spec
    if isinstance(spec, (str, os.PathLike)) and os.path.isfile(spec):
        with open(spec, encoding="utf-8") as f:
            return json.load(f)
    raise TypeError(f"{what}: expected a dict or the path of a JSON file, got {spec!r}")


class _Poll:
    """Sleep between polls: quick at first (a fast run ends in ~0.1 s), then every `cap` s."""

    def __init__(self, cap=0.5):
        self.delay, self.cap = 0.02, cap

    def __call__(self):
        time.sleep(self.delay)
        self.delay = min(self.delay * 1.6, self.cap)


class Lab:
    """A pealab server.

    >>> lab = Lab("http://127.0.0.1:8080")            # token=... with --token-file (or $PEALAB_TOKEN)
    >>> run = lab.run("sine_1hz")                      # waits, draws progress on stderr
    >>> run.metrics["e_rms"], lab.trace(run.id)["x"]
    """

    def __init__(self, url="http://127.0.0.1:8080", token=None, timeout=60.0):
        if token is None:
            token = os.environ.get("PEALAB_TOKEN") or None
        self.http = Transport(url, token, timeout)
        self._schema = None

    def __repr__(self):
        return f"Lab({self.http.base!r})"

    # --- what the server offers ------------------------------------------------------------
    def health(self):
        return Record(self.http.json("GET", "/api/health"))

    def schema(self):
        """GET /api/schema (cached): the experiment's fields with units and ranges."""
        if self._schema is None:
            self._schema = self.http.json("GET", "/api/schema")
        return self._schema

    def controllers(self):
        return [Record(c) for c in self.http.json("GET", "/api/controllers")]

    def presets(self):
        """The paper scenarios as ready experiments: {id: experiment}."""
        return {p["id"]: p["experiment"] for p in self.http.json("GET", "/api/presets")}

    def validate(self, experiment):
        """POST /api/validate: {"ok", "warnings", "experiment"}, or a PealabError naming the field."""
        answer = self.http.json("POST", "/api/validate", self._experiment(experiment))
        if not answer.get("ok"):
            raise PealabError(400, answer.get("error", "invalid"), answer.get("field"), answer, "POST", "/api/validate")
        return Record(answer)

    def _units(self):
        try:
            return {c["name"]: c.get("unit", "") for c in self.schema().get("channels", [])}
        except PealabError:
            return {}

    def _experiment(self, experiment):
        if isinstance(experiment, str) and not os.path.isfile(experiment):
            presets = self.presets()
            if experiment not in presets:
                raise PealabError(None, f"no experiment file and no preset named {experiment!r} (presets: {', '.join(presets)})")
            return presets[experiment]
        return _load(experiment, "experiment")

    # --- runs ---------------------------------------------------------------------------------
    def run(self, experiment, wait=True, progress=True, pace=None):
        """Start a run and (wait=True) wait for it; returns the stored Run.

        experiment: a dict (experiment JSON), the path of a JSON file, or a preset id
        ("sine_1hz"). A run that ends diverged, stopped, failed or faulted is returned, not
        raised: check run.status (run.reason says why). Ctrl-C while waiting stops the run."""
        body = dict(self._experiment(experiment))
        if pace is not None:
            body["pace"] = pace
        created = self.http.json("POST", "/api/runs", body)
        if not wait:
            return Run(created)
        run = self.wait(created["id"], progress=progress)
        run["warnings"] = created.get("warnings", [])
        if "preset" in created and "preset" not in run:
            run["preset"] = created["preset"]
        return run

    def wait(self, run_id, progress=True):
        """Wait until a run has ended; returns it (GET /api/runs/{id})."""
        bar = Progress(progress, f"run {run_id}")
        poll = _Poll()
        try:
            while True:
                run = self.get(run_id)
                if run["status"] in ENDED:
                    bar.done(run["status"] + (f": {run.get('reason')}" if run.get("reason") else ""))
                    return run
                bar.update(run.get("progress") or 0.0, run["status"], status=run["status"], run_id=run_id)
                poll()
        except KeyboardInterrupt:
            self._stop_quietly(f"/api/runs/{run_id}/stop")
            raise

    def get(self, run_id):
        """GET /api/runs/{id}: config, metrics, channels, events."""
        return Run(self.http.json("GET", f"/api/runs/{int(run_id)}"))

    def runs(self, limit=None, **filters):
        """Run summaries matching the filters, newest first (all pages, or the first `limit`).

        Filters are GET /api/runs's query parameters: controller, status, scenario, q (name
        substring), suite, tag, sort ("-e_rms"), where ("metrics.e_rms<0.01", "params.kp>=1")."""
        out = RunList()
        page = 500 if limit is None else min(int(limit), 500)
        query = {k: _query_value(v) for k, v in filters.items()}
        while True:
            answer = self.http.json("GET", "/api/runs", query=dict(query, limit=page, offset=len(out)))
            batch = answer.get("runs", [])
            out.extend(Run(r) for r in batch)
            if not batch or len(out) >= answer.get("total", 0) or (limit is not None and len(out) >= limit):
                break
        return out if limit is None else RunList(out[:limit])

    def stop(self, run_id):
        return Record(self.http.json("POST", f"/api/runs/{int(run_id)}/stop"))

    def set_params(self, run_id, **params):
        """Change a running run's gains (PATCH /api/runs/{id}/params): {"applied", "t"}."""
        return Record(self.http.json("PATCH", f"/api/runs/{int(run_id)}/params", params))

    def update(self, run_id, tags=None, note=None):
        """Set a run's tags (a list of strings, replacing the old ones) and/or its note."""
        body = {}
        if tags is not None:
            body["tags"] = list(tags)
        if note is not None:
            body["note"] = note
        return Run(self.http.json("PATCH", f"/api/runs/{int(run_id)}", body))

    def delete(self, run_id):
        self.http.raw("DELETE", f"/api/runs/{int(run_id)}")

    def events(self, run_id):
        """Every stored event of a run, oldest first."""
        out, after = [], 0
        while after is not None:
            page = self.http.json("GET", f"/api/runs/{int(run_id)}/events", query={"after": after, "limit": 1000})
            out.extend(Record(e) for e in page["events"])
            after = page.get("next_after")
        return out

    def trace(self, run_id, channels=None, window=None, max_points=None, frame=False):
        """A run's trace as numpy arrays: Trace {"t": array, "x": array, ...} (all channels, or
        those asked). window=(from, to) in run time (s); max_points decimates by min/max.
        frame=True returns a pandas DataFrame instead."""
        query = {"channels": _query_value(channels), "max_points": max_points}
        if window is not None:
            query["from"], query["to"] = window
        answer = self.http.json("GET", f"/api/runs/{int(run_id)}/trace", query=query)
        tr = Trace(answer["id"], answer["columns"], answer["channels"], answer.get("decimated"), self._units())
        return tr.to_frame() if frame else tr

    def download(self, run_id, path, format="mat", channels=None):
        """Save a run's trace as a file (format mat, mat73 or csv); returns the path."""
        data, _ = self.http.raw("GET", f"/api/runs/{int(run_id)}/trace",
                                query={"format": format, "channels": _query_value(channels)}, accept_json=False)
        with open(path, "wb") as f:
            f.write(data)
        return path

    def compare(self, ids, channels=None, max_points=None, traces=True):
        """Stored runs side by side: Comparison with runs, table {metric: {id: value}}, units and
        traces {id: Trace} (traces=False: metrics only, any number of runs)."""
        ids = [int(i) for i in ids]
        query = {"ids": ",".join(map(str, ids)), "channels": _query_value(channels), "max_points": max_points}
        if not traces:
            query["traces"] = "false"
        answer = self.http.json("GET", "/api/compare", query=query)
        units = self._units()
        rows = answer.get("table", {}).get("rows", [])
        out = Comparison(runs=[Run(r) for r in answer.get("runs", [])],
                         table={r["metric"]: {int(k): v for k, v in r["values"].items()} for r in rows},
                         units={r["metric"]: r.get("unit", "") for r in rows}, traces={})
        for k, t in (answer.get("traces") or {}).items():
            out["traces"][int(k)] = None if t is None else Trace(int(k), t["columns"], t["channels"], t.get("decimated"), units)
        return out

    def frf(self, run_id, input=None, output=None, **options):
        """The run's frequency response (GET /api/runs/{id}/frf): f, mag_db, phase_deg,
        coherence, averages as numpy arrays, valid as a boolean array. options: from_ (s), segment,
        f_max (Hz)."""
        query = {"input": input, "output": output}
        query.update(_frf_options(options))
        answer = self.http.json("GET", f"/api/runs/{int(run_id)}/frf", query=query)
        return _arrays_deep(answer)

    def loop(self, run_id, **options):
        """The run's loop functions (GET /api/runs/{id}/loop); every number list as a numpy array."""
        answer = self.http.json("GET", f"/api/runs/{int(run_id)}/loop", query=_frf_options(options))
        return _arrays_deep(answer)

    # --- studies ------------------------------------------------------------------------------
    def study(self, spec, wait=True, progress=True):
        """Run a study (POST /api/studies: a dict or a JSON file) and (wait=True) wait for it
        with progress; returns the Study (its runs, one per point). Ctrl-C stops the study."""
        created = self.http.json("POST", "/api/studies", _load(spec, "spec"))
        if not wait:
            return Study(created)
        sid = created["id"]
        bar = Progress(progress, f"study {sid}")
        poll = _Poll(cap=1.0)
        try:
            while True:
                st = Study(self.http.json("GET", f"/api/studies/{sid}"))
                if st["status"] in STUDY_ENDED:
                    bar.done(f"{st['status']}, {st.get('done', 0)} of {st.get('points', 0)} points")
                    return st
                eta = st.get("eta_s")
                bar.update(st.get("progress") or 0.0,
                           f"{st.get('done', 0)}/{st.get('points', 0)} points" + (f", ~{eta:.0f} s left" if eta is not None else ""),
                           status=st["status"], done=st.get("done"), points=st.get("points"))
                poll()
        except KeyboardInterrupt:
            self._stop_quietly(f"/api/studies/{sid}/stop")
            raise

    def get_study(self, study_id):
        return Study(self.http.json("GET", f"/api/studies/{int(study_id)}"))

    def studies(self):
        return [Record(s) for s in self.http.json("GET", "/api/studies").get("studies", [])]

    # --- tuning -------------------------------------------------------------------------------
    def tune(self, controller, budget, seed=None, scenarios=None, stage=None, name=None, wait=True, progress=True):
        """A tuning job (POST /api/tune): the best gains saved as gain preset `name`.
        Waits with progress (evaluations, best cost) and returns the job; Ctrl-C stops it
        (the best so far is then saved)."""
        body = {"controller": controller, "budget": budget, "seed": seed, "scenarios": scenarios, "stage": stage, "name": name}
        job = Record(self.http.json("POST", "/api/tune", {k: v for k, v in body.items() if v is not None}))
        if not wait:
            return job
        bar = Progress(progress, f"tune {job['id']} {controller}")
        poll = _Poll(cap=1.0)
        try:
            while True:
                job = Record(self.http.json("GET", f"/api/tune/{job['id']}"))
                if job["status"] in TUNE_ENDED:
                    bar.done(f"{job['status']}, preset {job.get('preset')!r}" + ("" if job.get("preset_saved") else " not saved"))
                    return job
                p = job.get("progress") or {}
                n, b = p.get("evaluations", 0), p.get("budget") or budget
                best = p.get("best_cost")
                bar.update(n / b if b else 0.0, f"{n}/{b} evaluations" + (f", best {best:.4g}" if best is not None else ""),
                           status=job["status"], evaluations=n, budget=b, best_cost=best)
                poll()
        except KeyboardInterrupt:
            self._stop_quietly(f"/api/tune/{job['id']}/stop")
            raise

    # --- gain presets -------------------------------------------------------------------------
    def gain_presets(self):
        return [Record(p) for p in self.http.json("GET", "/api/gain-presets")]

    def save_gain_preset(self, name, controller, params):
        return Record(self.http.json("POST", "/api/gain-presets", {"name": name, "controller": controller, "params": params}))

    def _stop_quietly(self, path):
        try:
            self.http.json("POST", path)
        except PealabError:
            pass


def _query_value(v):
    if v is None or isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple, set)):
        return ",".join(str(x) for x in v)
    return str(v)


def _frf_options(options):
    out = {}
    for k, v in options.items():
        out["from" if k == "from_" else k] = v
    return out


def _arrays_deep(obj):
    """Number lists (nulls allowed) as numpy arrays, and flag lists (an FRF's per-bin "valid")
    as boolean arrays, everywhere in a JSON answer."""
    if isinstance(obj, dict):
        return Record({k: _arrays_deep(v) for k, v in obj.items()})
    if isinstance(obj, list) and obj and all(isinstance(v, bool) for v in obj):
        return np.array(obj, dtype=bool)
    if isinstance(obj, list) and obj and all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in obj):
        return arrays({"v": obj}, ["v"])["v"]
    if isinstance(obj, list):
        return [_arrays_deep(v) for v in obj]
    return obj
