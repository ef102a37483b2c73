# The convergence table of web/docs/results/suite.md ("The tuning campaign") from the committed presets:
#   python3 server/examples/preset_convergence.py server/presets/tuned
# one row per preset file (nominal stage, then realistic/): its seeds' final costs, spread, the largest
# gain of a seed's last quarter of the budget, and the margins its gains measured on their stage.
import json, glob, os, sys
root = sys.argv[1]
names = {"pid_dob": "PID+DOB", "asmc": "ASMC", "olnn_smc": "OLNN-SMC", "olnn_smc_v": "OLNN-SMC (x, x')", "olnn_sta": "OLNN-STA"}
order = ["pid_dob", "pid_dob_ff", "asmc", "asmc_ff", "olnn_smc", "olnn_smc_v", "olnn_sta"]
print("| stage | controller | feedforward | D | B0 | budget | seeds | final cost per seed | best | spread | last-quarter gain (max) | Ms (dB) | PM (deg) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for stage, d in (("nominal", root), ("realistic", os.path.join(root, "realistic"))):
    for n in order:
        p = os.path.join(d, n + ".json")
        if not os.path.exists(p): continue
        j = json.load(open(p)); c = j["convergence"]; t = j["tuning"]; m = j.get("margins", {})
        costs = [s["cost"] for s in c["seeds"]]
        ff = "searched" if n.endswith("_ff") else ("0 (fixed)" if "feedforward" in t.get("fixed", {}) else "-")
        print(f"| {stage} | {names[j['type']]} | {ff} | {c['dims']} | {c['budget_per_dim']} | {c['budget']} | {len(costs)} | "
              + ", ".join(f"{x:.2f}" for x in costs)
              + f" | {min(costs):.3f} (seed {c['best_seed']}) | {c['spread']:.3f} | {c['worst_late_improvement']:.3f} | {m.get('ms_db', float('nan')):.2f} | {m.get('pm_deg', float('nan')):.1f} |")
