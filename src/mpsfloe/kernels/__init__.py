"""Numba kernels: pure functions over particle arrays, parallel over particles."""
