#!/usr/bin/env bash
# The main job on the paper's case study: keygen -> design (signed) -> check
# -> synthesize -> check-controller (ours and SCOTS's) -> simulate -> report -> export.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PYTHON:-.venv/bin/python}
OUT=${OUT:-out/road_traffic}
SPEC=examples/road_traffic/network.toml
certify() { "$PY" -m certify "$@"; }
mkdir -p "$OUT"
[ -f "$OUT/keys/certify.key" ] || certify keygen "$OUT/keys"
echo "== design (Algorithm 1, precision 4/5, grid 1/10)"
certify design "$SPEC" --precision 4/5 --eta-x 1/10 --key "$OUT/keys/certify.key" -o "$OUT/case.cert"
echo "== check the certificate"
certify check "$OUT/case.cert" --pub "$OUT/keys/certify.pub"
echo "== synthesize local safety controllers (a Dask LocalCluster, one worker per core)"
certify synthesize "$SPEC" --cert "$OUT/case.cert" --out "$OUT/controllers"
echo "== check every controller file against the certificate (the node it names)"
for f in "$OUT"/controllers/*.json; do
  [ "$(basename "$f")" = manifest.json ] && continue   # the store's index, not a controller
  certify check-controller "$OUT/case.cert" "$f" --pub "$OUT/keys/certify.pub"
done
SCOTS=tests/data/controllers/traffic_g1_odd_eta0.1.scs   # written by SCOTS v0.2
if [ -f "$SCOTS" ]; then
  echo "== check the controller SCOTS wrote for a G1 odd cell"
  certify check-controller "$OUT/case.cert" --cell G1:3 "$SCOTS" --pub "$OUT/keys/certify.pub"
fi
echo "== simulate the closed loop"
certify simulate "$SPEC" --cert "$OUT/case.cert" --controllers "$OUT/controllers" \
  --cells 20 --steps 60 --seed 1 --plot "$OUT/trajectories.png"
echo "figure: $OUT/trajectories.png"
echo "== check the whole store at once: every node, against the file its manifest names"
certify check-controller "$OUT/case.cert" "$OUT/controllers" --pub "$OUT/keys/certify.pub"
echo "== the trajectories, for the report"
certify simulate "$SPEC" --cert "$OUT/case.cert" --controllers "$OUT/controllers" \
  --cells 20 --steps 60 --seed 1 --trajectories "$OUT/trajectories.json" >/dev/null
echo "== report: what was proven, as one HTML page"
certify report "$OUT/case.cert" --pub "$OUT/keys/certify.pub" --controllers "$OUT/controllers" \
  --simulation "$OUT/trajectories.json" -o "$OUT/report.html"
echo "== export the checked controller of G1's odd cells as a C header"
certify export "$OUT/controllers/G1.odd.json" --cert "$OUT/case.cert" \
  --pub "$OUT/keys/certify.pub" --format c --prefix g1_odd -o "$OUT/g1_odd.h"
echo "report: $OUT/report.html   C header: $OUT/g1_odd.h"
