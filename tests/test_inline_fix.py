"""renderer/inline_fix.py: Numba's inliner with one deepcopy memo per inlined function."""

import numba
import pytest

from renderer import config  # noqa: F401  (installs the fix)
from renderer import inline_fix


def test_fix_is_installed_on_this_numba():
    # On a Numba release it was not checked against, install() declines and compiling gets
    # slower (a new feature set took 14-30 s instead of ~8 s): the skip says so.
    if not numba.__version__.startswith(inline_fix.VERIFIED):
        pytest.skip(f"renderer/inline_fix.py is not verified for numba {numba.__version__}: "
                    "read Numba's InlineWorker.inline_ir and extend VERIFIED if it applies")
    assert inline_fix.install()
    from numba.core import inline_closurecall as icc
    assert getattr(icc.InlineWorker.inline_ir, "_whitted_fix", False)


@numba.njit(inline="always", cache=False)
def _branchy(x, n):
    # several blocks and variables, so the callee's scope is shared by many blocks
    acc = 0.0
    for k in range(n):
        if k % 3 == 0:
            acc += x * k
        elif k % 3 == 1:
            acc -= x
        else:
            y = acc * 0.5
            acc = y + 1.0
    return acc


@numba.njit(cache=False)
def _twice(x, n):
    # two inlined copies of the same callee must stay independent
    return _branchy(x, n) + 2.0 * _branchy(x + 1.0, n + 1)


def test_inlined_copies_compute_what_python_computes():
    for x, n in [(0.5, 7), (2.0, 0), (-1.25, 13)]:
        want = _branchy.py_func(x, n) + 2.0 * _branchy.py_func(x + 1.0, n + 1)
        assert _twice(x, n) == want


def test_the_inlined_function_still_compiles_on_its_own():
    assert _branchy(0.5, 7) == _branchy.py_func(0.5, 7)
