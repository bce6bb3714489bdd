#!/bin/bash
# runs the cases of one Re_p in order (single particles first, then seed by seed)
re=$1
for c in $(ls cases | grep "^re${re}_single"; ls cases | grep "^re${re}_s[0-9]" | sort -V); do
  n=${c%.toml}
  [ -f runs/$n/summary.json ] && continue
  ../../../target/release/sedlbm run cases/$c --out runs/$n --json-log > logs/$n.jsonl 2>&1
done
