#!/bin/bash
# The CSV without its wall_s column (the only run-dependent one), for byte comparison.
awk -F, -v OFS=, 'NR==1{for(i=1;i<=NF;i++) if($i=="wall_s") w=i} {$w=""; print}' "$1"
