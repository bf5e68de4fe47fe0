"""The one error type for scene problems: each diagnostic is `file:line:col: message`, then the
source line with a caret under the column."""

from __future__ import annotations

from dataclasses import dataclass

from lang.ir import Pos


@dataclass(frozen=True)
class Diagnostic:
    pos: Pos
    message: str
    source_line: str | None = None  # the text of line `pos.line`, without its newline

    def __str__(self) -> str:
        head = f"{self.pos}: {self.message}"
        if self.source_line is None:
            return head
        line = self.source_line.expandtabs(1).rstrip()
        caret = " " * (max(self.pos.col, 1) - 1) + "^"
        return f"{head}\n  {line}\n  {caret}"


class SceneError(Exception):
    """One or more problems with a scene file. `str()` gives the full, printable report."""

    def __init__(self, diagnostics: list[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__(str(self))

    def __str__(self) -> str:
        return "\n".join(str(d) for d in self.diagnostics)

    @property
    def first(self) -> Diagnostic:
        return self.diagnostics[0]


def error_at(pos: Pos, message: str, source: str | None = None) -> SceneError:
    """A SceneError for one position; `source` is the whole text of pos.file, if known."""
    line = None
    if source is not None and pos.line >= 1:
        lines = source.splitlines()
        if pos.line <= len(lines):
            line = lines[pos.line - 1]
    return SceneError([Diagnostic(pos, message, line)])
