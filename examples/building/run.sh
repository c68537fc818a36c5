#!/usr/bin/env bash
# The building: generate -> design (signed) -> check -> synthesize ->
# check-controller -> simulate. ROOMS (default 1000), SEED and OUT can be
# set in the environment. Up to 4096 rooms the plain-node form is used and
# every step runs; above, the table form (rooms.csv, links.csv), and the
# run stops after the check: synthesis of that many rooms is for a cluster
# (certify synthesize ... --scheduler ADDRESS). DERIVE=1 writes the classes
# without gains (generate.py --derive-gains): certify derives and proves them.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PYTHON:-.venv/bin/python}
ROOMS=${ROOMS:-1000}
SEED=${SEED:-0}
OUT=${OUT:-out/building}
certify() { "$PY" -m certify "$@"; }
mkdir -p "$OUT"
FORM=--inline
[ "$ROOMS" -le 4096 ] || FORM=
GAINS=
[ -z "${DERIVE:-}" ] || GAINS=--derive-gains
echo "== generate $ROOMS rooms (seed $SEED)"
"$PY" examples/building/generate.py --rooms "$ROOMS" --seed "$SEED" --out "$OUT" $FORM $GAINS
[ -f "$OUT/keys/certify.key" ] || certify keygen "$OUT/keys"
echo "== design (Algorithm 1, sparse method, precision 1)"
certify design "$OUT/building.toml" --precision 1 --key "$OUT/keys/certify.key" \
  -o "$OUT/building.cert" | tail -n 3
echo "== check the certificate (the tables, if any, are found beside it)"
certify check "$OUT/building.cert" --pub "$OUT/keys/certify.pub" | tail -n 1
[ -n "$FORM" ] || exit 0
echo "== synthesize a safety controller per room"
certify synthesize "$OUT/building.toml" --cert "$OUT/building.cert" --out "$OUT/controllers" \
  | tail -n 2
echo "== check every controller against the certificate"
certify check-controller "$OUT/building.cert" "$OUT/controllers" \
  --pub "$OUT/keys/certify.pub" | tail -n 1
echo "== simulate the closed loop"
certify simulate "$OUT/building.toml" --cert "$OUT/building.cert" \
  --controllers "$OUT/controllers" --steps 30 --seed 1 --json
