#!/usr/bin/env bash
# Quick start, part 1: set everything up, then run the main job: one full-stack episode
# (router + five services over Zenoh, the kinematic world) on the paper's partly full
# shelf. Extra arguments go to `syrepoe episode` (e.g. --random --seed 7 --rows 2 --depth 5).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$repo/scripts/setup.sh"
cd "$repo"
if [ "$#" -eq 0 ]; then set -- --initial ".xx,x.." --seed 1; fi
exec "$repo/.venv/bin/syrepoe" episode --log-dir "$repo/out/episode" "$@"
