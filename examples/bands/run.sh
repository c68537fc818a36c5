#!/usr/bin/env bash
# Rooms with their own comfort bands: design (signed) -> check -> synthesize
# -> check-controller -> simulate. OUT (default out/bands) can be set.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PYTHON:-.venv/bin/python}
OUT=${OUT:-out/bands}
certify() { "$PY" -m certify "$@"; }
mkdir -p "$OUT"
cp examples/bands/bands.toml examples/bands/rooms.csv examples/bands/links.csv "$OUT"/
[ -f "$OUT/keys/certify.key" ] || certify keygen "$OUT/keys"
echo "== design (precision 10, heater quantized to 1/2)"
certify design "$OUT/bands.toml" --precision 10 --eta-u 1/2 --key "$OUT/keys/certify.key" \
  -o "$OUT/bands.cert" | tail -n 3
echo "== check the certificate (its tables beside it)"
certify check "$OUT/bands.cert" --pub "$OUT/keys/certify.pub" | tail -n 1
echo "== synthesize a safety controller per room, each on its own band"
certify synthesize "$OUT/bands.cert" --pub "$OUT/keys/certify.pub" --out "$OUT/controllers" \
  --workers 0
echo "== check every controller against its own room's sets"
certify check-controller "$OUT/bands.cert" "$OUT/controllers" --pub "$OUT/keys/certify.pub" \
  | tail -n 1
echo "== simulate 40 steps"
certify simulate "$OUT/bands.toml" --cert "$OUT/bands.cert" --controllers "$OUT/controllers" \
  --steps 40 --plot "$OUT/bands.png"
