#!/usr/bin/env bash
# Quick start, part 1: set everything up, then run the main job: one full-stack episode
# (router + five services over Zenoh) in the PyBullet world: a Franka Panda stocks the
# paper's partly full shelf. It leaves a Rerun recording in out/episode/episode.rrd.
# Extra arguments go to `syrepoe episode` (e.g. --random --seed 7 --rows 2 --depth 5,
# or --world kinematic).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$repo/scripts/setup.sh"
cd "$repo"
world=(--world pybullet)
start=(--initial ".xx,x.." --seed 1)  # the paper's partly full shelf, unless the arguments say otherwise
for a in "$@"; do
  case "$a" in
    --world) world=() ;;
    --initial|--initial=*|--random) start=() ;;
  esac
done
set -- "${start[@]}" "$@"
exec "$repo/.venv/bin/syrepoe" episode "${world[@]}" --log-dir "$repo/out/episode" "$@"
