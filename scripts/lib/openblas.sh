# Sourced by the training scripts: sets BLAS_DIR to a folder holding OpenBLAS's libblas.so.3, for
# LD_LIBRARY_PATH. PyTorch's matrix products go through libblas.so.3, which Debian points at the
# netlib reference BLAS (~1 GFLOP/s): the system's OpenBLAS if libopenblas0-pthread is installed,
# else the package unpacked (not installed) under data/openblas. Needs ROOT.
BLAS_DIR=/usr/lib/x86_64-linux-gnu/openblas-pthread
if [[ ! -f "$BLAS_DIR/libblas.so.3" ]]; then
  BLAS_DIR="$ROOT/data/openblas/usr/lib/x86_64-linux-gnu/openblas-pthread"
  if [[ ! -f "$BLAS_DIR/libblas.so.3" ]]; then
    mkdir -p "$ROOT/data"
    (cd "$ROOT/data" && apt-get download libopenblas0-pthread >/dev/null &&
       dpkg -x libopenblas0-pthread_*.deb "$ROOT/data/openblas" && rm -f libopenblas0-pthread_*.deb)
  fi
fi
