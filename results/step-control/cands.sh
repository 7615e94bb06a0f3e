#!/usr/bin/env bash
# The candidate settings on every packing (references are run separately).
B=$1
for p in s3k_z4_lognormal s3k_z6_lognormal s3k_z4_mono s3k_z6_mono; do
  ./run.sh $B strain_8e-3_cg1e-4_2K $p '{"quasi_static": {"step_control": "strain", "max_step_strain": 8e-3, "max_dT_per_step_K": 2, "cg_tolerance": 1e-4, "preconditioner": "block_jacobi"}, "stop": {"density": 0.90}}'
  for tol in 1e-3 3e-4 1e-4; do
    ./run.sh $B error_${tol}_cg1e-4 $p '{"quasi_static": {"step_control": "error", "error_tolerance": '$tol', "max_dT_per_step_K": 0, "cg_tolerance": 1e-4, "preconditioner": "block_jacobi"}, "stop": {"density": 0.90}}'
  done
  ./run.sh $B error_3e-4_cg1e-4_2K $p '{"quasi_static": {"step_control": "error", "error_tolerance": 3e-4, "max_dT_per_step_K": 2, "cg_tolerance": 1e-4, "preconditioner": "block_jacobi"}, "stop": {"density": 0.90}}'
  ./run.sh $B error_3e-4_cg1e-4_cholesky $p '{"quasi_static": {"step_control": "error", "error_tolerance": 3e-4, "max_dT_per_step_K": 0, "cg_tolerance": 1e-4, "preconditioner": "cholesky"}, "stop": {"density": 0.90}}'
done
