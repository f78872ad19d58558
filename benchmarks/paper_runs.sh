#!/usr/bin/env bash
# The paper's set-ups at a_p = 5 mm, N = 2000, to t = 5 ms, a few replicas each, then the analysis.
# Usage: benchmarks/paper_runs.sh [REPLICAS] [OUT]   (default 3 replicas into runs/paper)
# Wall times go to OUT/wall_times.txt; docs/performance.md and docs/results.md quote them.
set -euo pipefail
replicas=${1:-3}
out=${2:-runs/paper}
mkdir -p "$out"
for setup in circle rectangle triangle; do
  for ((r = 0; r < replicas; r++)); do
    dir="$out/$setup-5mm-r$r"
    [ -f "$dir/manifest.json" ] && grep -q '"state": "finished"' "$dir/manifest.json" && continue
    start=$(date +%s.%N)
    if [ -d "$dir" ]; then
      powdercloud run --resume "$dir" --quiet
    else
      powdercloud run "$setup" --a-p-mm 5 --replica "$r" --out "$dir" --quiet
    fi
    echo "$setup replica $r: $(echo "$(date +%s.%N) - $start" | bc) s" >> "$out/wall_times.txt"
  done
done
powdercloud analyze "$out"/*-5mm-r* --out "$out/analysis"
