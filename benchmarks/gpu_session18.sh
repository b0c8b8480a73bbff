#!/usr/bin/env bash
# Session 18 on a card. Parts, several in one call as a string:
#   t  the CUDA test suite (8 workers) on the tree with the compensated drift
#   f  the Poiseuille channel's implicit solvers in float32 at L/dx = 80, with the
#      compensated drift (compensated=true) and without: the cross-flow that float32
#      positions leave (0.075-0.10 before; tolerance 0.01)
#   i  the 3D tank's IISPH at H/dx = 80 in float32 with the compensated drift (floor
#      -1.02 % without, -0.97 % in float64; tolerance 1 %)
# Logs under $OUT.
source "$(dirname "$0")/gpu_setup.sh"
for part in $(echo "$what" | grep -o .); do
  case "$part" in
    t) cuda_tests ;;
    f) for solver in iisph pcisph; do
         for comp in true false; do
           [ "$(left)" -lt 60 ] && { echo "== poiseuille $solver $comp skipped"; continue; }
           timeout $(( $(left) - 5 )) python benchmarks/case_options.py --backend cuda \
             --case poiseuille-2d --solver $solver --dtype float32 --resolutions 80 \
             --sim compensated=$comp > "$OUT/poiseuille-$solver-float32-compensated-$comp.txt" 2>&1
           echo "== poiseuille $solver $comp exit $?"
           grep '^{' "$OUT/poiseuille-$solver-float32-compensated-$comp.txt" | cut -c1-500
         done
       done ;;
    i) [ "$(left)" -lt 200 ] && { echo "== 3d iisph skipped"; continue; }
       timeout $(( $(left) - 5 )) python benchmarks/case_options.py --backend cuda \
         --case hydrostatic-3d --solver iisph --dtype float32 \
         --resolutions 80 > "$OUT/hydrostatic-3d-iisph-float32-compensated.txt" 2>&1
       echo "== 3d iisph exit $?"; grep '^{' "$OUT/hydrostatic-3d-iisph-float32-compensated.txt" | cut -c1-500 ;;
    *) echo "unknown part $part"; exit 2 ;;
  esac
done
echo "elapsed $(( $(date +%s) - T0 )) s"
