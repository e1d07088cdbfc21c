#!/usr/bin/env bash
# The paper's offline experiments the paper's way (no normalisation, positions in metres,
# 5 seeds x 1000 epochs), one task and variant per part. Each part's Table I, Fig. 4 and
# Fig. 5 results are written to docs/results/paper-way/parts/ and a finished part is
# skipped, so the grid runs over several sittings; `teleop-study eval merge` assembles them.
#   TASKS="bottle2shelf openbox" VARIANTS="scl ae" MAPS=DIR bash scripts/paper-way-grid.sh
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-../shared/data/robottasks9}
MAPS=${MAPS:?set MAPS to a folder for the trained maps (kept between parts)}
# the parts record MAPS (and their plots' paths): a path relative to the checkout keeps
# this machine's layout out of the results
case "$MAPS" in /*) echo "paper-way-grid.sh: give MAPS relative to the checkout (e.g. ../paper-grid/maps), not $MAPS" >&2; exit 2;; esac
TASKS=${TASKS:-bottle2shelf openbox platestandingtolying pouring scoop}
VARIANTS=${VARIANTS:-scl ae ae_loss noah noah_loss}
PARTS=docs/results/paper-way/parts
mkdir -p "$PARTS" "$MAPS"
PAPER_WAY=(--normalise none --position-scale 0.01 --maps "$MAPS")
for task in $TASKS; do
  for variant in $VARIANTS; do
    part="$PARTS/$task.$variant"
    [ -f "$part.simteleop.json" ] && { echo "done already: $task $variant"; continue; }
    echo "== $task $variant: $(date -u +%FT%TZ)"
    .venv/bin/teleop-study eval regression --data "$DATA" --tasks "$task" --variants "$variant" \
      "${PAPER_WAY[@]}" --json "$part.regression.json"
    .venv/bin/teleop-study eval linearity --data "$DATA" --tasks "$task" --variants "$variant" \
      "${PAPER_WAY[@]}" --plot "$MAPS/linearity.$task.$variant.png" --json "$part.linearity.json"
    .venv/bin/teleop-study eval simteleop --data "$DATA" --tasks "$task" --variants "$variant" \
      "${PAPER_WAY[@]}" --norms 0.25 0.5 1 1.5 2 3 4 --plot "$MAPS/simteleop.$task.$variant.png" \
      --json "$part.simteleop.json"
  done
done
