"""Compiled inputs of the spatial Jacobian lanes: start states and the linearised span flow.

The numba twin of the numpy part of :func:`.spatial_lanes.lanes` (``lanes(..., compiled_inputs=False)``):
for every coloured complex-step lane (a row of the padded unknowns ``xp``) it builds

* the start states S (B, nd, nb, 12) and step lengths h (B, nd, nb) as
  :meth:`.SpatialShooting.__call__` does (the core's clamp, each rod's guide with
  N0 = T - |m0|^2 / (2 EI) for ``tension_at="actuator"``, the span lengths over ``steps``);
* the start rotations Rs = R0 + i (dR/dpsi) Im psi and the span end states
  E = E0 + i (dE/dz) Im z, z = (psi, n, m, h) (p enters as a translation), with E0, dE/dz the
  real point's flow and its tangents (:func:`.flow_jacobian._spatial_jacobian`) -- for a
  complex step of 1e-30 this is the complex-step value of the flow to round-off.

A lane steps ~7 of ~600 unknowns, so most spans carry no imaginary input: they get the real
point's values without the 10 x 18 product.  The same operations as the numpy code (complex
division by a real as numpy's: times the reciprocal), in one pass instead of ~40 array
operations on ~3 MB of complex lanes per Jacobian.  Held to the numpy code in
``tests/test_rods_lanes_fast.py``.  Importing this module imports numba.
"""

from __future__ import annotations

import numpy as np

from vp_model.kernels.jit import njit

__all__ = ["lane_inputs"]


@njit
def _times(v, s):
    """v * s for complex v and real s, as numpy's complex division by a real 1 / s does."""
    return complex(v.real * s, v.imag * s)


@njit
def lane_inputs(xp, core_state, rod_state, core0, base, ell, hole, tension, rod_ei, actuator, spans, steps, lin, out):
    """Fills ``out`` = (S, h, Rs, P, R, N, M) complex ((B, nd, nb, 12), (B, nd, nb),
    (B, nd, nb, 3, 3), (B, nd, nb, 3), ...) of the padded lanes ``xp`` (B, n + 1).

    Index tables (pad index n, the zero column of ``xp``): core_state (nd, 12), rod_state
    (nr, nd, 12), core0 (6,), base (nr, 4), ell (nr, nd); hole (nr, 3) (m), tension (nr,) (N),
    rod_ei (nr,) (N m^2), actuator (bool), spans (nd,) (m), steps (int); ``lin`` = (p0, R0, n0,
    m0) real span end states (nd, nb, 3 | 3, 3), J (nd, nb, 10, 18) their derivatives in
    (psi, n, m, h), Rst (nd, nb, 3, 3) the start rotations, dR (nd, nb, 3, 3, 3) theirs in psi."""
    p0, R0, n0, m0, J, Rst, dR = lin
    B = xp.shape[0]
    nd = core_state.shape[0]
    nr = rod_state.shape[0]
    nb = nr + 1
    S, h, Rs, P, R, N, M = out
    z = np.empty(10)
    im = np.empty(18)
    inv = 1.0 / steps
    for b in range(B):
        for j in range(nb):
            for c in range(12):
                S[b, 0, j, c] = 0.0
        for c in range(6):  # the core's clamp: n(0), m(0)
            S[b, 0, 0, 6 + c] = xp[b, core0[c]]
        h[b, 0, 0] = _times(complex(spans[0], 0.0), inv)
        for r in range(nr):  # each rod at the guide
            j = 1 + r
            for i in range(3):
                S[b, 0, j, i] = hole[r, i]
            S[b, 0, j, 6], S[b, 0, j, 7] = xp[b, base[r, 0]], xp[b, base[r, 1]]
            ma, mb = xp[b, base[r, 2]], xp[b, base[r, 3]]
            n0r = complex(tension[r], 0.0)
            if actuator:
                n0r = n0r - _times(ma * ma + mb * mb, 1.0 / (2 * rod_ei[r]))
            S[b, 0, j, 8], S[b, 0, j, 9], S[b, 0, j, 10] = n0r, ma, mb
            h[b, 0, j] = _times(xp[b, ell[r, 0]], inv)
        for k in range(1, nd):
            for c in range(12):
                S[b, k, 0, c] = xp[b, core_state[k, c]]
            h[b, k, 0] = _times(complex(spans[k], 0.0), inv)
            for r in range(nr):
                for c in range(12):
                    S[b, k, 1 + r, c] = xp[b, rod_state[r, k, c]]
                h[b, k, 1 + r] = _times(xp[b, ell[r, k]], inv)
        for k in range(nd):
            for j in range(nb):
                stepped = h[b, k, j].imag != 0.0
                for c in range(9):
                    z[c] = S[b, k, j, 3 + c].imag
                    stepped = stepped or z[c] != 0.0
                z[9] = h[b, k, j].imag
                for i in range(3):
                    for c in range(3):
                        acc = 0.0
                        if stepped:
                            for a in range(3):
                                acc = acc + z[a] * dR[k, j, a, i, c]
                        Rs[b, k, j, i, c] = complex(Rst[k, j, i, c], acc)
                for c in range(18):
                    acc = 0.0
                    if stepped:
                        for d in range(10):
                            acc = acc + z[d] * J[k, j, d, c]
                    im[c] = acc
                for i in range(3):
                    P[b, k, j, i] = complex(p0[k, j, i], S[b, k, j, i].imag + im[i])
                    N[b, k, j, i] = complex(n0[k, j, i], im[12 + i])
                    M[b, k, j, i] = complex(m0[k, j, i], im[15 + i])
                    for c in range(3):
                        R[b, k, j, i, c] = complex(R0[k, j, i, c], im[3 + 3 * i + c])
