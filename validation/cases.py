"""The paper's load cases, declared once with their provenance (Secs. 6.2-6.6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vp_model.loadcase import LoadCase

__all__ = [
    "PAPER_MU_ESTIMATE",
    "Case",
    "STATIC_CASES",
    "DYNAMIC_CASES",
    "FRICTION_CASES",
    "get_case",
    "list_cases",
    "PublishedNumber",
    "PUBLISHED",
    "TABLE2",
    "TABLE3",
    "PAPER_FFT_RECORD_S",
    "published",
    "printed_resolution",
]


#: Friction coefficient used for the paper's cases.  Table 1's value was lost.  The Table 2
#: study (:mod:`validation.studies.friction`) fits mu = 0.218 to the T_2-2 = 30 N column
#: (RMS 0.12 decades over iterations 1-5) and mu = 1.39 to the T_1-1 column (RMS 0.65 decades:
#: no mu reproduces that column's slow contraction); no single mu fits both, so the suite uses
#: the column that one mu does reproduce.  (Was 0.3, a first estimate from the same column.)
PAPER_MU_ESTIMATE = 0.22


@dataclass(frozen=True)
class Case:
    """A named load case with where it comes from in the paper."""

    name: str
    load: LoadCase
    #: Section / figure / table of the paper.
    source: str
    description: str = ""
    #: How a dynamic run starts: "straight" or "equilibrium" (zero-actuation equilibrium).
    start: str = "equilibrium"


def _case(name: str, tensions: dict[str, float], source: str, description: str, start: str = "equilibrium") -> Case:
    return Case(name, LoadCase(tensions_n=tensions, name=name), source, description, start)


STATIC_CASES: dict[str, Case] = {
    c.name: c
    for c in [
        _case("zero-actuation", {}, "Sec. 6.5, Fig. 13", "gravity only, rods slack", start="straight"),
        _case("rod11-10N", {"1-1": 10.0}, "Secs. 6.4, 6.6; Figs. 11, 16", "rod 1-1 pulled with 10 N"),
        _case("rod11-20N", {"1-1": 20.0}, "Sec. 6.6, Fig. 16", "rod 1-1 pulled with 20 N"),
        _case("rod11-30N", {"1-1": 30.0}, "Secs. 6.2, 6.6; Table 2, Figs. 7a, 16, 17", "rod 1-1 pulled with 30 N"),
        _case("rod22-5N", {"2-2": 5.0}, "Sec. 6.6, Fig. 18", "rod 2-2 pulled with 5 N"),
        _case("rod22-10N", {"2-2": 10.0}, "Secs. 6.4, 6.6; Table 3, Figs. 12, 18", "rod 2-2 pulled with 10 N"),
        _case("rod22-15N", {"2-2": 15.0}, "Sec. 6.6, Fig. 18", "rod 2-2 pulled with 15 N"),
        _case("rod22-30N", {"2-2": 30.0}, "Sec. 6.2; Table 2, Fig. 7b", "rod 2-2 pulled with 30 N"),
        _case("rod11-25N-rod22-5N", {"1-1": 25.0, "2-2": 5.0}, "Sec. 6.6, Fig. 19", "rod 1-1 25 N with rod 2-2 5 N"),
        _case("rod11-25N-rod22-10N", {"1-1": 25.0, "2-2": 10.0}, "Sec. 6.6, Fig. 19", "rod 1-1 25 N with rod 2-2 10 N"),
        _case("rod11-25N-rod22-15N", {"1-1": 25.0, "2-2": 15.0}, "Sec. 6.6, Fig. 19", "rod 1-1 25 N with rod 2-2 15 N"),
    ]
}

#: Dynamic cases of Sec. 6.3: steps applied at t = 0.
DYNAMIC_CASES: dict[str, Case] = {
    "zero-actuation": _case(
        "zero-actuation", {}, "Sec. 6.3, Fig. 8", "released from straight, rods slack", start="straight"
    ),
    "rod11-10N": _case(
        "rod11-10N", {"1-1": 10.0}, "Sec. 6.3, Fig. 9", "10 N step on rod 1-1 from the zero-actuation equilibrium"
    ),
    "rod22-10N": _case(
        "rod22-10N", {"2-2": 10.0}, "Sec. 6.3, Fig. 10", "10 N step on rod 2-2 from the zero-actuation equilibrium"
    ),
}


def get_case(name: str, dynamic: bool = False) -> Case:
    table = DYNAMIC_CASES if dynamic else STATIC_CASES
    if name not in table:
        raise KeyError(f"unknown case {name!r}; choose one of: {', '.join(table)}")
    return table[name]


def list_cases(dynamic: bool = False) -> str:
    table = DYNAMIC_CASES if dynamic else STATIC_CASES
    return "\n".join(f"{c.name:24s} {c.description}  [{c.source}]" for c in table.values())


#: Friction-iteration cases of Sec. 6.2 (Table 2, Fig. 7): planar, 30 N, 10 iterations as reference.
FRICTION_CASES: dict[str, Case] = {
    "T11-30N": _case("rod11-30N", {"1-1": 30.0}, "Sec. 6.2, Table 2, Fig. 7a", "rod 1-1 pulled with 30 N"),
    "T22-30N": _case("rod22-30N", {"2-2": 30.0}, "Sec. 6.2, Table 2, Fig. 7b", "rod 2-2 pulled with 30 N"),
}

#: Record length implied by the published frequencies (s): both sit on the 1/2.56 s grid
#: (7.8125 Hz = 20 bins, 9.765625 Hz = 25 bins; docs/READING-NOTES.md).
PAPER_FFT_RECORD_S = 2.56


# --- every published number (docs/READING-NOTES.md), declared with its source ----------------


@dataclass(frozen=True)
class PublishedNumber:
    """One number printed in the paper, with where it comes from and how we answer it.

    ``kind`` says what the harness compares it with (see
    :mod:`validation.studies.reproduction`): ``input`` (a Table 1 / Sec. 6.6 value the
    design must hold), ``friction`` (Table 2), ``dynamic-vs-static`` (Sec. 6.4, Table 3),
    ``fea`` (Sec. 6.5), ``frequency``, ``size``, ``oscillation`` (Fig. 8) or ``experiment``
    (Sec. 6.6, measured shapes lost with the figures).
    """

    key: str
    quantity: str
    value: float
    unit: str
    source: str
    kind: str
    #: Load case name (STATIC_CASES / FRICTION_CASES) the number belongs to, if any.
    case: str = ""
    #: Disk (1-based) or iteration the number refers to, if any.
    index: int | None = None
    note: str = ""
    #: significant digits as printed in the paper, where the float's shortest form hides them
    #: (trailing zeros: "2.100e11", "30 mm", "2.20e-9"); None = the digits of ``value`` itself
    digits: int | None = None

    @property
    def resolution(self) -> float:
        """Half a unit in the last printed digit (in ``unit``): the published precision."""
        return printed_resolution(self.value, self.digits)


def _significant_digits(value: float) -> int:
    """Significant digits of the shortest decimal form of ``value`` (``repr``), trailing ".0" dropped."""
    mant = repr(float(value)).lower().split("e")[0].lstrip("-")
    if mant.endswith(".0"):
        mant = mant[:-2]
    return max(1, len(mant.replace(".", "").lstrip("0")))


def printed_resolution(value: float, digits: int | None = None) -> float:
    """Half a unit in the last of ``digits`` significant digits of ``value`` (its own unit): what a
    number printed to that many digits is known to (0 for 0)."""
    v = abs(float(value))
    if v == 0.0:
        return 0.0
    n = digits if digits is not None else _significant_digits(value)
    return 0.5 * 10.0 ** (math.floor(math.log10(v)) - n + 1)


def _t2(col: str, values: list[float]) -> list[PublishedNumber]:
    rod = {"T11": "1-1", "T22": "2-2"}[col]
    return [
        PublishedNumber(
            f"table2-{col}-it{k}",
            f"contact force error after iteration {k}, T_{rod} = 30 N",
            v,
            "%",
            f"Table 2 (Sec. 6.2), iteration {k}",
            "friction",
            f"{col}-30N",
            k,
            digits=3,
        )
        for k, v in enumerate(values, start=1)
    ]


#: Table 2: maximum contact-force magnitude error (%) per iteration relative to iteration 10.
TABLE2 = {
    "T11": [27.9, 5.71, 1.12, 2.21e-1, 4.34e-2, 8.50e-3, 1.68e-3, 3.16e-4, 7.71e-5],
    "T22": [37.8, 3.91, 2.32e-1, 8.96e-3, 2.13e-4, 2.76e-6, 8.42e-8, 2.24e-8, 2.20e-9],
}

#: Table 3: dynamic steady state vs static equilibrium, rod 2-2 at 10 N, paper % per disk 1..8.
TABLE3 = [0.0735, 0.0684, 0.0502, 0.2448, 0.5221, 0.9805, 1.5957, 2.2165]

PUBLISHED: tuple[PublishedNumber, ...] = tuple(
    [
        # Table 1 and Sec. 6.6: inputs the design must hold
        PublishedNumber("table1-mass-P", "lumped disk mass, proximal", 2.869e-3, "kg", "Table 1", "input"),
        PublishedNumber("table1-mass-D", "lumped disk mass, distal", 2.269e-3, "kg", "Table 1", "input"),
        PublishedNumber("table1-J", "core and rod second moment of area", 5.743e-14, "m^4", "Table 1", "input"),
        PublishedNumber("table1-E", "core and rod Young's modulus", 2.100e11, "Pa", "Table 1", "input", digits=4),
        PublishedNumber("table1-rh", "routing hole radius", 12.5e-3, "m", "Table 1", "input"),
        PublishedNumber("table1-dsat", "saturation velocity d_sat", 0.05, "m/s", "Table 1, Sec. 4.5", "input"),
        PublishedNumber(
            "table1-Ixx-P",
            "radial moment of inertia, proximal (printed)",
            7.690e-6,
            "kg m^2",
            "Table 1",
            "input",
            note="doubtful: about 30x the geometric value",
            digits=4,
        ),
        PublishedNumber(
            "table1-Ixx-D",
            "radial moment of inertia, distal (printed)",
            3.894e-6,
            "kg m^2",
            "Table 1",
            "input",
            note="doubtful: about 30x the geometric value",
        ),
        PublishedNumber("sec66-L0", "disk spacing L_0", 30e-3, "m", "Sec. 6.6", "input", digits=2),
        PublishedNumber("sec66-d", "core and rod diameter", 1.04e-3, "m", "Sec. 6.6", "input"),
        PublishedNumber("sec66-length", "core length", 0.240, "m", "Sec. 6.6", "input", digits=3),
        PublishedNumber("sec66-disk-d", "disk diameter", 30e-3, "m", "Sec. 6.6", "input", digits=2),
        PublishedNumber("sec66-disk-t", "disk thickness", 2e-3, "m", "Sec. 6.6", "input"),
        PublishedNumber("sec66-hole-d", "routing hole diameter", 1.75e-3, "m", "Sec. 6.6", "input"),
        PublishedNumber(
            "sec61-beta0",
            "initial curvature of zero-actuation runs (avoids k = 0)",
            -0.001,
            "1/m",
            "Sec. 6.1",
            "stability",
            "zero-actuation",
        ),
        # Sec. 6.2 and Table 2
        *_t2("T11", TABLE2["T11"]),
        *_t2("T22", TABLE2["T22"]),
        PublishedNumber("sec62-iterations", "friction iterations used (< 1 % error)", 6, "-", "Sec. 6.2", "friction"),
        PublishedNumber(
            "sec62-max-tension", "largest rod tension simulated and tested", 30.0, "N", "Sec. 6.2", "input"
        ),
        # Fig. 8
        PublishedNumber(
            "fig8-tip-p2p",
            "zero-actuation tip oscillation, peak to peak",
            9.48e-3,
            "m",
            "Fig. 8 caption",
            "oscillation",
            "zero-actuation",
        ),
        PublishedNumber(
            "fig8-tip-mean",
            "zero-actuation tip oscillation centre x",
            -4.74e-3,
            "m",
            "Fig. 8 caption",
            "oscillation",
            "zero-actuation",
        ),
        # Sec. 6.4, Table 3
        PublishedNumber(
            "sec64-rod11-10N",
            "static vs dynamic steady state, max disk error (disk 8)",
            0.2939,
            "%",
            "Sec. 6.4, Fig. 11",
            "dynamic-vs-static",
            "rod11-10N",
            8,
        ),
        *[
            PublishedNumber(
                f"table3-disk{k}",
                f"static vs dynamic steady state, disk {k}",
                v,
                "%",
                f"Table 3, disk {k}",
                "dynamic-vs-static",
                "rod22-10N",
                k,
            )
            for k, v in enumerate(TABLE3, start=1)
        ],
        PublishedNumber(
            "table3-mm",
            "static vs dynamic steady state, disk 8 in mm",
            5.3e-3,
            "m",
            "Sec. 6.4 text beside Table 3",
            "dynamic-vs-static",
            "rod22-10N",
            8,
            note="the paper's own conversion: 2.2165 % of the disk's ~239 mm distance from the base",
        ),
        # Sec. 6.5
        PublishedNumber(
            "sec65-vp-vs-fea",
            "VP static vs static FEA, zero actuation, max disk error",
            0.2958,
            "%",
            "Sec. 6.5, Fig. 13",
            "fea",
            "zero-actuation",
        ),
        PublishedNumber(
            "sec65-f1-vp",
            "fundamental frequency, VP dynamics (FFT)",
            7.81,
            "Hz",
            "Sec. 6.5, Fig. 14",
            "frequency",
            "zero-actuation",
            note="20 bins of 1/2.56 s",
        ),
        PublishedNumber(
            "sec65-f1-fea",
            "fundamental frequency, COMSOL dynamic FEA (FFT)",
            9.76,
            "Hz",
            "Sec. 6.5, Fig. 14",
            "frequency",
            "zero-actuation",
            note="25 bins of 1/2.56 s",
        ),
        PublishedNumber("sec65-fea-elements", "COMSOL mesh size ('Fine')", 6964, "elements", "Sec. 6.5", "size"),
        PublishedNumber("sec44-coords", "VP static model coordinates", 16, "-", "Secs. 4.4, 3.1", "size"),
        PublishedNumber("sec65-states", "VP dynamic model states", 32, "-", "Sec. 6.5", "size"),
        # Sec. 6.6 experiments
        PublishedNumber(
            "sec66-exp-rod11",
            "experiment vs static VP, max disk error (disk 8, rod 1-1 30 N)",
            4.89,
            "%",
            "Sec. 6.6, Figs. 16-17",
            "experiment",
            "rod11-30N",
            8,
        ),
        PublishedNumber(
            "sec66-exp-rod22",
            "experiment vs static VP, max disk error (disk 8, rod 2-2 10 N)",
            5.53,
            "%",
            "Sec. 6.6, Fig. 18",
            "experiment",
            "rod22-10N",
            8,
        ),
        PublishedNumber(
            "sec66-exp-mixed",
            "experiment vs static VP, max disk error (disk 7, 25 N + 5 N)",
            8.02,
            "%",
            "Sec. 6.6, Fig. 19",
            "experiment",
            "rod11-25N-rod22-5N",
            7,
        ),
        PublishedNumber(
            "sec66-curvature-error", "image-processing curvature error", 1.637, "%", "Sec. 6.6", "experiment"
        ),
    ]
)


def published(key: str) -> PublishedNumber:
    """The published number with this key."""
    for p in PUBLISHED:
        if p.key == key:
            return p
    raise KeyError(f"unknown published number {key!r}")
