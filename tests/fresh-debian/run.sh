#!/usr/bin/env bash
# The README's two commands on a fresh Debian 12: debootstraps a minimal bookworm root, adds only
# `make` and `git` (what the README's Quick start asks a bare machine for), clones this repository
# into it, and runs, inside a chroot,
#   make test                       (everything else it needs comes from docker/install-deps.sh)
#   make serve PORT=...             (started, /api/health and / fetched with curl, stopped)
# Prints each step's duration and ends with one line: "fresh-debian: PASS ..." or "FAIL ...".
#
#   sudo tests/fresh-debian/run.sh [--keep] [--repo PATH] [--rev REV]
#
# Needs root (debootstrap, chroot, mounts) and Debian's archive (the mirror of this host's apt
# sources) plus npm's registry. Takes tens of minutes (the whole build and test suite on a cold
# machine), so ctest registers it as `fresh_debian`, skipped unless PEALAB_FRESH_DEBIAN=1.
# --keep leaves the root in place (its path is printed); otherwise it is removed.
set -euo pipefail

skip() { echo "fresh-debian: SKIPPED: $*"; exit 77; }
here=$(cd "$(dirname "$0")" && pwd)
repo=$(git -C "$here" rev-parse --show-toplevel)
rev=HEAD
keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --keep) keep=1 ;;
    --repo) repo=$2; shift ;;
    --rev) rev=$2; shift ;;
    *) echo "usage: $0 [--keep] [--repo PATH] [--rev REV]" >&2; exit 2 ;;
  esac
  shift
done
[ "$(id -u)" -eq 0 ] || skip "needs root (debootstrap, chroot and mounts)"
commit=$(git -C "$repo" rev-parse --verify "$rev^{commit}")
port=${PEALAB_FRESH_PORT:-24080}

# The host's Debian mirror (as /work-independent as the host's own apt sources are).
mirror=$(sed -n 's/^URIs: *//p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -1)
mirror=${mirror:-$(awk '/^deb /{print $2; exit}' /etc/apt/sources.list 2>/dev/null)}
mirror=${mirror:-http://deb.debian.org/debian}
security=$(sed -n 's/^URIs: *//p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | grep -m1 security || true)
security=${security:-${mirror%/debian}/debian-security}
if ! command -v debootstrap >/dev/null 2>&1; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends debootstrap >/dev/null \
    || skip "debootstrap is not installed and apt-get could not install it"
fi

work=$(mktemp -d /var/tmp/pealab-fresh-debian-XXXXXX)
root=$work/root
mounted=()
cleanup() {
  set +e
  # The server and anything else still running inside the root.
  for p in /proc/[0-9]*; do
    [ "$(readlink "$p/root" 2>/dev/null)" = "$root" ] && kill -9 "${p#/proc/}" 2>/dev/null
  done
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount -R -l "${mounted[i]}"; done
  if [ $keep -eq 1 ]; then
    echo "fresh-debian: root kept at $root"
  elif grep -q " $root/" /proc/self/mounts; then  # never rm -rf through a bind of the host's /dev
    echo "fresh-debian: something is still mounted under $root; not removing $work" >&2
  else
    rm -rf "$work"
  fi
}
trap cleanup EXIT
mnt() { mount "$@" && mounted+=("${!#}"); }

t_start=$(date +%s)
step_t=$t_start
step() {
  local now
  now=$(date +%s)
  printf 'fresh-debian: [%4ds] %s\n' "$((now - t_start))" "$*"
  step_t=$now
}

step "debootstrap --variant=minbase bookworm from $mirror"
debootstrap --variant=minbase bookworm "$root" "$mirror" >"$work/debootstrap.log" 2>&1 \
  || { tail -20 "$work/debootstrap.log"; echo "fresh-debian: FAIL (debootstrap)"; exit 1; }
# What a Debian 12 installation's apt sources hold (debootstrap writes only the main suite).
rm -f "$root/etc/apt/sources.list"
cat >"$root/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: $mirror
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: $security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
# The host's CA bundle, so apt and npm inside trust what the host trusts (a proxy's CA included).
mkdir -p "$root/etc/ssl/certs"
cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/host-ca.crt"
printf 'cafile=/etc/ssl/certs/host-ca.crt\n' >"$root/etc/npmrc"
cp /etc/resolv.conf "$root/etc/resolv.conf"

mnt -t proc proc "$root/proc"
mnt -t sysfs sys "$root/sys"
mnt --rbind /dev "$root/dev"
mount --make-rslave "$root/dev"  # nothing mounted below it inside propagates back to the host
# The repository's object store (a worktree's .git is only a pointer into it).
gitdir=$(git -C "$repo" rev-parse --path-format=absolute --git-common-dir)
mkdir -p "$root/mnt/repo.git"
mnt --bind -o ro "$gitdir" "$root/mnt/repo.git"
in_root() { chroot "$root" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
  LANG=C.UTF-8 TERM=dumb "$@"; }

step "apt-get install make git (nothing else)"
in_root sh -c 'apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends make git' \
  >"$work/apt.log" 2>&1 || { tail -20 "$work/apt.log"; echo "fresh-debian: FAIL (apt-get install make git)"; exit 1; }
in_root sh -c 'git config --global --add safe.directory "*"'
step "git clone (commit ${commit:0:12})"
in_root git clone -q /mnt/repo.git /root/pealab
in_root git -C /root/pealab checkout -q "$commit"
echo "fresh-debian: node before make: $(in_root sh -c 'command -v node || echo none')"

step "make test"
t_test=$(date +%s)
set +e
in_root sh -c 'cd /root/pealab && make test' 2>&1 | tee "$work/make-test.log" | sed 's/^/  | /'
test_rc=${PIPESTATUS[0]}
set -e
test_s=$(( $(date +%s) - t_test ))
summary=$(grep -E '^[0-9]+% tests passed' "$work/make-test.log" | tail -2 | tr '\n' ' ')
node_v=$(in_root node --version 2>/dev/null || echo none)
pw_v=$(in_root node -p "require('/root/pealab/tests/e2e/node_modules/playwright-core/package.json').version" 2>/dev/null || echo none)
step "make test: exit $test_rc after ${test_s}s (${summary:-no ctest summary}); node $node_v, playwright-core $pw_v"

step "make serve PORT=$port"
serve_ok=0
in_root sh -c "cd /root/pealab && exec setsid make serve PORT=$port DB=/tmp/fresh/pealab.db" >"$work/serve.log" 2>&1 &
for _ in $(seq 1 600); do  # the first `make serve` after `make test` rebuilds nothing: seconds
  if in_root curl -sf "http://127.0.0.1:$port/api/health" >"$work/health.json" 2>/dev/null; then serve_ok=1; break; fi
  sleep 1
done
index_ok=0
if [ $serve_ok -eq 1 ]; then
  echo "fresh-debian: /api/health: $(cat "$work/health.json")"
  in_root curl -sf "http://127.0.0.1:$port/" | grep -qi '<html' && index_ok=1
fi
# Stop it: SIGTERM to the server (a clean stop checkpoints the database), then make exits.
for p in /proc/[0-9]*; do
  [ "$(readlink "$p/root" 2>/dev/null)" = "$root" ] || continue
  [ "$(cat "$p/comm" 2>/dev/null)" = "pealab" ] && kill -TERM "${p#/proc/}" 2>/dev/null
done
wait || true
tail -5 "$work/serve.log" | sed 's/^/  | /'
step "make serve: health $([ $serve_ok -eq 1 ] && echo answered || echo 'did not answer'), index $([ $index_ok -eq 1 ] && echo served || echo 'not served')"

total=$(( $(date +%s) - t_start ))
if [ "$test_rc" -eq 0 ] && [ $serve_ok -eq 1 ] && [ $index_ok -eq 1 ]; then
  echo "fresh-debian: PASS in ${total}s (make test ${test_s}s; ${summary}; node $node_v; commit ${commit:0:12})"
  exit 0
fi
echo "fresh-debian: FAIL in ${total}s (make test exit $test_rc; ${summary}; serve health $serve_ok, index $index_ok; commit ${commit:0:12})"
exit 1
