"""The kernels' source stamps parse each module's imports once per file version (vp_model.kernels.jit)."""

from __future__ import annotations

import os

import pytest

jit = pytest.importorskip("vp_model.kernels.jit")


def test_imports_are_parsed_once_per_version_and_again_after_an_edit(tmp_path):
    f = tmp_path / "mod.py"
    f.write_text("from vp_model.kernels import jit\n")
    first = jit._package_imports(str(f))
    assert first == {os.path.abspath(jit.__file__)}
    n = len(jit._IMPORTS)
    assert jit._package_imports(str(f)) == first and len(jit._IMPORTS) == n  # the memo, no new parse
    first.clear()  # a caller's copy: the memo is not changed through it
    assert jit._package_imports(str(f)) == {os.path.abspath(jit.__file__)}
    f.write_text("import os\n")  # another version (size and mtime): parsed again
    assert jit._package_imports(str(f)) == set()


def test_memoised_stamps_equal_fresh_ones():
    path = os.path.join(jit._PKG_DIR, "coupled_newmark.py")
    memo = jit.source_stamp(path)
    jit._STAMPS.clear()
    jit._IMPORTS.clear()
    assert jit.source_stamp(path) == memo
