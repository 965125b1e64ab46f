"""The VP model's compiled (numba) kernels: one module per stage, each helper defined once.

Nothing here is imported unless :mod:`vp_model.backend` decides ``"numba"``; importing a
stage module imports numba.  :mod:`vp_model.kernels.jit` is the compile step (``njit`` with
an on-disk cache whose source stamp covers every stage a kernel imports, so that editing
a helper recompiles its callers).  The stages and the kernels built from them are listed
in ``docs/ARCHITECTURE.md``; every stage is tested against its numpy twin (``tests/``).
"""
