#!/usr/bin/env bash
# ctest's entry to run.sh: skipped (exit 77, with the reason) unless PEALAB_FRESH_DEBIAN=1, since
# it needs root, Debian's archive and tens of minutes (the whole build and suite from scratch).
if [ "${PEALAB_FRESH_DEBIAN:-0}" != "1" ]; then
  echo "fresh_debian: SKIPPED: set PEALAB_FRESH_DEBIAN=1 to run the README's commands in a debootstrapped Debian 12 (root, ~1 h on 2 cores)"
  exit 77
fi
exec "$(dirname "$0")/run.sh" "$@"
