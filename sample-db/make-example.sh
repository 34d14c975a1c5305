#!/usr/bin/env bash
# Rebuilds sample-db/example.choreo from sample-db/example-path.json and clips of the sample
# database. Clips are referenced by content hash, so run this after `choreo db build-sample`.
# Usage: bash sample-db/make-example.sh [path/to/choreo]
set -euo pipefail
cd "$(dirname "$0")/.."
choreo=${1:-choreo}
"$choreo" --db sample-db/choreo.sqlite compose new \
  --path sample-db/example-path.json \
  --clip 60_02@0:2-10 --clip 05_06@8.5 --clip 93_04@15.5 --clip 05_16@20 --clip 19_15@24.9:0-6 \
  --name "Salsa to ballet, along an S" \
  --out sample-db/example.choreo
