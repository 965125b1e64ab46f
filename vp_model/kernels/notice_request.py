"""Who asked for the compile notice (:func:`vp_model.backend.announce_compilation`), numba-free.

A holder between :mod:`vp_model.backend` (which must not import numba) and
:mod:`vp_model.kernels.jit` (which installs :mod:`vp_model.kernels.compile_notice` on import when a
request is here), so that neither imports the other.
"""

from __future__ import annotations

#: [(stream, command)]: the last request, or empty
REQUEST: list = []
