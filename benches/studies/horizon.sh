#!/usr/bin/env bash
# The horizon study: for each scenario and BRT backend, one `zonoreach sweep` over the start
# grid with one policy per setting (the paper's, then each horizon setting changed alone, then
# the adaptive plan's settings), each start's minimum time as the reference. The grid backend
# runs a subset of the settings (its runs are about 100 times slower: about 20 minutes on two
# cores for this subset, against one minute for the exact backend's full set). Writes
# OUT/<scenario>-<backend>/{sweep.csv,sweep.json,sweep.svg} and prints each table;
# benches/studies/summarise.py prints the figures quoted in the README from the csv files.
#
#   cargo build --release --workspace && bash benches/studies/horizon.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
Z=target/release/zonoreach
OUT=${1:-out/horizon-study}
declare -A STARTS=(
  [double-integrator]='grid:-1,1,20;-1,1,20'
  [pendulum]='grid:-0.35,0.35,8;-0.6,0.6,5'
  [dubins]='grid:-3,3,5;-3,3,5;-3.1416,1.5708,4'
)
declare -A K=([double-integrator]=50 [pendulum]=15 [dubins]=40)
for sc in double-integrator pendulum dubins; do
  k=${K[$sc]}
  P=(--policy paper:zonoreach)
  for kk in $((k / 2)) $((k * 2)); do P+=(--policy "k$kk:zonoreach@zonoreach.k=$kk"); done
  for nc in 1 2 10 $((k < 20 ? k : 20)); do P+=(--policy "nc$nc:zonoreach@zonoreach.n_c=$nc"); done
  P+=(--policy brtf05:zonoreach@zonoreach.brt_horizon_factor=0.5)
  P+=(--policy brtf2:zonoreach@zonoreach.brt_horizon_factor=2)
  for r in 0.01 0.05; do
    P+=(--policy "ir${r/./}:zonoreach@zonoreach.intermediate_radius=$r@zonoreach.exact_intermediate_radius=$r")
  done
  for s in 2 4 16 64; do P+=(--policy "stretch$s:zonoreach@zonoreach.frt_stretch=$s"); done
  P+=(--policy last:zonoreach@zonoreach.target_set=last)
  P+=(--policy plan:zonoreach@zonoreach.approach=plan)
  P+=(--policy "stretch16-last-plan:zonoreach@zonoreach.frt_stretch=16@zonoreach.target_set=last@zonoreach.approach=plan")
  R=frt_model=rollout@zonoreach.frt_stretch=16
  P+=(--policy "rollout16:zonoreach@zonoreach.$R")
  P+=(--policy "rollout16-plan:zonoreach@zonoreach.$R@zonoreach.approach=plan")
  P+=(--policy "rollout16-plan-patient:zonoreach@zonoreach.$R@zonoreach.approach=plan@zonoreach.unreachable_patience=1000000")
  G=(--policy paper:zonoreach --policy "k$((k * 2)):zonoreach@zonoreach.k=$((k * 2))")
  G+=(--policy nc10:zonoreach@zonoreach.n_c=10)
  for s in 4 16; do G+=(--policy "stretch$s:zonoreach@zonoreach.frt_stretch=$s"); done
  G+=(--policy last:zonoreach@zonoreach.target_set=last)
  G+=(--policy plan:zonoreach@zonoreach.approach=plan)
  G+=(--policy "rollout16-plan:zonoreach@zonoreach.$R@zonoreach.approach=plan")
  echo "== $sc, exact backend"
  "$Z" sweep "$sc" --starts "${STARTS[$sc]}" --brt exact "${P[@]}" --out "$OUT/$sc-exact"
  echo "== $sc, grid backend"
  "$Z" sweep "$sc" --starts "${STARTS[$sc]}" --brt grid "${G[@]}" --out "$OUT/$sc-grid"
done
