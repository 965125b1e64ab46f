"""The first use's compile notice: a line while numba compiles a kernel of vp_model, none on a cache load."""

import io

import numba
import pytest

from vp_model import backend
from vp_model.kernels import compile_notice


@pytest.fixture
def notice():
    stream = io.StringIO()
    n = compile_notice.install(stream, "vpfea static")
    yield n, stream
    compile_notice.uninstall()


def _inner(x):
    return x * 2.0


def _outer(x):
    return _INNER(x) + 1.0


# two functions posing as vp_model kernels (one calling the other), compiled lazily without a cache
_inner.__module__ = _outer.__module__ = "vp_model.kernels._notice_test"
_INNER = numba.njit(_inner)
_OUTER = numba.njit(_outer)


def _fresh_kernels():
    return _OUTER, _INNER


def test_a_compilation_is_announced_once_with_one_line_per_top_level_kernel(notice):
    n, stream = notice
    outer, inner = _fresh_kernels()
    assert outer(1.5) == 4.0
    text = stream.getvalue().splitlines()
    assert text[0].startswith("vpfea static: compiling the VP's numba kernels once for this install")
    # the callee compiled inside the caller: one line, the top-level kernel, with its seconds
    assert len(text) == 2 and text[1].strip().startswith("_notice_test._outer: ") and text[1].endswith(" s")
    assert [name for name, _ in n.compiled] == ["_notice_test._outer"] and n.compiled[0][1] > 0
    inner(2.0)  # already compiled (as the callee): no event, no line
    outer(3.0)  # in memory: no compilation
    assert len(stream.getvalue().splitlines()) == 2


def test_functions_outside_vp_model_are_not_announced(notice):
    _, stream = notice
    assert numba.njit(lambda x: x + 1)(1) == 2
    assert stream.getvalue() == ""


def test_backend_installs_the_notice_when_the_kernels_are_imported():
    import vp_model.kernels.jit  # noqa: F401 -- the kernels imported, as after a numba decision

    stream = io.StringIO()
    try:
        backend.announce_compilation(stream, "vpfea modes")  # the kernels are imported: installed at once
        assert compile_notice._ACTIVE and compile_notice._ACTIVE[0].stream is stream
    finally:
        from vp_model.kernels.notice_request import REQUEST

        REQUEST.clear()
        compile_notice.uninstall()
