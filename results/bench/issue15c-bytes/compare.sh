#!/bin/bash
# usage: compare.sh OLD NEW KIND: KIND packs compares every .sinp by sinp-hash.py (all bytes but
# the time_s.* metadata); KIND sims compares every CSV without its wall_s column and every
# final .sinp byte for byte.
H=$(dirname "$0")
if [ "$3" = packs ]; then
  for f in "$1"/*.sinp; do b=$(basename "$f")
    a=$("$H"/sinp-hash.py "$f" | cut -c1-64); n=$("$H"/sinp-hash.py "$2/$b" | cut -c1-64)
    [ "$a" = "$n" ] && echo "same $b $a" || echo "DIFF $b"; done
else
  for f in "$1"/*.csv; do b=$(basename "$f")
    cmp -s <("$H"/csv-nowall.sh "$f") <("$H"/csv-nowall.sh "$2/$b") && echo "same $b ($(($(wc -l < "$f") - 1)) samples)" || echo "DIFF $b"; done
  for f in "$1"/*-final.sinp; do b=$(basename "$f")
    cmp -s "$f" "$2/$b" && echo "same $b $(sha256sum < "$f" | cut -c1-64)" || echo "DIFF $b"; done
fi
