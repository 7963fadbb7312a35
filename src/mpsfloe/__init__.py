"""mpsfloe: the MPS method (Moving Particle Semi-implicit) with floating rigid bodies.

Thread settings are made before numpy and numba load:
- BLAS runs on one thread: OpenBLAS worker threads spin against numba's on small
  machines and double the kernel time (DESIGN.md).
- numba's OpenMP workers wait passively between parallel regions. With the default
  (busy) wait, an idle worker spins on a core while the main thread runs the
  serial parts of the step; measured on 2 cores this made a 0.7 ms sparse
  product take 8 ms, and a dam-break step 680 ms instead of 150 ms.
"""
import os

for _var, _value in (("OPENBLAS_NUM_THREADS", "1"), ("MKL_NUM_THREADS", "1"),
                     ("OMP_WAIT_POLICY", "PASSIVE")):
    os.environ.setdefault(_var, _value)

__version__ = "0.1.0"
