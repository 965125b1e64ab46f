"""One contract for every model the harness runs: VP, beam and (when present) solid.

The studies never import a model directly; they call the functions here, which

* return the common result objects of :mod:`vp_model.results`;
* report whether an optional model exists (:func:`availability`): the 3D solid model
  (issue 5), VP dynamics and VP modes (issue 3) are plugged in when their modules are
  importable and expose the agreed entry points, and otherwise every study that needs
  them records a :class:`Unavailable` reason instead of a number.

VP natural frequencies
----------------------
``vp_model.modes.vp_modes(design, load, n_modes, subsegments, lumping, friction)`` is used
when it exists.  Until then :func:`vp_linear_modes` linearises the VP model itself about
its static equilibrium: stiffness K = -dQ/dq (complex step on the static residual, the
same Q as :func:`vp_model.statics.solve_static`), mass
M = sum_i m_i V_i^T V_i + W_i^T R_i I_i R_i^T W_i from the partial velocities of Eq. (2)
(:func:`vp_model.kinematics.partial_velocity_matrices`), i.e. the M_wgt of Eq. (57) at
rest, and the generalised eigenproblem K x = omega^2 M x.  Results carry
``details['source']`` = ``"vp_model.modes"`` or ``"harness linearisation"``.

VP dynamics
-----------
Plugged in through :func:`vp_dynamics` when ``vp_model.dynamics`` exposes ``simulate``
(or ``solve_dynamic``) returning an object with ``t`` (s) and ``disk_positions_m``
(n_t, n_disks, 3) (or a ``tip_x``-like series); any mismatch is reported as unavailable
with the reason, never guessed around.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

import numpy as np

from vp_model.design import RobotDesign
from vp_model.loadcase import LoadCase
from vp_model.results import ModalResult, StaticResult

__all__ = ["Unavailable", "availability", "vp_static", "beam_static", "beam_modes", "vp_modes",
           "vp_linear_modes", "solid_static", "solid_modes", "vp_dynamics", "solid_mesh_params"]


class Unavailable(RuntimeError):
    """A model or capability that does not exist (yet); the message says why."""


def _module(name: str):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name and name.startswith(exc.name):
            return None
        raise


def availability() -> dict[str, str]:
    """Capability -> "available" or the reason it is not (for the report)."""
    out = {"vp statics": "available", "beam": "available"}
    m = _module("vp_model.modes")
    out["vp modes"] = ("available (vp_model.modes)" if m is not None and hasattr(m, "vp_modes")
                       else "harness linearisation (vp_model.modes not present yet, issue 3)")
    d = _module("vp_model.dynamics")
    if d is None:
        out["vp dynamics"] = "not available: vp_model.dynamics not present yet (issue 3)"
    elif _dynamics_entry(d) is None:
        out["vp dynamics"] = "not available: vp_model.dynamics has no simulate/solve_dynamic entry point"
    else:
        out["vp dynamics"] = "available"
    try:
        s = _module("fea_reference.solid")
        p = _module("meshes.params")
    except Exception as exc:  # a half-written module must not break the harness
        s, p = None, None
        out["solid"] = f"not available: importing fea_reference.solid failed ({type(exc).__name__}: {exc})"
    else:
        if s is None or p is None:
            out["solid"] = "not available: fea_reference.solid / meshes not present yet (issue 5)"
        elif not (hasattr(s, "solve_static") and hasattr(s, "solve_modes") and hasattr(p, "MeshParams")):
            out["solid"] = "not available: fea_reference.solid lacks solve_static/solve_modes or MeshParams"
        else:
            out["solid"] = "available"
    return out


def is_available(capability: str) -> bool:
    return availability()[capability].startswith("available")


# --- VP statics ----------------------------------------------------------------------------

def vp_static(design: RobotDesign, load: LoadCase, *, subsegments: int = 1, lumping=None, friction=None,
              **kw) -> StaticResult:
    from vp_model.statics import solve_static

    return solve_static(design, load, subsegments=subsegments, lumping=lumping, friction=friction, **kw)


# --- beam -----------------------------------------------------------------------------------

def beam_static(design: RobotDesign, load: LoadCase, **options) -> StaticResult:
    from fea_reference.beam import BeamOptions, solve_static

    return solve_static(design, load, BeamOptions(**options))


def beam_modes(design: RobotDesign, n_modes: int = 3, **options) -> ModalResult:
    from fea_reference.beam import BeamOptions, solve_modes

    return solve_modes(design, n_modes, BeamOptions(**options))


# --- VP modes -------------------------------------------------------------------------------

def vp_modes(design: RobotDesign, load: LoadCase | None = None, *, n_modes: int = 3, subsegments: int = 1,
             lumping=None, friction=None) -> ModalResult:
    """VP natural frequencies: ``vp_model.modes`` when present, else :func:`vp_linear_modes`."""
    m = _module("vp_model.modes")
    load = load or LoadCase()
    why = "vp_model.modes not present"
    if m is not None and hasattr(m, "vp_modes"):
        try:
            res = m.vp_modes(design, load, n_modes=n_modes, subsegments=subsegments, lumping=lumping,
                             friction=friction)
        except (np.linalg.LinAlgError, ValueError) as exc:
            # e.g. a singular mass matrix (massless intermediate frames with wire="paper"): the
            # harness linearisation solves M x = K x / omega^2 instead; say so in the result
            why = f"vp_model.modes failed: {type(exc).__name__}: {str(exc)[:120]}"
        else:
            res.details.setdefault("source", "vp_model.modes")
            return res
    res = vp_linear_modes(design, load, n_modes=n_modes, subsegments=subsegments, lumping=lumping,
                          friction=friction)
    res.details["source"] = f"harness linearisation ({why})"
    return res


def vp_linear_modes(design: RobotDesign, load: LoadCase | None = None, *, n_modes: int = 3,
                    subsegments: int = 1, lumping=None, friction=None) -> ModalResult:
    """Linearised VP modes about the static equilibrium (see the module docstring).

    Only the zero-actuation (frictionless) linearisation is well defined here: with
    tensions, friction makes the static residual non-smooth (sign rule), so tensioned
    loads raise :class:`Unavailable` until ``vp_model.modes`` says how it linearises them.
    """
    import scipy.linalg as sla

    from vp_model.contact import Friction
    from vp_model.kinematics import partial_velocity_matrices
    from vp_model.lumping import Lumping
    from vp_model.statics import cached_model, solve_static

    t0 = time.perf_counter()
    load = load or LoadCase()
    if any(v for v in load.tensions_n.values()):
        raise Unavailable("harness linearisation covers zero actuation only (friction sign rule is "
                          "not differentiable); tensioned modes wait for vp_model.modes")
    lumping = lumping or Lumping()
    friction = friction or Friction()
    st = solve_static(design, load, subsegments=subsegments, lumping=lumping, friction=friction, planar=False)
    if not st.converged:
        raise Unavailable(f"static equilibrium for the linearisation failed: {st.message}")
    model = cached_model(design, subsegments, lumping)
    fr = model.frames
    S = fr.n_frames
    q = np.column_stack([st.details["beta"], st.details["gamma"]])
    x = q.reshape(-1)
    n = x.size
    h = 1e-30
    X = x[None, :] + 1j * h * np.eye(n)
    Q = model.generalised_forces(X.reshape(n, S, 2), load, friction, planar=False).reshape(n, n)
    K = -(np.imag(Q).T / h)  # K[:, k] = -dQ/dq_k
    K = 0.5 * (K + K.T)
    kin = model.kinematics(q)
    V, W = partial_velocity_matrices(kin)               # (S, 3, n)
    Iw = np.einsum("sij,sj,skj->sik", kin.R, fr.inertia_kg_m2, kin.R)
    M = (np.einsum("s,sai,saj->ij", fr.mass_kg, V, V) + np.einsum("sai,sab,sbj->ij", W, Iw, W))
    M = 0.5 * (M + M.T)
    # M is singular when intermediate frames carry no mass (wire="paper" with subsegments > 1):
    # solve M x = (1/omega^2) K x instead (K is positive definite at a stable equilibrium);
    # massless directions get 1/omega^2 = 0 and drop out.
    try:
        inv, vec = sla.eigh(M, K)
    except np.linalg.LinAlgError:
        raise Unavailable("linearised stiffness is not positive definite (unstable equilibrium?)") from None
    order = np.argsort(inv)[::-1]
    inv, vec = inv[order], vec[:, order]
    k = min(n_modes, int(np.sum(inv > 1e-14 * inv[0])))
    lam = 1.0 / inv[:k]
    omega = np.sqrt(lam)
    freqs = omega / (2 * np.pi)
    shapes, labels = [], []
    disk = fr.disk_frames
    for j in range(k):
        d = np.einsum("sai,i->sa", V[disk], vec[:, j])
        amp = np.max(np.linalg.norm(d, axis=1))
        shapes.append(d / amp if amp > 0 else d)
        mx, my = np.max(np.abs(d[:, 0])), np.max(np.abs(d[:, 1]))
        labels.append("bending-x" if mx > 10 * my else "bending-y" if my > 10 * mx else "mixed")
    return ModalResult(model="vp", frequencies_hz=freqs, mode_shapes=np.array(shapes), dofs=n,
                       wall_time_s=time.perf_counter() - t0, labels=tuple(labels),
                       details={"source": "harness linearisation", "subsegments": subsegments,
                                "lumping": lumping.describe(), "lowest_eigenvalue_rad2_s2": float(lam[0]),
                                "static_wall_time_s": st.wall_time_s})


# --- solid -----------------------------------------------------------------------------------

def solid_mesh_params(**kw):
    if not is_available("solid"):
        raise Unavailable(availability()["solid"])
    from meshes.params import MeshParams

    return MeshParams(**kw)


def solid_static(design: RobotDesign, load: LoadCase, **mesh) -> StaticResult:
    if not is_available("solid"):
        raise Unavailable(availability()["solid"])
    from fea_reference.solid import solve_static

    return solve_static(design, load, solid_mesh_params(**mesh))


def solid_modes(design: RobotDesign, n_modes: int = 3, **mesh) -> ModalResult:
    if not is_available("solid"):
        raise Unavailable(availability()["solid"])
    from fea_reference.solid import solve_modes

    return solve_modes(design, n_modes, solid_mesh_params(**mesh))


# --- VP dynamics -------------------------------------------------------------------------------

def _dynamics_entry(mod):
    for name in ("simulate", "solve_dynamic"):
        if hasattr(mod, name):
            return getattr(mod, name)
    return None


@dataclass(frozen=True)
class DynamicRecord:
    """What the harness needs from a VP time response."""

    t_s: np.ndarray
    disk_positions_m: np.ndarray  # (n_t, n_disks, 3)
    wall_time_s: float
    success: bool
    nfev: int = -1
    #: coordinates (n_t, S, 2) (1/m), when the model gives them
    q: np.ndarray | None = None
    #: accepted integrator steps (-1 unknown)
    steps: int = -1


def vp_dynamics(design: RobotDesign, load: LoadCase, *, t_end_s: float, start: str = "straight",
                **kw) -> DynamicRecord:
    """A VP time response through ``vp_model.dynamics`` (raises :class:`Unavailable` without it)."""
    mod = _module("vp_model.dynamics")
    if mod is None:
        raise Unavailable("vp_model.dynamics not present yet (issue 3)")
    fn = _dynamics_entry(mod)
    if fn is None:
        raise Unavailable("vp_model.dynamics has no simulate/solve_dynamic entry point")
    t0 = time.perf_counter()
    try:
        res = fn(design, load, t_end_s=t_end_s, start=start, **kw)
    except TypeError as exc:
        raise Unavailable(f"vp_model.dynamics API differs from the harness contract: {exc}") from None
    except ImportError as exc:  # a half-landed module (e.g. vp_model.modes missing)
        raise Unavailable(f"vp_model.dynamics failed to run: {exc}") from None
    t = getattr(res, "t_s", None)
    if t is None:
        t = getattr(res, "t", None)
    pos = getattr(res, "disk_positions_m", None)
    if t is None or pos is None:
        raise Unavailable("vp_model.dynamics result lacks t/t_s and disk_positions_m")
    q = getattr(res, "q", None)
    return DynamicRecord(np.asarray(t), np.asarray(pos), time.perf_counter() - t0,
                         bool(getattr(res, "success", True)), int(getattr(res, "nfev", -1)),
                         None if q is None else np.asarray(q), int(getattr(res, "steps", -1)))
