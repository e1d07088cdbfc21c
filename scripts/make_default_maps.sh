#!/usr/bin/env bash
# Remake the study's default maps (maps/) from the project's scripted demonstrations:
# 32 demonstrations of the cup task, then NOAH, AE (Loss) and SCL, 500 epochs each.
# Takes a few minutes on 2 cores. Deterministic for the seeds below.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -d ../shared/menagerie ]; then export MENAGERIE_ROOT="${MENAGERIE_ROOT:-$(cd ../shared/menagerie && pwd)}"; fi
TS=.venv/bin/teleop-study
mkdir -p maps
$TS demos generate --n 32 --seed 0 --out maps/demos.npz --json maps/demos.json
# NOAH's bundled map has the two-layer state network (trained before the paper's one layer
# became the default): --sizes keeps this script remaking the maps that are bundled.
for variant in noah ae_loss scl; do
  $TS train --data maps/demos.npz --variant "$variant" --epochs 500 --seed 0 --out "maps/$variant" \
    --sizes noah.feature_layers=2 --json "maps/$variant/train.json"
done
