"""The parameter layout shared by the kernels: the rods' frame tables and the frame parameters.

Every kernel takes its constants packed in a float vector P and an int vector I (one
argument each: a call costs ~1 us).  The parts that the static kernels
(:class:`vp_model.kernels.static.StaticKernel`), the spatial dynamics
(:class:`vp_model.kernels.spatial.SpatialKernel`) and the planar dynamics
(:class:`vp_model.kernels.planar.PlanarKernel`) have in common are built and read here:

* :func:`rod_layout` -- (Python) the frame lengths L (m), the rod holes (m), each rod's end
  frame, contact frames and their count (the contact disks of Eqs. (31)-(50));
* :func:`rod_tables` -- the end frames (R,), contact counts (R,) and contact frames (R, nm)
  from I[6:] (I[0:6] are the kernel's sizes);
* :func:`frame_parameters` -- L (S,), holes (R, 2), E_c J_c (S,), E_r J_r (S, R) (N m^2,
  the elastic law of Eqs. (23)-(29)) from the head of a spatial P.
"""

from __future__ import annotations

import numpy as np

from .jit import njit

__all__ = ["rod_layout", "rod_tables", "frame_parameters"]


def rod_layout(frames):
    """(L (S,), holes (R, 2), end frames (R,), contact frames per rod, contact counts (R,),
    contact frames (R, max(1, max count)) zero-padded) of ``frames`` (:class:`vp_model.lumping.Frames`)."""
    L = np.ascontiguousarray(frames.lengths_m, dtype=float)
    holes = np.asarray(frames.holes_m, dtype=float)
    R = holes.shape[0]
    ends = np.asarray(frames.rod_end_frames, dtype=np.int64)
    contacts = [np.asarray(frames.contact_frames(j), dtype=np.int64) for j in range(R)]
    nc = np.array([c.size for c in contacts], dtype=np.int64)
    cmat = np.zeros((R, max(1, int(nc.max(initial=0)))), dtype=np.int64)
    for j, c in enumerate(contacts):
        cmat[j, : c.size] = c
    return L, holes, ends, contacts, nc, cmat


@njit(inline="always")
def rod_tables(I, R, nm):
    """(end frames (R,), contact counts (R,), contact frames (R, nm)) from I[6:] (:func:`rod_layout`)."""
    return I[6 : 6 + R], I[6 + R : 6 + 2 * R], I[6 + 2 * R : 6 + 2 * R + R * nm].reshape((R, nm))


@njit(inline="always")
def frame_parameters(P, S, R):
    """(L (S,) m, holes (R, 2) m, E_c J_c (S,), E_r J_r (S, R) N m^2, the offset after them)
    from the head of a spatial P."""
    o = S
    holes = P[o : o + 2 * R].reshape((R, 2))
    o += 2 * R
    core_ej = P[o : o + S]
    o += S
    rod_ej = P[o : o + S * R].reshape((S, R))
    o += S * R
    return P[0:S], holes, core_ej, rod_ej, o
