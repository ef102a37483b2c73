#!/usr/bin/env python3
"""Write each committed preset's measured loop margins into it, from a suite run's JSON.

    pealab suite paper --json-out suite.json > suite.md
    server/examples/preset_margins.py suite.json [--presets server/presets/tuned]

The margins are the suite's `loop_probe` row of the preset's controller (and feedforward) on the
stage the preset was tuned for: the same probe `pealab tune --max-ms-db` measures (a
bin-synchronous multisine at the plant input, the stage held at 5 um). A preset whose document
says it was tuned without a limit keeps `"max_ms_db": null`; the margins say how robust it is,
they do not make it robust. Prints one line per preset with its Ms and whether it meets 6 dB.
Re-run cmake afterwards: the presets are embedded at configure time.
"""
import argparse
import json
import pathlib
import sys

LIMIT_DB = 6.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("suite_json")
    ap.add_argument("--presets", default=str(pathlib.Path(__file__).resolve().parents[1] / "presets" / "tuned"))
    a = ap.parse_args()
    rows = json.load(open(a.suite_json))["rows"]
    probes = {(r["gains"], r["controller"], r["feedforward"], r["variant"]): r for r in rows
              if r["scenario"] == "loop_probe" and r["gains"] != "paper"}
    missing = 0
    for path in sorted(pathlib.Path(a.presets).rglob("*.json")):
        doc = json.loads(path.read_text())
        stage = doc.get("tuning", {}).get("stage", "nominal")
        ff = float(doc.get("params", {}).get("feedforward", 0) or 0) > 0
        gains = "tuned" if stage == "nominal" else f"tuned_{stage}"
        r = probes.get((gains, doc["type"], ff, stage))
        if r is None or r["status"] != "completed":
            print(f"{path}: no completed loop_probe row for {gains}/{doc['type']}{' + FF' if ff else ''} on {stage}",
                  file=sys.stderr)
            missing += 1
            continue
        doc["margins"] = {k: v for k, v in r["margins"].items()}
        doc.setdefault("tuning", {}).setdefault("max_ms_db", None)
        path.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
        ms = r["margins"].get("ms_db")
        meets = "meets" if isinstance(ms, (int, float)) and ms <= LIMIT_DB else "does not meet"
        print(f"{path.relative_to(a.presets)}: Ms {ms if ms is None else round(ms, 2)} dB, "
              f"{meets} Ms <= {LIMIT_DB:g} dB")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
