#!/usr/bin/env bash
# Brings compose.yaml up for real and checks it: builds the image, makes the certificates,
# starts the stack (Docker Compose where a Docker engine runs, else podman-compose), waits
# for every health check, runs episodes through the planner job (each a fresh world), kills
# a service and checks that its restart policy brings it back and the next episode succeeds,
# brings it all down, checks that nothing is left behind, and merges the recording.
#
#   bash scripts/compose-check.sh [--episodes N] [--keep]
#
# --episodes N  planner job runs after the first (default 2), seeds 2, 3, ...
# --keep        keep the work folder (certificates, recording parts) for a look
# The merged recording goes to out/compose-check/compose.rrd; the last line is a JSON summary.
# On a machine without a Docker engine, as root, it installs podman and what it needs
# (podman-compose, runc, the dnsname plugin, debootstrap) and, where no
# registry is reachable, makes the Debian base image with debootstrap. Not part of .ci/run:
# the first image build takes minutes (BENCHMARKS.md says how long).
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
episodes=2 keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes="${2:?--episodes needs a number}"; shift 2 ;;
    --keep) keep=1; shift ;;
    -h|--help) sed -n '2,16p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "compose-check: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
[[ "$episodes" =~ ^[0-9]+$ ]] || { echo "compose-check: --episodes must be a whole number, got $episodes" >&2; exit 2; }

log() { printf '[compose-check] %s\n' "$*" >&2; }
die() { printf '[compose-check] error: %s\n' "$*" >&2; exit 1; }
base="debian:bookworm-slim"  # the Dockerfile's FROM
project="syrepoe-check-$$"
work="$(mktemp -d /tmp/syrepoe-compose.XXXXXX)"
mkdir -p "$work/tls" "$work/recordings" out/compose-check
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
export SYREPOE_PORT="$port" SYREPOE_TLS="$work/tls" SYREPOE_RECORDINGS="$work/recordings"
export SYREPOE_RECORDING_ID="compose-check"

# --- the engine -------------------------------------------------------------------------------
if command -v docker >/dev/null 2>&1 && docker info >/dev/null 2>&1 && docker compose version >/dev/null 2>&1; then
  engine=docker
  compose=(docker compose -p "$project")
else
  engine=podman
  if ! command -v podman >/dev/null 2>&1 || ! command -v podman-compose >/dev/null 2>&1 \
     || [ ! -x /usr/lib/cni/dnsname ]; then
    [ "$(id -u)" -eq 0 ] || die "no Docker engine, and podman/podman-compose are missing: install them (as root)"
    log "installing podman, podman-compose, runc, the dnsname plugin and debootstrap"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq podman podman-compose runc \
      golang-github-containernetworking-plugin-dnsname debootstrap >/dev/null
  fi
  if [ -z "${CONTAINERS_CONF:-}" ]; then
    # without these, crun cannot set the rlimits and cgroups v2 in hybrid mode fail (seen on these machines)
    printf '%s\n' '[containers]' 'default_ulimits = ["nofile=1024:1024", "nproc=1024:1024"]' \
      '[engine]' 'runtime = "runc"' 'cgroup_manager = "cgroupfs"' >"$work/containers.conf"
    export CONTAINERS_CONF="$work/containers.conf"
  fi
  compose=(podman-compose -p "$project")
fi
log "engine: $engine; project $project; router on 127.0.0.1:$port"

cleanup() {
  local rc=$?
  "${compose[@]}" down -t 20 >/dev/null 2>&1 || true
  if [ "$engine" = podman ]; then
    podman ps -aq --filter "name=^${project}_" | xargs -r podman rm -f >/dev/null 2>&1 || true
    podman network rm -f "${project}_default" >/dev/null 2>&1 || true  # podman-compose leaves it
  fi
  if [ "$keep" -eq 1 ]; then log "kept $work"; else rm -rf "$work"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# --- the image --------------------------------------------------------------------------------
if [ "$engine" = podman ] && ! podman image exists "$base"; then
  if ! timeout 60 podman pull -q "docker.io/library/$base" >/dev/null 2>&1; then
    log "no registry reachable: making $base with debootstrap (about a minute)"
    rootfs="$work/rootfs"
    debootstrap --variant=minbase bookworm "$rootfs" "$(awk '/^URIs:/{print $2; exit}' \
      /etc/apt/sources.list.d/debian.sources 2>/dev/null || echo http://deb.debian.org/debian)" >"$work/debootstrap.log" 2>&1 \
      || { tail -5 "$work/debootstrap.log" >&2; die "debootstrap failed (log above)"; }
    rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/*.bin
    tar -C "$rootfs" --numeric-owner -cf "$work/rootfs.tar" .
    podman import -q --change 'CMD ["bash"]' "$work/rootfs.tar" "docker.io/library/$base" >/dev/null
    rm -rf "$rootfs" "$work/rootfs.tar"
  fi
fi
build=(build -t syrepoe:latest .)
# HTTPS from these machines may go through a proxy with its own CA: the build trusts what the host does
if [ "$engine" = podman ] && [ -d /usr/local/share/ca-certificates ]; then
  build=(build -v /usr/local/share/ca-certificates:/usr/local/share/ca-certificates:ro -t syrepoe:latest .)
fi
log "building the image (the first build takes minutes: SWI-Prolog is compiled)"
start=$(date +%s)
"$engine" "${build[@]}" >"$work/build.log" 2>&1 || { tail -20 "$work/build.log" >&2; die "the image build failed (above)"; }
build_seconds=$(( $(date +%s) - start ))
image_mb=$(( $("$engine" image inspect syrepoe:latest --format '{{.Size}}') / 1000000 ))
log "image built in ${build_seconds} s: ${image_mb} MB"

# --- the stack --------------------------------------------------------------------------------
"$engine" run --rm -v "$work/tls:/certs" syrepoe:latest syrepoe certs /certs --hosts router,localhost,127.0.0.1 >/dev/null
container() { "$engine" ps -aq --filter "name=^${project}[_-]$1[_-]1\$"; }
healthy() {  # healthy SERVICE: its health check passes now (podman-compose runs none by itself)
  if [ "$engine" = podman ]; then podman healthcheck run "$(container "$1")" >/dev/null 2>&1
  else [ "$(docker inspect -f '{{.State.Health.Status}}' "$(container "$1")" 2>/dev/null)" = healthy ]; fi
}
wait_healthy() {  # every long-running service healthy within 120 s (the probe itself takes ~1 s)
  local deadline=$(( $(date +%s) + 120 )) s
  for s in router haptics perception reasoner arm; do
    until healthy "$s"; do
      [ "$(date +%s)" -lt "$deadline" ] || die "$s is not healthy after 120 s: $("$engine" logs --tail 3 "$(container "$s")" 2>&1 | tr '\n' ' ')"
      sleep 1
    done
  done
}
report_ok() {  # report_ok LOG: the planner's last report line says success
  grep '^{' "$1" | tail -n 1 | python3 -c 'import json, sys; r = json.loads(sys.stdin.read() or "{}"); sys.exit(not r.get("success"))'
}

log "compose up (the planner job runs the first episode, seed 1)"
"${compose[@]}" up -d >"$work/up.log" 2>&1 || { tail -20 "$work/up.log" >&2; die "compose up failed (above)"; }
wait_healthy
log "every health check passes"
# from the host, through the published port: the observer's certificate sees the stack, a
# session without one is refused
from_host() { "$engine" run --rm --network host -v "$work/tls:/certs:ro" syrepoe:latest syrepoe-alive arm \
                --router "tls/127.0.0.1:$port" --timeout 5 "$@" >/dev/null 2>&1; }
from_host --tls /certs || die "the stack is not reachable from the host at tls/127.0.0.1:$port with the observer's certificate"
if from_host; then die "a session without a certificate reached the stack at 127.0.0.1:$port"; fi
log "from the host: the observer's certificate is let in at 127.0.0.1:$port, a session without one is not"
planner="$(container planner)"
first_rc="$("$engine" wait "$planner" | tail -n 1)"
"$engine" logs "$planner" >"$work/episode-1.log" 2>&1
succeeded=0 ran=1
if [ "$first_rc" = 0 ] && report_ok "$work/episode-1.log"; then succeeded=1
else log "episode 1 failed (exit $first_rc): $(tail -n 2 "$work/episode-1.log")"; fi

run_episode() {  # run_episode SEED: one run of the planner job; 0 if its episode succeeded
  local out="$work/episode-$1.log" rc=0
  SYREPOE_SEED="$1" "${compose[@]}" run --rm --no-deps planner >"$out" 2>&1 || rc=$?
  ran=$((ran + 1))
  if [ "$rc" -eq 0 ] && report_ok "$out"; then succeeded=$((succeeded + 1)); return 0; fi
  log "episode with seed $1 failed (exit $rc): $(tail -n 2 "$out")"
  return 1
}
for ((i = 2; i < episodes + 2; i++)); do run_episode "$i" || true; done

# a service killed is started again by its restart policy, and the stack goes on
log "killing the arm: its restart policy must bring it back"
restart_ok=false
restart_count() { "$engine" inspect -f '{{.RestartCount}}' "$(container arm)" 2>/dev/null || echo 0; }
before="$(restart_count)"
# a crash, not a stop: the runtime restarts no container that `kill` stopped, so the arm's
# process itself is killed, from the host
kill -KILL "$("$engine" inspect -f '{{.State.Pid}}' "$(container arm)")"
deadline=$(( $(date +%s) + 60 ))
until [ "$(restart_count)" -gt "$before" ]; do  # the runtime's restart, seen in its counter
  [ "$(date +%s)" -lt "$deadline" ] || die "the arm was not restarted within 60 s of its SIGKILL"
  sleep 0.2
done
wait_healthy
run_episode $((episodes + 2)) && restart_ok=true
restarts="$(restart_count)"

# --- down, nothing left -----------------------------------------------------------------------
"${compose[@]}" down -t 20 >"$work/down.log" 2>&1 || { tail -5 "$work/down.log" >&2; die "compose down failed"; }
[ "$engine" = podman ] && podman network rm -f "${project}_default" >/dev/null 2>&1 || true
left="$("$engine" ps -aq --filter "name=^${project}" | wc -l)"
networks="$("$engine" network ls -q --filter "name=^${project}" | wc -l)"
[ "$left" -eq 0 ] && [ "$networks" -eq 0 ] || die "compose down left $left containers and $networks networks of $project"
log "down: no container and no network of $project left"
parts="$(ls "$work/recordings" | tr '\n' ' ')"
"$engine" run --rm -v "$work/recordings:/recordings" syrepoe:latest syrepoe merge /recordings --out /recordings/compose.rrd \
  --recording-id "$SYREPOE_RECORDING_ID" >&2 || die "merging the recording's parts ($parts) failed"
cp "$work/recordings/compose.rrd" out/compose-check/compose.rrd
log "recording: out/compose-check/compose.rrd (parts: $parts)"

printf '{"engine": "%s", "build_seconds": %d, "image_mb": %d, "episodes": %d, "succeeded": %d, "restart_ok": %s, "arm_restarts": "%s", "recording": "out/compose-check/compose.rrd"}\n' \
  "$engine" "$build_seconds" "$image_mb" "$ran" "$succeeded" "$restart_ok" "$restarts"
[ "$succeeded" -eq "$ran" ] && [ "$restart_ok" = true ]
