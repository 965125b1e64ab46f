"""The coupled contact inside the dynamics and the modes: massless, quasi-static rods.

:class:`CoupledDynamics` is :class:`vp_model.dynamics.system.VPDynamics` (Eqs. (53)-(58)) with
the paper's actuation (Eqs. (31)-(50)) and the rods' lumped stiffness (Eqs. (26)-(28)) replaced
by the condensed force of the quasi-static rods Q_rods(q) (:class:`CondensedRods`, in
:mod:`vp_model.coupled.condensed_rods`: the rods' equilibrium and compatibility solved for the
core's q, the exact Schur-complement derivative for complex-step lanes), solved at every
right-hand-side evaluation; :func:`coupled_dynamics` builds it for
:func:`vp_model.dynamics.simulation.simulate` and the modes.

Friction (``Friction.mu > 0``): Eq. (45)'s regularised Coulomb law on the coupled multipliers
at the holes (:class:`CondensedRods`).  The linearised modes take the rest state without
friction and friction's damping inside the saturation band, as the paper contact's
(:mod:`vp_model.dynamics.modes`).  Energies: the friction work is the exact sum of phi d-dot
from the rods solved at each sample (:meth:`CoupledDynamics.friction_power`); the elastic
energy simulate reports is the core's own plus the rods' own bending energy, and the tension
works on the rods' own base sliding (:mod:`vp_model.dynamics.energy`).

Torsion (spatial, ``VPOptions.torsion``): the core carries its twist rate tau per subsegment
(:class:`CoupledSystem` with ``torsion``; :mod:`vp_model.twist_kinematics`), the twisted disks
move the holes tangentially and the condensed rods resist by bending; the core's own twist
stiffness -L G_c J_c tau is the paper terms' (the rods carry no torque), so
:meth:`CoupledDynamics.lumped_rods_removed` has no twist column.
"""

from __future__ import annotations

import numpy as np

from ..dynamics.system import VPDynamics
from ..loads import elastic_forces
from ..results import InputError
from .condensed_rods import CondensedRods
from .system import CoupledSystem

__all__ = ["CondensedRods", "CoupledDynamics", "coupled_dynamics"]


class CoupledDynamics(VPDynamics):
    """:class:`VPDynamics` with the coupled contact (massless quasi-static rods, :class:`CondensedRods`)."""

    def __init__(
        self,
        model,
        tension,
        gravity_m_s2,
        sysm: CoupledSystem,
        *,
        planar: bool = False,
        fast_planar: bool = True,
        check_mass: bool = True,
        friction=None,
        backend: str = "auto",
        external=None,
        torsion: bool | None = None,
    ):
        R = model.frames.n_rods
        if torsion is None:  # the coupled system's own choice
            torsion = bool(getattr(sysm, "torsion", False))
        super().__init__(
            model,
            np.zeros(R),
            gravity_m_s2,
            None,
            planar=planar,
            fast_planar=fast_planar,
            check_mass=check_mass,
            backend=backend,
            external=external,
            torsion=torsion,
        )
        if callable(tension):
            self.rod_tension = tension
        else:
            Tc = np.asarray(tension, dtype=float)
            self.rod_tension = lambda t: Tc
        if sysm.planar != self.planar:
            raise InputError("CoupledDynamics: the coupled system's planar reduction must match", field="planar")
        if bool(getattr(sysm, "torsion", False)) != self.torsion:
            raise InputError("CoupledDynamics: the coupled system's twist coordinate must match", field="torsion")
        #: the holes' Coulomb friction (Eq. (45) on the coupled multipliers), or None
        self.hole_friction = friction if friction is not None and friction.mu > 0 else None
        self.rods = CondensedRods(sysm, friction=self.hole_friction)
        self.core_stiff = model.frames.lengths_m * model.frames.core_ej
        #: the core's own planar terms (no tension) by the compiled kernel, or None (numpy)
        self.core_kernel = None
        #: the core's own terms by :mod:`vp_model.kernels.coupled_core` (True) or the paper's planar
        #: kernel less the lumped rods (False: the previous path, ``statics.fast_planar(False)``)
        self.core_only = False
        if self.fast:
            if self.backend == "numba":
                from .statics import fast_planar

                self.core_only = fast_planar()
                if self.core_only:
                    from ..kernels.coupled_core import CoreTerms

                    self.core_kernel = CoreTerms(self.frames, self.gravity)
                else:
                    self.core_kernel = _terms_kernel(self.frames, self.gravity, self.friction)
                self.kernel_note = (
                    f"{type(self).__name__}: compiled core terms and coupled residual "
                    f"(vp_model.kernels.{'coupled_core' if self.core_only else 'planar'}, "
                    f"vp_model.kernels.{'coupled_chord' if self.core_only else 'coupled'})"
                )
        self._T0 = np.zeros(R)

    #: Newmark settings (:class:`vp_model.dynamics.integrators.GeneralizedAlpha`): a Jacobian (the rods'
    #: exact Schur complement) costs about three right-hand sides here, so it is refreshed only
    #: after a step that needed more than 6 Newton iterations (4 for the paper's contact).
    #: Measured on the 2.56 s rod 1-1 10 N run: CPU 2.40 s -> 1.55 s (tied), 3.51 s -> 2.67 s
    #: (free), tips unchanged to 1e-4 mm.  ``solver_class``: the monolithic step where it applies
    #: (:func:`vp_model.coupled.newmark.solver_for`; out of the plane
    #: :func:`vp_model.coupled.newmark_spatial.solver_for`; ``monolithic(False)``: this nested path).
    @property
    def newmark_options(self) -> dict:
        """The Newmark driver's options for this system (see above)."""
        from .newmark_spatial import solver_for

        return {"refresh_iterations": 6, "solver_class": solver_for(self)}

    def friction_power(self, t: float, x, xd) -> np.ndarray:
        """sum_{j,c} phi_{j,c} d-dot_{j,c} >= 0 (W): power dissipated at the holes, from the rods
        solved at each sample (x, xd (..., n)) and Eq. (45)'s friction of their multipliers."""
        x = np.asarray(x, dtype=float)
        xd = np.asarray(xd, dtype=float)
        out = np.zeros(x.shape[:-1])
        if self.hole_friction is None or self.rods.sysm.R == 0:
            return out
        rods, T = self.rods, self.rod_tension(t)
        flat, vflat, o = x.reshape(-1, x.shape[-1]), xd.reshape(-1, xd.shape[-1]), out.reshape(-1)
        for k in range(flat.shape[0]):
            rods(flat[k], T, vflat[k])  # the rods at this sample
            phi, _ = rods.friction_forces(vflat[k])
            o[k] = float(np.sum(phi * (rods._Dmat @ vflat[k])))
        return out

    def _rods(self, x, V, t, xd=None):
        # replace the paper's lumped rod stiffness by the core's own and add the rods' force
        return V + self.lumped_rods_removed(x) + self.rods(x, self.rod_tension(t), xd)

    def lumped_rods_removed(self, x):
        """own core stiffness - paper's lumped stiffness (Eqs. (23)-(29)) as generalised forces
        (..., n) (N m^2): what :func:`elastic_forces` adds beyond the core's own -L E_c J_c q."""
        q = self.full_q(x)
        d = -self.core_stiff[:, None] * q - elastic_forces(self.frames, q)
        if self.torsion:  # the twist column is the core's own in both: nothing to remove
            d[..., 2] = 0.0
        return self.free(d)

    def _terms_planar(self, beta, beta_dot, t, forces):
        k = getattr(self, "core_kernel", None)  # (None during the base class's mass check)
        if k is None or not forces:
            M, V = super()._terms_planar(beta, beta_dot, t, forces)
        elif self.core_only:  # the core's own terms (no lumped rods to remove), every lane in one call
            M, V = k.terms(beta, beta_dot)
            return M, V + self.rods(beta, self.rod_tension(t), beta_dot)
        elif np.ndim(beta) == 1:
            M, V = k.terms(beta, beta_dot, self._T0)
        else:  # complex-step lanes: one kernel call per lane
            bb, bd = np.broadcast_arrays(beta, beta_dot)
            lanes = [
                k.terms(b, d, self._T0) for b, d in zip(bb.reshape(-1, bb.shape[-1]), bd.reshape(-1, bd.shape[-1]))
            ]
            M = np.array([m for m, _ in lanes]).reshape(bb.shape + bb.shape[-1:])
            V = np.array([v for _, v in lanes]).reshape(bb.shape)
        return (M, self._rods(beta, V, t, beta_dot)) if forces else (M, V)

    def _terms_general(self, x, xd, t, forces):
        M, V = super()._terms_general(x, xd, t, forces)
        return (M, self._rods(x, V, t, xd)) if forces else (M, V)


def _terms_kernel(frames, gravity, friction):
    """The planar kernel's core terms (:meth:`vp_model.kernels.planar.PlanarKernel.terms`) without
    its first-call warm-up: the coupled dynamics calls only the terms, so the paper contact's
    right-hand side and Jacobian kernels (about 40 s to compile cold, measured) are not compiled."""
    from ..kernels import planar as _k

    class _TermsOnly(_k.PlanarKernel):
        def _warm(self) -> None:  # terms only: compiled on their first call
            return None

    return _TermsOnly(frames, gravity, friction)


def coupled_dynamics(
    design,
    opts,
    model,
    tension,
    gravity,
    planar: bool,
    fast_planar: bool = True,
    check_mass: bool = True,
    external=None,
) -> CoupledDynamics:
    """The coupled dynamic system for :func:`vp_model.dynamics.simulation.simulate` and the modes;
    ``external`` the tendons and tip load (:class:`vp_model.tendons.ExternalDrive`) or None."""
    from .statics import rod_subsegments_of

    torsion = opts.torsion_for(planar)  # the core's twist (spatial only)
    # a system of its own (not the statics' cached one): the dynamics keeps its own state
    sysm = CoupledSystem(
        model.frames,
        planar=planar,
        tied=opts.holes == "tied",
        rod_subsegments=rod_subsegments_of(opts),
        backend=opts.backend,
        torsion=torsion,
    )
    return CoupledDynamics(
        model,
        tension,
        gravity,
        sysm,
        planar=planar,
        fast_planar=fast_planar,
        check_mass=check_mass,
        friction=opts.friction,
        backend=opts.backend,
        external=external,
        torsion=torsion,
    )
