"""A compile-time fix for Numba's `inline='always'` (numba issues 8989 and 9204).

For each inlined call, Numba's `InlineWorker.inline_ir` deep-copies the callee's IR twice,
block by block with a fresh `deepcopy` memo per block, so the callee's scope (every variable
of the function) is copied once per block: blocks x variables per inlined call, twice. That
made most of the kernels' compile time. Two changes, nothing else:

* `inline_function` (the path of `inline='always'` on jitted functions) hands `inline_ir` a
  callee IR it has just built for this one call and throws away the second copy it gets
  back, so here those two copies are skipped: the fresh IR is used as is.
* Any other use of `inline_ir` (overloads, whose IR is cached and reused) still copies, but
  the blocks of one callee share one memo, so its scope is copied once, as one deepcopy of
  the whole IR would.

It is applied only to the Numba releases it was read against and tested with (`VERIFIED`),
and only if their code looks as expected: elsewhere nothing is patched and compiling is only
slower. tests/test_inline_fix.py checks it is in place (and says so when it is skipped).
"""

from __future__ import annotations

import copy as _copy

VERIFIED = ("0.68.",)  # Numba releases whose inline_closurecall this was checked against


class _InlineCopy:
    """Stands in for the `copy` module inside numba.core.inline_closurecall, whose only use of
    it is `copy.deepcopy(block)` in `InlineWorker.inline_ir`'s `copy_ir`."""

    def __init__(self, block_type):
        self._block = block_type
        self.memos: dict | None = None  # per callee scope, while an inline_ir call runs
        self.fresh = False              # the callee IR is this call's own (inline_function)

    def deepcopy(self, x, memo=None):
        if memo is None and isinstance(x, self._block):
            if self.fresh:
                return x
            if self.memos is not None:
                memo = self.memos.setdefault(id(x.scope), {})
        return _copy.deepcopy(x, memo)

    def __getattr__(self, name):
        return getattr(_copy, name)


def install() -> bool:
    """Patch numba.core.inline_closurecall once; False (and no patch) if it is not the
    code this was written for."""
    try:
        import numba
        if not numba.__version__.startswith(VERIFIED):
            return False
        from numba.core import inline_closurecall as icc
        from numba.core import ir
        worker = icc.InlineWorker
        inline_ir, inline_function = worker.inline_ir, worker.inline_function
        worker.run_untyped_passes  # noqa: B018  (inline_function's first step)
    except (ImportError, AttributeError):
        return False
    if getattr(inline_ir, "_whitted_fix", False):
        return True
    if icc.copy is not _copy:
        return False
    shim = _InlineCopy(ir.Block)

    def patched_inline_ir(self, *args, **kwargs):
        saved = shim.memos, shim.fresh
        shim.memos = {}
        try:
            return inline_ir(self, *args, **kwargs)
        finally:
            shim.memos, shim.fresh = saved

    def patched_inline_function(self, caller_ir, block, i, function, arg_typs=None):
        # Numba's own body, with the callee IR marked as this call's own.
        callee_ir = self.run_untyped_passes(function)
        freevars = function.__code__.co_freevars
        saved = shim.fresh
        shim.fresh = True
        try:
            return inline_ir(self, caller_ir, block, i, callee_ir, freevars,
                             arg_typs=arg_typs)
        finally:
            shim.fresh = saved

    patched_inline_ir._whitted_fix = True
    patched_inline_function._whitted_fix = True
    icc.copy = shim
    worker.inline_ir = patched_inline_ir
    worker.inline_function = patched_inline_function
    return True
