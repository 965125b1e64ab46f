"""Mesh parameters: resolution controls with a meaning, validated on construction.

A :class:`MeshParams` says *how* to mesh a :class:`~vp_model.design.RobotDesign`; the
design says *what*.  Both together key the mesh cache (:mod:`meshes.cache`).

Resolution controls (SI units):

* ``circumferential`` -- elements around the circumference of every wire (core, rods);
* ``element_length_m`` -- element length along the wires (``--mesh-size``); in the
  free route it is the target tetrahedron size inside the wires (capped by the
  circumferential size 2 pi r / N);
* ``disk_size_m`` -- element size in the disks, away from the wires (``--disk-size``);
* ``disk_layers`` -- element layers through each disk's thickness (structured route);
* ``order`` -- 1 (linear, P1) or 2 (quadratic, P2, nodes on the true circles);
* ``route`` -- ``"structured"`` (a triangulated cross-section extruded along z into
  prisms, each split into three tetrahedra) or ``"free"`` (gmsh OCC solids, fragmented
  for conformal interfaces, meshed with free tetrahedra);
* ``rods`` -- which rod solids exist: ``"smeared"`` (none: the solid model scales the
  core instead; the disks keep their routing holes) or ``"bonded"`` (rod solids through
  every disk they pass, fused to it, from the clamp face to the far face of their
  terminating disk).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass

from vp_model.results import InputError

__all__ = ["MeshParams", "ROUTES", "ROD_OPTIONS", "ORDERS"]

ROUTES = ("structured", "free")
#: Rod representations the solid model supports (``--rods``).
ROD_OPTIONS = ("smeared", "bonded")
ORDERS = (1, 2)


@dataclass(frozen=True)
class MeshParams:
    """How to mesh the robot (see the module docstring for the meaning of each field).

    The defaults are the cheapest tried that put the prototype's f1 and gravity tip sag within
    0.5 % of the solid model's converged answer (Richardson limit of the paired refinement:
    9.2221 Hz, 4.3875 mm): P2, 18 elements around each wire, 2.4 mm along it, 4 mm in the disks
    give +0.17 % and -0.37 % with about 200k dofs (measured; README "Defaults").  The former
    defaults (8 around, 4 mm along, 6 mm in the disks) were 3 % off: refining the length at a
    fixed count around the wire converges to the wrong limit.
    """

    #: Elements around each wire's circumference (>= 4; structured route: exact count).
    circumferential: int = 18
    #: Element length along the wires (m) (``--mesh-size``).
    element_length_m: float = 2.4e-3
    #: Element size in the disks away from the wires (m) (``--disk-size``).
    disk_size_m: float = 4e-3
    #: Element layers through a disk's thickness (structured route).
    disk_layers: int = 1
    #: Element order, 1 or 2.
    order: int = 2
    #: "structured" or "free".
    route: str = "structured"
    #: "smeared" or "bonded".
    rods: str = "smeared"

    def __post_init__(self) -> None:
        if self.order not in ORDERS or isinstance(self.order, bool):
            raise InputError(f"MeshParams.order must be 1 or 2, got {self.order!r}", field="order")
        c = self.circumferential
        if not isinstance(c, int) or isinstance(c, bool) or c < 4:
            raise InputError(
                f"MeshParams.circumferential must be an integer >= 4 (elements around a wire), got {c!r}",
                field="circumferential",
            )
        for name in ("element_length_m", "disk_size_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"MeshParams.{name} must be a finite length > 0 (m), got {v!r}", field=name)
        if not isinstance(self.disk_layers, int) or self.disk_layers < 1:
            raise InputError(
                f"MeshParams.disk_layers must be an integer >= 1, got {self.disk_layers!r}", field="disk_layers"
            )
        if self.route not in ROUTES:
            raise InputError(f"MeshParams.route must be one of {', '.join(ROUTES)}, got {self.route!r}", field="route")
        if self.rods not in ROD_OPTIONS:
            raise InputError(
                f"MeshParams.rods={self.rods!r} is not supported by the solid model; "
                f"choose one of {', '.join(ROD_OPTIONS)}",
                field="rods",
            )

    def replace(self, **changes) -> MeshParams:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def key(self) -> str:
        """A canonical JSON string of the parameters (part of the cache key)."""
        return json.dumps(self.to_dict(), sort_keys=True)
