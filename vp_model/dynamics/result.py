"""The VP model's time response: :class:`DynamicResult` (SI units) and its outputs.

Returned by :func:`vp_model.dynamics.simulation.simulate`: states, disk positions, energies and works
at the output samples, integrator statistics, the JSON summary of ``vpfea dynamic`` and
NPZ / CSV files.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field

import numpy as np

from ..results import to_jsonable
from .spectrum import FFTPeak, fft_peak

__all__ = ["DynamicResult", "energy_warnings", "step_warnings", "ENERGY_WARN", "PERIOD_ERROR_WARN"]

#: A run whose energy balance misses more than this share of its reference gets a warning.
ENERGY_WARN = 0.01
#: A Newmark step that stretches mode 1's period by more than this (the largest ``period_tol``
#: accepted) gets a warning: the response is not resolved (a given ``first_step``/``max_step``).
PERIOD_ERROR_WARN = 0.05


def _finite_or_none(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


@dataclass(frozen=True, eq=False)
class DynamicResult:
    """A VP time response (SI units) and its integrator statistics."""

    success: bool
    message: str
    method: str
    #: Output times (s), (N,).
    t: np.ndarray
    #: Coordinates (N, S, 2) (1/m) and rates (N, S, 2) (1/(m s)): the curvatures (beta, gamma)
    #: (with torsion the twist is :attr:`twist_per_m`).
    q: np.ndarray
    qdot: np.ndarray
    #: Disk centre positions (N, n_disks, 3) (m).
    disk_positions_m: np.ndarray
    #: Energies (J) at the output times: kinetic, elastic, gravitational; cumulative works (J).
    kinetic_j: np.ndarray
    elastic_j: np.ndarray
    gravity_j: np.ndarray
    friction_work_j: np.ndarray
    tension_work_j: np.ndarray
    nfev: int
    njev: int
    nlu: int
    #: Accepted integrator steps.
    steps: int
    #: Unknowns of the first-order system (2 n).
    states: int
    wall_time_s: float
    #: Time spent on the output (energies, works) after the integration (s).
    post_time_s: float
    rtol: float
    atol: float
    planar: bool
    details: dict = field(default_factory=dict)
    #: Where the run ran (:func:`vp_model.backend.record`).
    backend: dict = field(default_factory=dict)
    #: Anything accepted but suspicious about this run, one sentence each.
    warnings: tuple = ()
    #: With torsion (:mod:`vp_model.twist_kinematics`): the core's twist rate tau (N, S) (rad/m) and
    #: its rate (N, S) (rad/(m s)); ``None`` for a torsion-free run.
    twist_per_m: np.ndarray | None = None
    twist_rate_per_m_s: np.ndarray | None = None

    @property
    def tip_path_m(self) -> np.ndarray:
        """Centre of the last disk over time (N, 3)."""
        return self.disk_positions_m[:, -1, :]

    @property
    def t_end_s(self) -> float:
        return float(self.t[-1])

    @property
    def potential_j(self) -> np.ndarray:
        return self.elastic_j + self.gravity_j

    @property
    def energy_j(self) -> np.ndarray:
        """Kinetic + elastic + gravitational energy (J)."""
        return self.kinetic_j + self.elastic_j + self.gravity_j

    @property
    def energy_balance_j(self) -> np.ndarray:
        """E(t) - E(0) - W_tension(t) + W_friction(t) (J): zero for an exact, consistent model."""
        return self.energy_j - self.energy_j[0] - self.tension_work_j + self.friction_work_j

    @property
    def energy_balance_relative(self) -> float:
        """max |energy_balance_j| relative to the largest |tension work| (unactuated: to the largest
        kinetic energy); NaN without energies.  Closes to the integrator's error for the coupled
        contact and any unactuated run; the paper's contact under tension is not derived from a
        potential, so part of its imbalance is the model's (see :func:`energy_warnings`)."""
        from .energy import balance_relative

        return balance_relative(
            self.kinetic_j, self.elastic_j, self.gravity_j, self.friction_work_j, self.tension_work_j
        )[0]

    @property
    def energy_balance_reference(self) -> str:
        """What :attr:`energy_balance_relative` is relative to: "tension work" or "kinetic energy"."""
        from .energy import balance_relative

        return balance_relative(
            self.kinetic_j, self.elastic_j, self.gravity_j, self.friction_work_j, self.tension_work_j
        )[1]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the integration."""
        return (self.t[-1] - self.t[0]) / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    def window(self, fraction: float = 0.5) -> slice:
        """Samples of the last ``fraction`` of the record."""
        n = self.t.size
        return slice(min(n - 1, int(np.floor(n * (1 - fraction)))), n)

    def steady_state_disk_positions_m(self, fraction: float = 0.5) -> np.ndarray:
        """Time average of the disk positions over the last ``fraction`` of the record (m).

        The "steady-state component" of Sec. 6.4: the centre of the oscillation for an
        undamped response, the settled state for a damped one.
        """
        return self.disk_positions_m[self.window(fraction)].mean(axis=0)

    def tip_x_stats(self, fraction: float = 1.0) -> dict:
        x = self.tip_path_m[self.window(fraction), 0]
        return {
            "mean_m": float(x.mean()),
            "min_m": float(x.min()),
            "max_m": float(x.max()),
            "peak_to_peak_m": float(x.max() - x.min()),
        }

    def fft_peak(self, disk: int = -1, component: int = 0, **kw) -> FFTPeak:
        """The paper's frequency route (Sec. 6.5): FFT peak of a disk's displacement.

        ``disk`` is 1-based (or -1 for the tip); see :func:`vp_model.dynamics.spectrum.fft_peak`.
        """
        d = disk - 1 if disk > 0 else disk
        return fft_peak(self.t, self.disk_positions_m[:, d, component], **kw)

    def summary(self, fft_disk: int = -1) -> dict:
        """The JSON summary of ``vpfea dynamic``: run, tip statistics, counts, energies, FFT peak."""
        tip = self.tip_x_stats()
        out = {
            "model": "vp",
            "success": bool(self.success),
            "message": self.message,
            "method": self.method,
            "rtol": self.rtol,
            "atol": self.atol,
            "t_end_s": self.t_end_s,
            "samples": int(self.t.size),
            "tip_x_mean_m": tip["mean_m"],
            "tip_x_peak_to_peak_m": tip["peak_to_peak_m"],
            "tip_x_min_m": tip["min_m"],
            "tip_x_max_m": tip["max_m"],
            "final_disk_positions_m": self.disk_positions_m[-1],
            "steady_state_disk_positions_m": self.steady_state_disk_positions_m(),
            "steady_state_rule": "mean over the last half of the record",
            "wall_time_s": self.wall_time_s,
            "post_time_s": self.post_time_s,
            "real_time_factor": self.real_time_factor,
            "nfev": self.nfev,
            "njev": self.njev,
            "nlu": self.nlu,
            "steps": self.steps,
            "dofs": self.states,
            "planar": self.planar,
            "energy_j": {
                "initial": float(self.energy_j[0]),
                "final": float(self.energy_j[-1]),
                "max_abs_balance_error": float(np.max(np.abs(self.energy_balance_j))),
                "friction_work_final": float(self.friction_work_j[-1]),
                "tension_work_final": float(self.tension_work_j[-1]),
            },
            "energy_balance_relative": _finite_or_none(self.energy_balance_relative),
            "energy_balance_reference": self.energy_balance_reference,
        }
        if self.t.size >= 8:
            pk = self.fft_peak(fft_disk)
            out.update(
                fft_peak_hz=pk.frequency_hz,
                fft_bin_hz=pk.bin_hz,
                fft_uncertainty_hz=pk.uncertainty_hz,
                fft_refined_hz=pk.refined_hz,
                fft_parabolic_hz=pk.parabolic_hz,
                fft_refined_method="least-squares sinusoid fit within one bin of the peak",
                fft_record_s=pk.record_s,
                fft_disk=fft_disk if fft_disk > 0 else self.disk_positions_m.shape[1],
            )
        out.update(to_jsonable(self.details))
        if self.backend:
            out["backend"] = to_jsonable(self.backend)
        if self.warnings:
            out["warnings"] = list(self.warnings)
        return to_jsonable(out)

    # --- files -------------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t_s": self.t,
            "q": self.q,
            "qdot": self.qdot,
            "disk_positions_m": self.disk_positions_m,
            "tip_path_m": self.tip_path_m,
            "kinetic_j": self.kinetic_j,
            "elastic_j": self.elastic_j,
            "gravity_j": self.gravity_j,
            "energy_j": self.energy_j,
            "friction_work_j": self.friction_work_j,
            "tension_work_j": self.tension_work_j,
        } | (
            {}
            if self.twist_per_m is None
            else {"twist_per_m": self.twist_per_m, "twist_rate_per_m_s": self.twist_rate_per_m_s}
        )

    def save_npz(self, path) -> None:
        """All arrays plus the JSON summary (key ``summary_json``)."""
        np.savez_compressed(path, **self.arrays(), summary_json=np.array(json.dumps(self.summary())))

    def save_csv(self, path) -> None:
        """One row per output time: t, beta/gamma per subsegment, rates (with torsion: tau and its rate),
        disk positions, energies."""
        S = self.q.shape[1]
        nd = self.disk_positions_m.shape[1]
        head = ["t_s"] + [f"beta_{m + 1}_per_m" for m in range(S)] + [f"gamma_{m + 1}_per_m" for m in range(S)]
        head += [f"beta_dot_{m + 1}_per_m_s" for m in range(S)] + [f"gamma_dot_{m + 1}_per_m_s" for m in range(S)]
        tw = [] if self.twist_per_m is None else [self.twist_per_m, self.twist_rate_per_m_s]
        head += [f"tau_{m + 1}_per_m" for m in range(S)] + [f"tau_dot_{m + 1}_per_m_s" for m in range(S)] if tw else []
        head += [f"disk{d + 1}_{c}_m" for d in range(nd) for c in "xyz"]
        head += ["kinetic_j", "elastic_j", "gravity_j", "energy_j", "friction_work_j", "tension_work_j"]
        cols = [
            self.t[:, None],
            self.q[..., 0],
            self.q[..., 1],
            self.qdot[..., 0],
            self.qdot[..., 1],
            *tw,
            self.disk_positions_m.reshape(self.t.size, -1),
            self.kinetic_j[:, None],
            self.elastic_j[:, None],
            self.gravity_j[:, None],
            self.energy_j[:, None],
            self.friction_work_j[:, None],
            self.tension_work_j[:, None],
        ]
        data = np.hstack(cols)
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(head)
            for row in data:
                w.writerow([f"{v:.12g}" for v in row])

    def save(self, path) -> str:
        """Write NPZ or CSV by the file suffix; returns the format written."""
        s = str(path).lower()
        if s.endswith(".npz"):
            self.save_npz(path)
            return "npz"
        if s.endswith(".csv"):
            self.save_csv(path)
            return "csv"
        raise ValueError(f"output file must end in .npz or .csv, got {path!r}")


def energy_warnings(result: DynamicResult, contact: str, actuated: bool, skip: str | None) -> tuple:
    """The warnings of a run about its energy balance: one sentence where it misses more than
    :data:`ENERGY_WARN` (1 %) of its reference.  ``contact`` the contact model, ``actuated``
    whether any rod carries tension, ``skip`` why the Newmark energy control did not run (None:
    it ran)."""
    rel = result.energy_balance_relative
    if not (np.isfinite(rel) and rel > ENERGY_WARN):
        return tuple(result.warnings)
    ref = result.energy_balance_reference
    runs = result.details.get("energy_control", {}).get("runs", [])
    at_steps = runs[-1].get("balance_relative_steps") if runs else None
    steps = f"; {100 * at_steps:.3g} % at the integrator's step points" if at_steps is not None else ""
    msg = (
        f"the energy balance E - E0 - W_tension + W_friction misses {100 * rel:.3g} % of the {ref} "
        f"({float(np.max(np.abs(result.energy_balance_j))):.3g} J{steps})"
    )
    b = np.abs(result.energy_balance_j)
    q = max(b.size // 4, 1)
    grows = b.size >= 8 and float(np.max(b[-q:])) > 2 * float(np.max(b[:q]))
    if grows:
        msg += (
            f" and grows over the record ({float(np.max(b[:q])):.3g} J in its first quarter, "
            f"{float(np.max(b[-q:])):.3g} J in its last), so the step is too coarse for this model"
        )
    if contact == "paper" and actuated:
        msg += (
            "; the paper's contact (Eqs. (31)-(44)) is not derived from a potential (its linearised stiffness "
            "is asymmetric), so its balance does not close as the step shrinks and part of this is the "
            "model's, not the integrator's (a smaller first_step shows how much); the coupled contact "
            "(contact='coupled') conserves energy"
        )
    elif skip is None:
        info = result.details.get("integrator", {})
        msg += f" even at the refined step {info.get('step_s', float('nan')):.3g} s"
    elif result.method == "newmark":
        msg += f": {skip}; a smaller step (first_step) or the energy control (energy_tol) closes it"
    else:
        msg += f": tighten rtol/atol ({result.method})"
    return tuple(result.warnings) + (msg,)


def step_warnings(result: DynamicResult) -> tuple:
    """A warning where the fixed step leaves the lowest mode unresolved: its period error above
    :data:`PERIOD_ERROR_WARN` (5 %), which a given ``first_step`` can do (the period rule
    cannot: ``period_tol`` <= 0.05)."""
    info = result.details.get("integrator") or {}
    pe = np.asarray(info.get("period_error", ()), dtype=float)
    if pe.size == 0 or not pe[0] > PERIOD_ERROR_WARN:
        return ()
    return (
        f"the Newmark step {info.get('step_s', float('nan')):.3g} s ({info.get('step_rule', '')}) stretches the "
        f"period of the lowest mode ({float(np.asarray(info['modes_hz'])[0]):.3g} Hz) by {100 * pe[0]:.3g} %: "
        "the response is not resolved; a smaller first_step or the period rule (period_tol) resolves it",
    )
