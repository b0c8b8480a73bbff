#!/usr/bin/env bash
# What session 16 left for a card (and session 17's float64 question). Parts, several in one call as a string:
#   t  the CUDA test suite (8 workers): session 16 changed host code every backend runs
#      (a run's record names its kernel and water; the escape message's speeds)
#   w  WCSPH in the Martin & Moyce column with the laboratory's viscosity (nu = wall_nu
#      = 2.6e-5 m^2/s) and the walls' artificial viscosity kept (wall_alpha = 0.02; with
#      0 session 16 found a jet up the back wall), a/dx = 200 and 400: the front and
#      height with resolved floor friction, WCSPH's numbers beside IISPH's
#   p  the 3D tank's PCISPH at H/dx = 80 with max_error 0.005 in float64 (in float32 it
#      threw a particle out at 0.89 s; on the CPU at 40 in float64 it read the floor
#      +0.002 %, the bottom -0.16 %)
#   i  the 3D tank's IISPH at H/dx = 80 in float64 with the case's settings: is its floor
#      (-1.02 % in float32, tolerance 1 %) float32 rounding?
#   f  the Poiseuille channel's implicit solvers in float64 at L/dx = 80 (float32 fails
#      the cross-flow there: the positions' rounding, validation/README.md)
#   r  the Buchner impact with IISPH's unrelaxed density source (relaxation = 1; the
#      default 0.3 delays the impact on the CPU: 0.443 -> 0.239 in t* at H/dx = 40),
#      H/dx = 40 to 320 (environment: RELAX, the relaxation, default 1.0; RES, the
#      resolutions, default "40 80 160 320")
#   3  the 3D tank's WCSPH lattice at H/dx = 60 (1 s), cubic spline and Wendland C2
# Logs under $OUT.
source "$(dirname "$0")/gpu_setup.sh"
for part in $(echo "$what" | grep -o .); do
  case "$part" in
    t) cuda_tests ;;
    w) [ "$(left)" -lt 120 ] && { echo "== viscous wcsph skipped"; continue; }
       timeout $(( $(left) - 5 )) python benchmarks/wall_friction.py --backend cuda \
         --case dam-break-2d --wall-alpha 0.02 --nu 2.6e-5 --solver wcsph \
         --resolutions 200 400 > "$OUT/dam-break-viscous-wcsph.txt" 2>&1
       echo "== viscous wcsph exit $?"; grep '^{' "$OUT/dam-break-viscous-wcsph.txt" | cut -c1-400 ;;
    p) [ "$(left)" -lt 200 ] && { echo "== 3d pcisph skipped"; continue; }
       timeout $(( $(left) - 5 )) python benchmarks/case_options.py --backend cuda \
         --case hydrostatic-3d --solver pcisph --option max_error=0.005 --dtype float64 \
         --resolutions 80 > "$OUT/hydrostatic-3d-pcisph-float64.txt" 2>&1
       echo "== 3d pcisph exit $?"; grep '^{' "$OUT/hydrostatic-3d-pcisph-float64.txt" | cut -c1-500 ;;
    i) [ "$(left)" -lt 200 ] && { echo "== 3d iisph skipped"; continue; }
       timeout $(( $(left) - 5 )) python benchmarks/case_options.py --backend cuda \
         --case hydrostatic-3d --solver iisph --dtype float64 \
         --resolutions 80 > "$OUT/hydrostatic-3d-iisph-float64.txt" 2>&1
       echo "== 3d iisph exit $?"; grep '^{' "$OUT/hydrostatic-3d-iisph-float64.txt" | cut -c1-500 ;;
    f) for solver in iisph pcisph; do
         [ "$(left)" -lt 90 ] && { echo "== poiseuille $solver skipped"; continue; }
         timeout $(( $(left) - 5 )) python benchmarks/case_options.py --backend cuda \
           --case poiseuille-2d --solver $solver --dtype float64 --resolutions 80 \
           > "$OUT/poiseuille-$solver-float64.txt" 2>&1
         echo "== poiseuille $solver exit $?"; grep '^{' "$OUT/poiseuille-$solver-float64.txt" | cut -c1-500
       done ;;
    r) [ "$(left)" -lt 120 ] && { echo "== buchner relaxation skipped"; continue; }
       timeout $(( $(left) - 5 )) python benchmarks/case_options.py --backend cuda \
         --case dam-break-wall-pressure-2d --solver iisph --option relaxation=${RELAX:-1.0} \
         --resolutions ${RES:-40 80 160 320} > "$OUT/buchner-iisph-relaxation-${RELAX:-1.0}.txt" 2>&1
       echo "== buchner relaxation exit $?"; grep '^{' "$OUT/buchner-iisph-relaxation-${RELAX:-1.0}.txt" | cut -c1-420 ;;
    3) lattice 3 120 --dim 3 --res 60 --t-end 1.0 --window 0.3 --dtype float32
       lattice 3 200 --dim 3 --res 60 --t-end 1.0 --window 0.3 --dtype float32 \
         --kernel wendland_c2 --h-factor 2.0 ;;
    *) echo "unknown part $part"; exit 2 ;;
  esac
done
echo "elapsed $(( $(date +%s) - T0 )) s"
