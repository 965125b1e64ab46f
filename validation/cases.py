"""The paper's load cases, declared once with their provenance (Secs. 6.2-6.6)."""

from __future__ import annotations

from dataclasses import dataclass

from vp_model.loadcase import LoadCase

__all__ = ["PAPER_MU_ESTIMATE", "Case", "STATIC_CASES", "DYNAMIC_CASES", "get_case", "list_cases"]


#: Friction coefficient used for the paper's cases.  Table 1's value was lost; this estimate
#: matches the first friction iterations of Table 2's T_2-2 = 30 N column (the Table 2 study
#: in validation.studies refits it and predicts the T_1-1 column).
PAPER_MU_ESTIMATE = 0.3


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


STATIC_CASES: dict[str, Case] = {c.name: c for c in [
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
]}

#: Dynamic cases of Sec. 6.3: steps applied at t = 0.
DYNAMIC_CASES: dict[str, Case] = {
    "zero-actuation": _case("zero-actuation", {}, "Sec. 6.3, Fig. 8", "released from straight, rods slack",
                            start="straight"),
    "rod11-10N": _case("rod11-10N", {"1-1": 10.0}, "Sec. 6.3, Fig. 9",
                       "10 N step on rod 1-1 from the zero-actuation equilibrium"),
    "rod22-10N": _case("rod22-10N", {"2-2": 10.0}, "Sec. 6.3, Fig. 10",
                       "10 N step on rod 2-2 from the zero-actuation equilibrium"),
}


def get_case(name: str, dynamic: bool = False) -> Case:
    table = DYNAMIC_CASES if dynamic else STATIC_CASES
    if name not in table:
        raise KeyError(f"unknown case {name!r}; choose one of: {', '.join(table)}")
    return table[name]


def list_cases(dynamic: bool = False) -> str:
    table = DYNAMIC_CASES if dynamic else STATIC_CASES
    return "\n".join(f"{c.name:24s} {c.description}  [{c.source}]" for c in table.values())
