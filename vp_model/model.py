"""The assembled virtual-power model: frames + loads -> generalised forces, Eq. (4)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .contact import Friction, actuation_loads
from .design import RobotDesign
from .kinematics import chain_kinematics, chain_kinematics_planar, generalised_forces
from .loadcase import BoundLoad, LoadCase
from .loads import elastic_energy, elastic_forces, gravity_energy, gravity_forces
from .lumping import Frames, Lumping, build_frames
from .tendons import external_loads, has_external

__all__ = ["VPModel", "is_planar", "cached_model"]


def is_planar(frames: Frames, tensions: np.ndarray, gravity: np.ndarray, tol: float = 1e-12) -> bool:
    """Does the load keep the robot in the x-z plane (gamma = 0 an exact invariant)?

    True when every tensioned rod's hole lies in the x-z plane, gravity has no y component,
    and the rod layout (holes, stiffness, terminations) is mirror-symmetric about that plane,
    so that the gamma residuals vanish identically at gamma = 0 (Sec. 6.1's planar actuation).
    """
    holes = frames.holes_m
    scale = max(np.abs(holes).max(initial=0.0), 1e-30)
    if np.any(np.abs(holes[np.flatnonzero(tensions), 1]) > tol * scale):
        return False
    if abs(gravity[1]) > tol * max(np.linalg.norm(gravity), 1e-30):
        return False
    return _mirror_symmetric(frames, tol)


@functools.lru_cache(maxsize=64)
def _mirror_symmetric(frames: Frames, tol: float) -> bool:
    """Is the rod layout mirror-symmetric about the x-z plane?"""
    holes = frames.holes_m
    scale = max(np.abs(holes).max(initial=0.0), 1e-30)
    for j in range(frames.n_rods):
        mirror = np.flatnonzero(
            (np.abs(holes[:, 0] - holes[j, 0]) <= tol * scale)
            & (np.abs(holes[:, 1] + holes[j, 1]) <= tol * scale)
            & (frames.rod_end_frames == frames.rod_end_frames[j])
        )
        if mirror.size == 0 or not np.allclose(frames.rod_ej[:, mirror[0]], frames.rod_ej[:, j]):
            return False
    return True


@dataclass(eq=False)
class VPModel:
    """Frames of a design and the virtual-power generalised forces on them."""

    frames: Frames

    @classmethod
    def from_design(cls, design: RobotDesign, subsegments: int = 1, lumping: Lumping | None = None) -> VPModel:
        return cls(build_frames(design, subsegments, lumping))

    @property
    def design(self) -> RobotDesign:
        return self.frames.design

    @property
    def n_frames(self) -> int:
        return self.frames.n_frames

    def kinematics(self, q, planar: bool = False):
        """Frame kinematics; ``planar`` (gamma = 0) uses the loop-free planar chain."""
        if planar:
            return chain_kinematics_planar(q, self.frames.lengths_m)
        return chain_kinematics(q, self.frames.lengths_m)

    def disk_positions(self, q) -> np.ndarray:
        """Disk centre positions (m), shape (..., n_disks, 3)."""
        kin = self.kinematics(q)
        return kin.p[..., self.frames.disk_frames, :]

    def generalised_forces(
        self,
        q,
        load: BoundLoad | LoadCase,
        friction: Friction,
        *,
        planar: bool,
        qdot=None,
        contacts: bool = True,
        method: str = "direct",
        record: bool = False,
        kin=None,
        tensions: np.ndarray | None = None,
        tendon_tensions: np.ndarray | None = None,
        tendon_mu: float = 0.0,
    ):
        """Sum of elastic, gravitational and actuation generalised forces (N m^2), (..., S, 2).

        With the core's twist ``q`` is (..., S, 3) = (beta, gamma, tau) and so is the result (the
        twist's row in N m^2 per rad/m; :mod:`vp_model.statics.twist`).

        Elastic via Eqs. (23)-(29) (telescoped, :mod:`vp_model.loads`); gravity Eq. (30),
        actuation Eqs. (31)-(50), the tendons and the tip load (:mod:`vp_model.tendons`) as frame
        wrenches through Eq. (4).  ``load``: a :class:`~vp_model.loadcase.BoundLoad` of this design
        (what the solvers pass: no rod name is looked up here), or a :class:`LoadCase`, bound on
        the call.  ``tensions`` (R,) in N, ordered as Eq. (51), and ``tendon_tensions`` (K,) N
        (design order) override the load's (for time-varying inputs); ``tendon_mu`` the tendons'
        eyelet friction (capstan law).
        """
        q = np.asarray(q)
        if kin is None:
            kin = self.kinematics(q, planar)
        if not isinstance(load, BoundLoad):
            load = load.bind(self.design)
        if tensions is None:
            tensions = load.tensions
        Fg = gravity_forces(self.frames, load.gravity_vector_m_s2)
        Fa, Ma, info = actuation_loads(
            self.frames,
            kin,
            q,
            tensions,
            friction,
            planar=planar,
            qdot=qdot,
            method=method,
            contacts=contacts,
            record=record,
        )
        Fa = Fa + Fg
        if tendon_tensions is not None or has_external(load):
            Fa, Ma = external_loads(load, tendon_mu, tendon_tensions).wrenches(self.frames, kin, Fa, Ma)
        Q = elastic_forces(self.frames, q) + generalised_forces(kin, Fa, Ma)
        return (Q, info) if record else Q

    def potential_energy(self, q, load: BoundLoad | LoadCase) -> np.ndarray:
        """Elastic (fixed-plane) plus gravitational energy (J)."""
        kin = self.kinematics(q)
        return elastic_energy(self.frames, q) + gravity_energy(self.frames, kin.p, load.gravity_vector_m_s2)


@functools.lru_cache(maxsize=64)
def cached_model(design: RobotDesign, subsegments: int = 1, lumping: Lumping | None = None) -> VPModel:
    """The VP model of a design (cached: designs are frozen and hashable)."""
    return VPModel.from_design(design, subsegments, lumping or Lumping())
