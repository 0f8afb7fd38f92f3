"""hetmill: heterarchical stochastic model of crushing, segregation and mixing in rotary mills."""
import os

# Numba's TBB threading layer (picked when Debian's libtbb is present) left
# finished processes spinning at exit on this machine; the workqueue layer was
# also the fastest measured (docs/mill.md). An explicit user setting wins.
os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")

