#!/usr/bin/env bash
# The README's promise checked, not assumed: its quick start (scripts/main.sh, then
# scripts/test.sh) run as root in a fresh Debian container, from a fresh clone of this
# repository's HEAD, with nothing installed but the Debian minbase (git first, as the README
# says), and afterwards nothing left in /dev/shm.
#
#   bash scripts/debian-check.sh [trixie|bookworm]      # default trixie (Debian 13)
#
# Root and podman (installed if missing, with debootstrap); the base image is made once with
# debootstrap from this machine's Debian mirror (syrepoe-check:SUITE; `podman rmi` it to start
# over). The container shares the host's network (the mirror, the package index) and its CA
# bundle and pip configuration (what every machine of this kind has); it is --privileged for the
# network-namespace tests. Every line it prints goes to out/debian-check/SUITE/run.log; the
# result is the last line here. About 25 min on trixie (pybullet is compiled for Python 3.13).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
suite="${1:-trixie}"
tag="debian-check"
log() { printf '[%s] %s\n' "$tag" "$*" >&2; }
die() { printf '[%s] error: %s\n' "$tag" "$*" >&2; exit 1; }
case "$suite" in trixie|bookworm) ;; *) die "unknown suite '$suite': trixie (Debian 13) or bookworm (Debian 12)";; esac
[ "$(id -u)" -eq 0 ] || die "run as root (podman, debootstrap and the network-namespace tests need it)"
work="$repo/out/debian-check/$suite"
mkdir -p "$work"
image="localhost/syrepoe-check:$suite"

if ! command -v podman >/dev/null 2>&1 || ! command -v debootstrap >/dev/null 2>&1 || ! command -v runc >/dev/null 2>&1; then
  log "installing podman, runc and debootstrap"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq podman runc debootstrap >/dev/null || die "apt-get install failed"
fi
if [ -z "${CONTAINERS_CONF:-}" ]; then  # the podman settings these machines need (docs/stack.md)
  printf '%s\n' '[containers]' 'default_ulimits = ["nofile=1024:1024", "nproc=1024:1024"]' \
    '[engine]' 'runtime = "runc"' 'cgroup_manager = "cgroupfs"' >"$work/containers.conf"
  export CONTAINERS_CONF="$work/containers.conf"
fi

if ! podman image exists "$image"; then
  mirror="$(awk '/^URIs:/{print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)"
  mirror="${mirror:-http://deb.debian.org/debian}"
  log "making the $suite minbase with debootstrap from $mirror (about a minute)"
  rm -rf "$work/rootfs"
  debootstrap --variant=minbase "$suite" "$work/rootfs" "$mirror" >"$work/debootstrap.log" 2>&1 \
    || { tail -5 "$work/debootstrap.log" >&2; die "debootstrap failed (log: $work/debootstrap.log)"; }
  rm -rf "$work/rootfs"/var/lib/apt/lists/* "$work/rootfs"/var/cache/apt/*.bin
  tar -C "$work/rootfs" --numeric-owner -cf "$work/rootfs.tar" .
  podman import -q --change 'CMD ["bash"]' "$work/rootfs.tar" "$image" >/dev/null || die "podman import failed"
  rm -rf "$work/rootfs" "$work/rootfs.tar"
fi

# what a machine of this kind has beside Debian: the CA of its proxy, pip's configuration and
# the package index on disk (read-only); nothing of this repository's set-up
mounts=(-v "$repo:/mnt/repo:ro")
ca=/etc/ssl/certs/ca-certificates.crt
[ -f "$ca" ] && mounts+=(-v "$ca:/run/host-ca.crt:ro")
for d in /root/.config/pip /opt/wheels /opt/pypi /opt/pypi-more; do [ -e "$d" ] && mounts+=(-v "$d:$d:ro"); done
envs=()
[ -f "$ca" ] && for v in SSL_CERT_FILE PIP_CERT CURL_CA_BUNDLE REQUESTS_CA_BUNDLE; do envs+=(-e "$v=/run/host-ca.crt"); done

log "the README's quick start in a fresh $suite container (log: $work/run.log)"
start=$(date +%s)
set +e
podman run --rm --privileged --network host --shm-size 64m "${mounts[@]}" "${envs[@]}" "$image" bash -c '
  set -euo pipefail
  echo "== $(cat /etc/debian_version), $(uname -m)"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq git >/dev/null
  git clone -q /mnt/repo /root/syrepoe && cd /root/syrepoe
  echo "== bash scripts/main.sh"; t=$(date +%s); bash scripts/main.sh; echo "== main.sh: $(( $(date +%s) - t )) s"
  echo "== bash scripts/test.sh"; t=$(date +%s); bash scripts/test.sh -q -p no:cacheprovider
  echo "== test.sh: $(( $(date +%s) - t )) s"
  left=$(ls /dev/shm | wc -l); echo "== /dev/shm after the run: $left entries"; ls -la /dev/shm
  [ "$left" -eq 0 ]
' >"$work/run.log" 2>&1
status=$?
set -e
took=$(( $(date +%s) - start ))
grep '^== \|passed\|failed' "$work/run.log" | tail -8 >&2 || true
if [ "$status" -eq 0 ]; then
  log "passed on $suite in ${took} s: main.sh, test.sh, nothing left in /dev/shm"
else
  die "failed on $suite (exit $status, after ${took} s): see $work/run.log"
fi
