"""The free route: gmsh OCC solids of the robot, fragmented, meshed with free tetrahedra.

The core is a cylinder from the clamp face to the wire end; each disk a cylinder with
the core bore (and, for ``smeared``, its routing holes; for ``bonded``, its rods) cut
out; ``bonded`` rods are cylinders from the clamp face to the far face of their
terminating disk.  ``occ.fragment`` makes every interface conformal.  Physical groups:
``core``, ``disk_k``, ``rod_s_j`` (volumes) and ``clamp`` (every surface at z = 0).
The disk centres are embedded as mesh nodes (results are sampled there).

Sizes: inside the wires ``min(element_length_m, 2 pi r / circumferential)``, gmsh's
curvature sizing with ``circumferential`` elements per circle, ``disk_size_m`` in the
disks.  With ``order=2`` gmsh places the mid-edge nodes on the true geometry.
"""

from __future__ import annotations

import math
from pathlib import Path

from vp_model.design import RobotDesign
from vp_model.results import InputError

from .geometry import robot_solids
from .params import MeshParams

__all__ = ["build_free_msh"]


def build_free_msh(
    design: RobotDesign, params: MeshParams, out: str | Path, timeout_s: float | None = None, verbose: bool = False
) -> dict:
    """Write the free tetrahedral mesh of ``design`` to ``out`` (.msh); return gmsh's summary."""
    from ._gmsh import run_gmsh_job

    if params.route != "free":
        raise InputError(f"build_free_msh needs route='free', got {params.route!r}", field="route")
    s = robot_solids(design, params.rods)
    r = s.core.radius
    payload = {
        "core": [r, s.core_length_m],
        "disks": [[d.name, d.z0, d.z1, d.radius, [[h.x, h.y, h.radius] for h in d.holes]] for d in s.disks],
        "rods": [[rs.name, rs.circle.x, rs.circle.y, rs.circle.radius, rs.z0, rs.z1] for rs in s.rods],
        "wire_size": min(params.element_length_m, 2 * math.pi * r / params.circumferential),
        "disk_size": params.disk_size_m,
        "order": params.order,
        "circumferential": params.circumferential,
        "centres": s.disk_centres_m.tolist(),
        "out": str(out),
    }
    return run_gmsh_job("free", payload, timeout_s=timeout_s, verbose=verbose)
