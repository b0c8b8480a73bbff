#!/usr/bin/env bash
# Session 19's card work (run in session 20 if not before). Parts, several in one call
# as a string:
#   t  the CUDA test suite (8 workers): the tree of sessions 18-19, with PCISPH's Adami
#      walls (CPU = CUDA) that no card has run yet
#   a  the 3D tank's PCISPH at H/dx = 80, float32, walls "adami" and the default: does
#      the floor stay within 0.5-1 % (default -0.59 % on the H100; quick runs at 16 read
#      -1.01 % with Adami walls against -0.47 %)?
#   f  the Poiseuille channel's PCISPH in float32 at L/dx = 80 with the compensated drift
#      (its prediction now compensated too) and without
#   i  the 3D tank's IISPH at H/dx = 80 in float32 with the compensated drift (session
#      18's part i was written when the compensation was on by default)
# Logs under $OUT.
source "$(dirname "$0")/gpu_setup.sh"
case_run() {  # log name, least seconds it needs, arguments of case_options.py
  local tag=$1 secs=$2; shift 2
  [ "$(left)" -lt "$secs" ] && { echo "== $tag skipped: $(left) s left"; return; }
  timeout $(( $(left) - 5 )) python benchmarks/case_options.py --backend cuda "$@" \
    > "$OUT/$tag.txt" 2>&1
  echo "== $tag exit $?"; grep '^{' "$OUT/$tag.txt" | cut -c1-600
}
for part in $(echo "$what" | grep -o .); do
  case "$part" in
    t) cuda_tests ;;
    a) for walls in adami hydrostatic_mirror; do
         case_run "hydrostatic-3d-pcisph-walls-$walls" 150 --case hydrostatic-3d \
           --solver pcisph --dtype float32 --resolutions 80 --option "walls=\"$walls\""
       done ;;
    f) for comp in true false; do
         case_run "poiseuille-pcisph-float32-compensated-$comp" 60 --case poiseuille-2d \
           --solver pcisph --dtype float32 --resolutions 80 --sim compensated=$comp
       done ;;
    i) case_run hydrostatic-3d-iisph-float32-compensated 200 --case hydrostatic-3d \
         --solver iisph --dtype float32 --resolutions 80 --sim compensated=true ;;
    *) echo "unknown part $part"; exit 2 ;;
  esac
done
echo "elapsed $(( $(date +%s) - T0 )) s"
