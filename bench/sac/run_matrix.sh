#!/usr/bin/env bash
# Runs the SAC update benchmark under each BLAS and thread setting, and the PyTorch eager peer.
# Usage: bench/sac/run_matrix.sh [build-dir]   (default: build)
# The reference BLAS is selected per process with LD_LIBRARY_PATH (no system change); the bench
# prints which libblas it actually loaded.
set -euo pipefail
build=${1:-build}
bench="$build/bin/bench_sac"
ref_blas=/usr/lib/x86_64-linux-gnu/blas
args=(--benchmark_filter='BM_Sac(Update|ValueOnly)/' --benchmark_repetitions=5
      --benchmark_report_aggregates_only=true)
run() {
  echo "== $*"
  env "$@" "$bench" "${args[@]}" 2>&1 | grep -E 'loaded BLAS|_median' | sed 's/^/   /'
}
update-alternatives --display libblas.so.3-x86_64-linux-gnu | head -3 || true
run SAC_BENCH_BLAS_THREADS=1                      # the library default: OpenBLAS pool of 1
run SAC_BENCH_BLAS_THREADS=0 OPENBLAS_NUM_THREADS=2   # OpenBLAS pthreads + OpenMP threads
run SAC_BENCH_BLAS_THREADS=1 LD_LIBRARY_PATH=$ref_blas  # reference BLAS
for t in 1 2; do
  echo "== PyTorch eager peer, threads $t"
  OPENBLAS_NUM_THREADS=1 /usr/bin/python3 "$(dirname "$0")/peer_pytorch.py" --threads "$t" | sed 's/^/   /'
done
