#!/bin/sh
# The fair tuning campaign behind the committed presets (web/docs/results/suite.md "The tuning campaign"):
# every compared controller, on every tuning stage, with several seeds, the budget rule
# budget = B0 x D (D = tuned dimensions) and the robustness limit Ms <= M dB, written where CMake
# embeds them:
#   nominal stage -> server/presets/tuned/<type>.json (and <type>_ff.json)
#   other stages  -> server/presets/tuned/<stage>/<type>.json (and <type>_ff.json)
# The baselines with a feedforward parameter (-f, default PID+DOB and ASMC) are tuned twice: the
# paper's law (--fix feedforward=0, <type>.json) and with their feedforward searched like every
# other parameter (<type>_ff.json). Re-run cmake after adding a preset file (the presets are
# embedded at configure time).
#
#   server/examples/fair_tuning.sh [-p build/pealab] [-b B0] [-s 1,2,3] [-j 2] [-m 6] [-w 0] \
#       [-S "nominal realistic"] [-c "pid_dob asmc olnn_smc ..."] [-f "pid_dob asmc"]
# -j searches run at once, each single-threaded (a tune is deterministic whatever its thread
# count, and one search per core avoids the idle core of a one-candidate Nelder-Mead step).
# Logs (per search: each seed's cost and the wall time) go to $LOG_DIR (default /tmp/fair_tuning).
set -eu

PEALAB=build/pealab
B0=80
SEEDS=1,2,3
JOBS=2
STAGES="nominal realistic"
CONTROLLERS=""
FF="pid_dob asmc"
MS=6
W=0
while getopts p:b:s:j:S:c:f:m:w: opt; do
  case $opt in
    p) PEALAB=$OPTARG ;;
    b) B0=$OPTARG ;;
    s) SEEDS=$OPTARG ;;
    j) JOBS=$OPTARG ;;
    S) STAGES=$OPTARG ;;
    c) CONTROLLERS=$OPTARG ;;
    f) FF=$OPTARG ;;
    m) MS=$OPTARG ;;
    w) W=$OPTARG ;;
    *) echo "usage: $0 [-p pealab] [-b B0] [-s seeds] [-j jobs] [-m max_ms_db] [-w step_emax_weight] [-S stages] [-c controllers] [-f feedforward controllers]" >&2; exit 2 ;;
  esac
done
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
LOG_DIR=${LOG_DIR:-/tmp/fair_tuning}
mkdir -p "$LOG_DIR"
if [ -z "$CONTROLLERS" ]; then
  # Every registered controller with a tuning space (the descriptor declares it). Give -c with the
  # largest spaces first so the parallel searches finish together.
  CONTROLLERS=$("$PEALAB" tune --controller '?' 2>&1 | sed -n 's/.*(allowed: \(.*\))/\1/p' | tr -d ',')
fi

jobs_file="$LOG_DIR/jobs"
: > "$jobs_file"
for stage in $STAGES; do
  if [ "$stage" = nominal ]; then dir="$ROOT/server/presets/tuned"; else dir="$ROOT/server/presets/tuned/$stage"; fi
  mkdir -p "$dir"
  for c in $CONTROLLERS; do
    case " $FF " in
      *" $c "*) echo "$c $stage $dir/$c.json feedforward=0" >> "$jobs_file"
                echo "$c $stage $dir/${c}_ff.json -" >> "$jobs_file" ;;
      *) echo "$c $stage $dir/$c.json -" >> "$jobs_file" ;;
    esac
  done
done

start=$(date +%s)
echo "fair tuning: B0=$B0 seeds=$SEEDS jobs=$JOBS max_ms_db=$MS step_emax_weight=$W stages=[$STAGES] controllers=[$CONTROLLERS] feedforward=[$FF]"
# shellcheck disable=SC2016
xargs -P "$JOBS" -L 1 sh -c '
  c=$1; stage=$2; out=$3; fix=$4
  name=$(basename "$out" .json)
  t0=$(date +%s)
  if [ "$fix" = - ]; then set --; else set -- --fix "$fix"; fi
  "$0" tune --controller "$c" --stage "$stage" --budget-per-dim '"$B0"' --seeds '"$SEEDS"' --threads 1 \
      --max-ms-db '"$MS"' --step-emax-weight '"$W"' "$@" \
      --out "$out" > /dev/null 2> "'"$LOG_DIR"'/$name.$stage.log" || { echo "FAILED $name $stage (see '"$LOG_DIR"'/$name.$stage.log)"; exit 255; }
  echo "$name $stage: $(tail -n 1 "'"$LOG_DIR"'/$name.$stage.log" | sed "s/^pealab tune: //") [$(( $(date +%s) - t0 )) s wall]"
' "$PEALAB" < "$jobs_file"
echo "fair tuning: done in $(( $(date +%s) - start )) s wall"
