"""Issue 24: a seeded fuzz of the command line's inputs -- tension CSV text, TOML designs and flag
values -- run in-process through :func:`validation.cli.main`.

The contract for every input: exit 0 with one standard JSON object on stdout, or exit 2 with one
line on stderr (``vpfea CMD: error: ...``; argparse's own refusals print the usage above it); never
a traceback, never another exit code.  The generator is :class:`random.Random` with fixed seeds (no
new dependency); the default run is a few dozen cases, ``-m slow`` runs many more.  The runs are
short (5 ms of dynamics, the paper contact on the numpy path) so that the fuzz tests the input
handling, not the solvers' speed.
"""

from __future__ import annotations

import json
import math
import random

import pytest

from vp_model import prototype
from vp_model.design import design_to_dict
from vp_model.design_io import _toml_table

from validation.cli import main

RODS = list(prototype().rod_names)
#: numbers in forms the parser must take ...
GOOD = ["0", "1", "2.5", "10", "1e-3", "+4", " 5 ", ".5", "3."]
#: ... and forms it must refuse (or that are out of range)
BAD = ["1_0", "nan", "inf", "-inf", "Infinity", "", " ", "abc", "0x10", "1,5", "\u0661\u0660", "1e400", "--1"]
BAD += ["1e", '"3"', "NaN", "-1", "1e-400", "\x00", "10 N", "true"]
FAST = ["--contact-model", "paper", "--backend", "numpy", "--json"]
DYN = ["dynamic", "--t-end", "0.005", "--dt-out", "0.001", "--start", "straight"] + FAST


def _strip_usage(lines: list[str]) -> list[str]:
    """argparse's usage block (``usage: ...`` and its indented continuation) before its error line."""
    if lines and lines[0].startswith("usage:"):
        i = 1
        while i < len(lines) and lines[i][:1].isspace():
            i += 1
        return lines[i:]
    return lines


def _check(capsys, argv: list[str], what: str) -> int:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    where = f"{what}\nvpfea {' '.join(map(repr, argv))}\nexit {code}\nstderr: {err[-2000:]}"
    assert "Traceback" not in err, where
    if code == 0:

        def refuse(token):
            raise AssertionError(f"non-standard JSON token {token}: {where}")

        assert isinstance(json.loads(out, parse_constant=refuse), dict), where
    else:
        assert code == 2, where
        lines = _strip_usage(err.strip().splitlines())
        assert len(lines) == 1 and lines[0].startswith(f"vpfea {argv[0]}: error: "), where
        assert out == "", where
    return code


# --- generators -----------------------------------------------------------------------------------


def _number(rng: random.Random, good: list[str]) -> str:
    return rng.choice(good) if rng.random() < 0.75 else rng.choice(BAD)


def gen_csv(rng: random.Random) -> bytes:
    """A tension CSV: mostly well formed (valid times and tensions), with one or two defects."""
    rods = rng.sample(RODS, rng.randint(1, 3))
    head = ["t_s"] + rods
    defects = set(rng.sample(["dup", "unknown", "empty", "time", "sep", "bom", "crlf", "token", "rows", "ragged"], 2))
    if rng.random() < 0.4:
        defects = {"bom", "crlf"} & defects  # a well-formed file, with at most harmless variants
    if "dup" in defects:
        head.append(rods[0])
    if "unknown" in defects:
        head.append(rng.choice(["9-9", "1-4", "T_S", "t_s", "1 -1"]))
    if "empty" in defects:
        head.append("")
    n = rng.randint(0, 4) if "rows" in defects else rng.randint(2, 5)
    t, rows = 0.0, []
    for _ in range(n):
        vals = [f"{rng.uniform(0, 10):.3g}" if rng.random() < 0.8 else "0" for _ in head[1:]]
        rows.append([f"{t:.4g}"] + vals)
        t += rng.choice([0.001, 0.002, 0.004])
    if rows and "time" in defects:
        i = rng.randrange(len(rows))
        rows[i][0] = rng.choice(["-0.5", rows[i - 1][0] if i else "-1", "1_0", "nan"])
    if rows and "token" in defects:
        r = rng.choice(rows)
        r[rng.randrange(len(r))] = rng.choice(BAD)
    if rows and "ragged" in defects:
        rng.choice(rows).append("1")
    sep = rng.choice([";", "\t"]) if "sep" in defects else ","
    eol = "\r\n" if "crlf" in defects else "\n"
    text = eol.join(sep.join(r) for r in [head] + rows) + eol
    data = text.encode("utf-8", errors="surrogatepass")
    return (b"\xef\xbb\xbf" + data) if "bom" in defects else data


def _leaves(d, path=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(d, list) and d and isinstance(d[0], dict):
        for i, v in enumerate(d):
            yield from _leaves(v, path + (i,))
    else:
        yield path


def _set(d, path, value):
    for k in path[:-1]:
        d = d[k]
    if value is _DELETE:
        del d[path[-1]]
    else:
        d[path[-1]] = value


_DELETE = object()
ODD = [True, False, "x", "1_0", -1.0, 0, 0.0, math.nan, math.inf, -math.inf, [], [1, 2], {"a": 1}, 1e300, 2**70]


def gen_toml(rng: random.Random) -> bytes:
    """A design file: the prototype with one to three mutations (a leaf of another kind, scaled,
    deleted, an unknown key, a changed count, odd hole angles or end disk), or raw damage."""
    d = design_to_dict(prototype())
    if rng.random() < 0.45:
        return _valid_variant(rng, d)
    for _ in range(rng.randint(1, 3)):
        op = rng.choice(["odd", "scale", "scale", "delete", "unknown", "count", "angles", "end", "segments"])
        paths = list(_leaves(d))
        if not paths:
            break
        path = rng.choice(paths)
        if op == "odd":
            _set(d, path, rng.choice(ODD))
        elif op == "scale":
            leaf = d
            for k in path:
                leaf = leaf[k]
            if isinstance(leaf, float):
                _set(d, path, leaf * rng.uniform(0.8, 1.25))
        elif op == "delete":
            _set(d, path, _DELETE)
        elif op == "unknown":
            _set(d, path[:-1] + ("colour",), "red")
        elif op == "count":
            seg = rng.choice(d["segments"])
            seg[rng.choice(["n_disks", "n_rods"])] = rng.choice([0, 1, 2, 3, 4, 5, -1, 2.0, True])
        elif op == "angles":
            seg = rng.choice(d["segments"])
            k = seg.get("n_rods", 3) if isinstance(seg.get("n_rods"), int) else 3
            pool = [0.0, 1.0, 2.1, 4.2, 5.5, True, math.nan, "a"]
            seg["hole_angles_rad"] = [rng.choice(pool) for _ in range(rng.choice([k, k, k - 1, k + 1]))]
        elif op == "end":
            rng.choice(d["segments"])["rod_termination_disk"] = rng.choice([-1, 0, 1, 4, 6, 8, 9, True, 2.5])
        elif op == "segments":  # the last mutation: the others need the segments' tables
            d["segments"] = rng.choice([5, "abc", [], {"n_disks": 4}, [1, 2]])
            break
    lines: list[str] = []
    try:
        _toml_table(d, "", lines)
        text = "\n".join(lines) + "\n"
    except TypeError:  # a value the writer has no TOML for: write an invalid file instead
        text = "segments = ?\n"
    damage = rng.random()
    if damage < 0.08:
        text = text[: rng.randrange(len(text))]
    elif damage < 0.12:
        text = "a = " + "[" * 3000 + "]" * 3000 + "\n"
    elif damage < 0.15:
        return text.encode()[:200] + bytes([rng.randrange(128, 256)]) + text.encode()[200:]
    return text.encode()


def _valid_variant(rng: random.Random, d: dict) -> bytes:
    """A valid design unlike the prototype: other counts, materials, spacings, end disks, or the
    optional keys left out (their defaults)."""
    for seg in d["segments"]:
        seg["n_disks"] = rng.randint(1, 5)
        seg["n_rods"] = rng.choice([0, 2, 3, 3])
        seg["disk_spacing_m"] *= rng.uniform(1.0, 1.5)
        for key in ("published_disk_mass_kg", "published_radial_inertia_kg_m2", "hole_radius_m"):
            if rng.random() < 0.5:
                seg.pop(key)
        for part in ("core", "rod"):
            mat = seg[part]["material"]
            mat["youngs_modulus_pa"] *= rng.uniform(0.5, 2.0)
            mat["density_kg_m3"] *= rng.uniform(0.5, 2.0)
    if rng.random() < 0.3:
        d["segments"][0]["rod_termination_disk"] = rng.randint(1, d["segments"][0]["n_disks"])
    if rng.random() < 0.3:
        d.pop("provenance")
    lines: list[str] = []
    _toml_table(d, "", lines)
    return ("\n".join(lines) + "\n").encode()


FLAGS_STATIC = {
    "--gravity": ["0", "9.81", "20"],
    "--subsegments": ["1", "2", "3"],
    "--friction-iterations": ["6", "10"],
    "--contact-regularization": ["0.001", "0.01"],
    "--tension": [f"{r}={v}" for r in ("1-1", "2-2") for v in ("0", "5", "12.5")],
}
FLAGS_DYNAMIC = {
    "--rtol": ["1e-3", "1e-6", "0.1"],
    "--atol": ["1e-6", "1e-3"],
    "--period-tol": ["1e-3", "0.01", "0.05"],
    "--rho-inf": ["0", "0.5", "1"],
    "--ramp": ["0", "0.002", "0.01"],
    "--fft-disk": ["1", "4", "8", "9"],
    "--d-sat": ["0.01", "0.05"],
    "--dt-out": ["0.001", "0.0025", "0.01"],
    "--gravity": ["0", "9.81"],
    "--tension": ["1-1=5", "2-2=3.5", "9-9=1", "1-1=", "=3", "1-1"],
}


def gen_flags(rng: random.Random) -> list[str]:
    """A static or dynamic command with one to three flags, their values good or bad."""
    static = rng.random() < 0.5
    table = FLAGS_STATIC if static else FLAGS_DYNAMIC
    argv = ["static"] + FAST if static else list(DYN)
    for flag in rng.sample(sorted(table), rng.randint(1, 3)):
        value = _number(rng, table[flag])
        if flag == "--tension" and value in BAD:
            value = f"1-1={value}"
        argv += [flag, value]
    return argv


# --- the fuzz --------------------------------------------------------------------------------------


def _fuzz(capsys, tmp_path, kind: str, seed: int, cases: int) -> dict:
    rng = random.Random(f"{kind}-{seed}")
    codes = {0: 0, 2: 0}
    for i in range(cases):
        if kind == "csv":
            f = tmp_path / f"t{i}.csv"
            f.write_bytes(gen_csv(rng))
            argv, what = DYN + ["--tension-csv", str(f)], f"CSV {f.read_bytes()!r}"
        elif kind == "toml":
            f = tmp_path / f"d{i}.toml"
            f.write_bytes(gen_toml(rng))
            argv, what = ["static", "--robot", str(f)] + FAST, f"TOML {f.read_bytes()[:3000]!r}"
        else:
            argv, what = gen_flags(rng), "flags"
        codes[_check(capsys, argv, f"{kind} seed {seed} case {i}: {what}")] += 1
    return codes


@pytest.mark.parametrize("kind, cases", [("csv", 14), ("toml", 14), ("flags", 14)])
def test_fuzz_clear_error_or_valid_result(capsys, tmp_path, kind, cases):
    codes = _fuzz(capsys, tmp_path, kind, seed=24, cases=cases)
    # the generators reach both outcomes: valid inputs are run, bad ones refused
    assert codes[0] >= 2 and codes[2] >= 2, codes


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(1, 6))
@pytest.mark.parametrize("kind", ["csv", "toml", "flags"])
def test_fuzz_many_seeds(capsys, tmp_path, kind, seed):
    _fuzz(capsys, tmp_path, kind, seed=seed, cases=60)
