"""Numba kernels: pure functions over particle arrays, parallel over particles.

FASTMATH: the LLVM fast-math flags the loops over neighbours and matrix rows are compiled
with: reassociation (so a row's sum vectorises), contraction (fused multiply-add) and
reciprocals (x / y as x * (1 / y)). A row's sum then differs from the plain loop's in the
last bits (3.6e-15 of the number density, measured) and stays the same, bit for bit, with
any thread count (each row is summed by one thread in a fixed order). No finite-math
flags: NaN and inf keep their meaning, so the watchdog still sees a broken state.
The number density kernel runs 1.8 times faster with them (one thread, reference dam
break)."""

FASTMATH = {"reassoc", "contract", "arcp"}
