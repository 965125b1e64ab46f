"""No compiled kernel is compiled twice for the sake of a literal argument.

numba types an integer or bool constant at a call site as ``Literal[int](0)`` /
``Literal[bool](True)`` and compiles the callee for that signature: a kernel that one call site
passes ``1`` and another a runtime ``n`` is compiled twice, each 0.3-2 s cold (measured on a cold
``vpfea warmup --jobs 1``: 5.3 s of its 153 s of compilation went to such second signatures of
``lu_solve``, ``_square_inverse``, ``chain_planar``, ``station_rows``, ``_rod_locals`` and the spatial
``gauss_solve``).  The kernels pass runtime values instead (``n - n + 1``, ``S >= 0``).

This test reads the sources (nothing is compiled): for every call, inside a compiled function, of
a package kernel that is not ``inline="always"`` (an inlined function is typed at its call site, not
compiled apart), an argument given as an int or bool literal must be that same literal at every
call site of that kernel, so that the literal adds no second signature.  It cannot see a literal
that reaches a call through a variable (``p = 0`` before a counting loop can make numba's type
inference compile the callee for ``Literal[int](0)`` on the way to int64); those were found by
the compile log and removed the same way.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DIRS = (ROOT / "vp_model" / "kernels", ROOT / "fea_reference" / "rods")


def _jit_decorator(dec) -> tuple[bool, bool]:
    """(is njit, is inline="always")."""
    call = dec if isinstance(dec, ast.Call) else None
    f = call.func if call is not None else dec
    name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
    if name != "njit":
        return False, False
    inline = any(
        k.arg == "inline" and isinstance(k.value, ast.Constant) and k.value.value == "always"
        for k in (call.keywords if call is not None else ())
    )
    return True, inline


def _kernels(tree) -> dict[str, tuple[ast.FunctionDef, bool]]:
    out = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            flags = [_jit_decorator(d) for d in node.decorator_list]
            if any(j for j, _ in flags):
                out[node.name] = (node, any(i for _, i in flags))
    return out


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts)


def _resolve(mod: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = mod.split(".")[: -node.level]
    return ".".join(base + ([node.module] if node.module else []))


def _call_sites():
    """{(module, kernel): [(file, line, {position: literal or None (runtime)})]} over the package."""
    trees = {}
    for d in DIRS:
        for path in sorted(d.glob("*.py")):
            trees[_module_name(path)] = (path, ast.parse(path.read_text(encoding="utf-8"), str(path)))
    kernels = {mod: _kernels(tree) for mod, (_, tree) in trees.items()}
    sites = defaultdict(list)
    for mod, (path, tree) in trees.items():
        names = {name: (mod, name) for name in kernels[mod]}
        for node in tree.body:
            if isinstance(node, ast.ImportFrom):
                src = _resolve(mod, node)
                for a in node.names:
                    if a.name in kernels.get(src, {}):
                        names[a.asname or a.name] = (src, a.name)
        for fn, _ in kernels[mod].values():
            for call in ast.walk(fn):
                if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id in names):
                    continue
                key = names[call.func.id]
                if kernels[key[0]][key[1]][1]:  # inline="always": typed where it is called
                    continue
                args = {
                    i: (a.value if isinstance(a, ast.Constant) and type(a.value) in (int, bool) else None)
                    for i, a in enumerate(call.args)
                }
                sites[key].append((path.name, call.lineno, args))
    return sites


def test_the_scan_sees_the_kernels_calls():
    """The scan finds the block solves' calls (a broken scan would pass the test below vacuously)."""
    sites = _call_sites()
    lu = sites[("vp_model.kernels.coupled_newton", "lu_solve")]
    assert len(lu) >= 8
    assert len(sites) >= 40


def test_no_kernel_gets_a_second_signature_from_a_literal_argument():
    bad = []
    for (mod, name), calls in sorted(_call_sites().items()):
        positions = {i for _, _, args in calls for i in args}
        for i in sorted(positions):
            given = {args.get(i, "absent") for _, _, args in calls}
            literals = {v for v in given if v is not None and v != "absent"}
            if literals and len(given - {"absent"}) > 1:
                where = [f"{f}:{ln}={args.get(i)!r}" for f, ln, args in calls if args.get(i) is not None]
                bad.append(f"{mod}.{name} argument {i}: literal at {', '.join(where)}, other values elsewhere")
    assert not bad, "\n".join(bad)
