#!/usr/bin/env bash
# The horizon study: for each scenario and BRT backend, `zonoreach sweep --study horizon` over the
# study's grid of starts (one policy per setting: the paper's, each horizon setting changed alone,
# then the adaptive plan's settings; the grid backend runs a subset, its runs being about 100
# times slower: about 30 minutes on two cores, against two minutes for the exact backend), each
# start's minimum time as the reference. Writes OUT/<scenario>-<backend>/{sweep.csv,sweep.json,
# sweep.svg} and prints each table; benches/studies/summarise.py prints the figures quoted in the
# book from the csv files.
#
#   cargo build --release --workspace && bash benches/studies/horizon.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
Z=target/release/zonoreach
OUT=${1:-out/horizon-study}
for sc in double-integrator pendulum dubins; do
  for brt in exact grid; do
    echo "== $sc, $brt backend"
    "$Z" sweep "$sc" --study horizon --brt "$brt" --out "$OUT/$sc-$brt"
  done
done
