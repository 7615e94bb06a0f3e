#!/usr/bin/env bash
# usage: run.sh BIN LABEL PACKING PARAMS_JSON  -> LABEL__PACKING.csv and .time
bin=$1; label=$2; pk=$3; params=$4
echo "$params" > "${label}__${pk}.json"
/usr/bin/time -f "%e %U" -o "${label}__${pk}.time" ./$bin simulate --packing $pk.sinp --params "${label}__${pk}.json" --out "${label}__${pk}.csv" > "${label}__${pk}.log" 2>&1
