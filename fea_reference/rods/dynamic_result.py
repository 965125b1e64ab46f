"""The rods reference's time response: :class:`RodsDynamicResult` (SI units) and its outputs.

Returned by :func:`fea_reference.rods.simulate`; the counterpart of the VP's
:class:`vp_model.dynamics.result.DynamicResult`: disk positions, energies and works at the output
samples, integrator statistics, the JSON summary of ``vpfea dynamic --model rods`` (the VP's keys,
``model`` "rods") and NPZ / CSV files.  The rods model has no VP coordinates (curvatures per
subsegment), so neither the arrays nor the CSV carry them.

Energy balance.  ``energy_balance_j`` = E(t) - E(0) - W_tension(t) + W_friction(t) with
E = kinetic + elastic + gravitational: zero for an exact, energy-consistent integration of a model
without damping (Rayleigh damping, when asked for, dissipates and makes it negative).
:attr:`RodsDynamicResult.energy_balance_relative` divides its largest magnitude by the energy that
flowed through the run, the largest of max |W_tension|, max |W_friction|, max kinetic energy and
max |V(t) - V(0)| (V = elastic + gravitational): a tension step is measured against the actuator's
work, a release (no tension) against the potential energy it turns into motion; a run in which
nothing moves has scale 0 and relative balance 0 (or inf if the balance is not 0).  The
energies may be sampled more sparsely than the positions (NaN between their samples, see
:func:`fea_reference.rods.simulate`'s ``energy_every_s``): every energy measure is taken over the
finite samples, and the summary says how many there were.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field

import numpy as np

from vp_model.dynamics.spectrum import FFTPeak, fft_peak
from vp_model.results import to_jsonable

__all__ = ["RodsDynamicResult", "BALANCE_RULE"]


def _max_abs(a: np.ndarray) -> float:
    """max |a| over the finite samples (0 if there are none)."""
    a = np.abs(np.asarray(a, float))
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else 0.0


def _first_last(a: np.ndarray) -> tuple[float, float]:
    """The first and the last finite sample (NaN if there are none)."""
    a = np.asarray(a, float)
    k = np.flatnonzero(np.isfinite(a))
    return (float(a[k[0]]), float(a[k[-1]])) if k.size else (float("nan"), float("nan"))


#: how :attr:`RodsDynamicResult.energy_balance_relative` is normalised (in the summary)
BALANCE_RULE = (
    "max |E(t) - E(0) - W_tension(t) + W_friction(t)| / max(max |W_tension|, max |W_friction|, max kinetic, "
    "max |V(t) - V(0)|), V = elastic + gravitational"
)


@dataclass(frozen=True, eq=False)
class RodsDynamicResult:
    """A rods-reference time response (SI units) and its integrator statistics."""

    success: bool
    message: str
    method: str
    #: Output times (s), (N,).
    t: np.ndarray
    #: Disk centre positions (N, n_disks, 3) (m), base frame.
    disk_positions_m: np.ndarray
    #: Energies (J) at the output times: kinetic (disks, core, rods including their axial
    #: motion, actuator masses), elastic, gravitational.
    kinetic_j: np.ndarray
    elastic_j: np.ndarray
    gravity_j: np.ndarray
    #: Cumulative work of the rod tensions on the system (J), and the cumulative energy the
    #: friction dissipated (J, >= 0).
    tension_work_j: np.ndarray
    friction_work_j: np.ndarray
    #: Accepted time steps and Newton iterations over all steps.
    steps: int
    newton_iterations: int
    #: Unknowns of the discretised system.
    dofs: int
    wall_time_s: float
    planar: bool
    details: dict = field(default_factory=dict)
    #: Anything accepted but suspicious about this run, one sentence each.
    warnings: tuple = ()

    # --- derived series ------------------------------------------------------------------------
    @property
    def tip_path_m(self) -> np.ndarray:
        """Centre of the last disk over time (N, 3) (m)."""
        return self.disk_positions_m[:, -1, :]

    @property
    def t_end_s(self) -> float:
        return float(self.t[-1])

    @property
    def potential_j(self) -> np.ndarray:
        """Elastic + gravitational energy (J)."""
        return self.elastic_j + self.gravity_j

    @property
    def energy_j(self) -> np.ndarray:
        """Kinetic + elastic + gravitational energy (J)."""
        return self.kinetic_j + self.elastic_j + self.gravity_j

    @property
    def energy_balance_j(self) -> np.ndarray:
        """E(t) - E(0) - W_tension(t) + W_friction(t) (J): zero for an exact, consistent model
        (NaN where the energies were not sampled)."""
        return self.energy_j - _first_last(self.energy_j)[0] - self.tension_work_j + self.friction_work_j

    @property
    def energy_scale_j(self) -> float:
        """The energy that flowed through the run (J): the largest of max |W_tension|,
        max |W_friction|, max kinetic and max |V(t) - V(0)| (module text)."""
        pot = self.potential_j
        return max(
            _max_abs(self.tension_work_j),
            _max_abs(self.friction_work_j),
            _max_abs(self.kinetic_j),
            _max_abs(pot - _first_last(pot)[0]),
        )

    @property
    def energy_balance_relative(self) -> float:
        """max |energy_balance_j| / :attr:`energy_scale_j` (-): 0 for an exact integration."""
        err = _max_abs(self.energy_balance_j)
        scale = self.energy_scale_j
        if scale > 0:
            return err / scale
        return 0.0 if err == 0 else float("inf")

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the integration."""
        return (self.t[-1] - self.t[0]) / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    def window(self, fraction: float = 0.5) -> slice:
        """Samples of the last ``fraction`` of the record."""
        n = self.t.size
        return slice(min(n - 1, int(np.floor(n * (1 - fraction)))), n)

    def steady_state_disk_positions_m(self, fraction: float = 0.5) -> np.ndarray:
        """Time average of the disk positions over the last ``fraction`` of the record (m): the
        centre of the oscillation for an undamped response, the settled state for a damped one
        (the VP's rule, Sec. 6.4)."""
        return self.disk_positions_m[self.window(fraction)].mean(axis=0)

    def tip_x_stats(self, fraction: float = 1.0) -> dict:
        """Mean, min, max and peak-to-peak of the tip's x over the last ``fraction`` (m)."""
        x = self.tip_path_m[self.window(fraction), 0]
        return {
            "mean_m": float(x.mean()),
            "min_m": float(x.min()),
            "max_m": float(x.max()),
            "peak_to_peak_m": float(x.max() - x.min()),
        }

    def fft_peak(self, disk: int = -1, component: int = 0, **kw) -> FFTPeak:
        """FFT peak of a disk's displacement (Sec. 6.5's route, the VP's rule).

        ``disk`` is 1-based (or -1 for the tip); see :func:`vp_model.dynamics.spectrum.fft_peak`.
        """
        d = disk - 1 if disk > 0 else disk
        return fft_peak(self.t, self.disk_positions_m[:, d, component], **kw)

    def summary(self, fft_disk: int = -1) -> dict:
        """The JSON summary of ``vpfea dynamic --model rods``: the keys of the VP's summary
        (:meth:`vp_model.dynamics.result.DynamicResult.summary`; ``rtol``, ``atol``, ``nfev``,
        ``njev``, ``nlu`` are null: a fixed-step implicit integrator has none of them) plus
        ``newton_iterations`` and the relative energy balance."""
        tip = self.tip_x_stats()
        bal = self.energy_balance_j
        e0, e1 = _first_last(self.energy_j)
        out = {
            "model": "rods",
            "success": bool(self.success),
            "message": self.message,
            "method": self.method,
            "rtol": None,
            "atol": None,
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
            "post_time_s": float(self.details.get("post_time_s", 0.0)),
            "real_time_factor": self.real_time_factor,
            "nfev": None,
            "njev": None,
            "nlu": None,
            "steps": int(self.steps),
            "newton_iterations": int(self.newton_iterations),
            "dofs": int(self.dofs),
            "planar": bool(self.planar),
            "energy_balance_relative": self.energy_balance_relative,
            "energy_balance_reference": "the energy that flowed through the run: " + BALANCE_RULE,
            "energy_j": {
                "initial": e0,
                "final": e1,
                "max_abs_balance_error": _max_abs(bal),
                "final_balance_error": _first_last(bal)[1],
                "balance_scale": self.energy_scale_j,
                "max_abs_balance_relative": self.energy_balance_relative,
                "balance_rule": BALANCE_RULE,
                "samples": int(np.count_nonzero(np.isfinite(self.energy_j))),
                "friction_work_final": _first_last(self.friction_work_j)[1],
                "tension_work_final": _first_last(self.tension_work_j)[1],
            },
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
        out.update(to_jsonable({k: v for k, v in self.details.items() if k not in out}))
        if self.warnings:
            out["warnings"] = list(self.warnings)
        return to_jsonable(out)

    # --- files -------------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t_s": self.t,
            "disk_positions_m": self.disk_positions_m,
            "tip_path_m": self.tip_path_m,
            "kinetic_j": self.kinetic_j,
            "elastic_j": self.elastic_j,
            "gravity_j": self.gravity_j,
            "energy_j": self.energy_j,
            "friction_work_j": self.friction_work_j,
            "tension_work_j": self.tension_work_j,
            "energy_balance_j": self.energy_balance_j,
        }

    def save_npz(self, path) -> None:
        """All arrays plus the JSON summary (key ``summary_json``)."""
        np.savez_compressed(path, **self.arrays(), summary_json=np.array(json.dumps(self.summary())))

    def save_csv(self, path) -> None:
        """One row per output time: t, disk positions, energies and works (no VP coordinates)."""
        nd = self.disk_positions_m.shape[1]
        head = ["t_s"] + [f"disk{d + 1}_{c}_m" for d in range(nd) for c in "xyz"]
        head += ["kinetic_j", "elastic_j", "gravity_j", "energy_j", "friction_work_j", "tension_work_j"]
        cols = [
            self.t[:, None],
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
