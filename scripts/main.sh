#!/usr/bin/env bash
# Quick start, part 1: set everything up, then run the main job.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$repo/scripts/setup.sh"
exec "$repo/.venv/bin/syrepoe" demo "$@"
