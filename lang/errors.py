"""The one error type for scene problems: each diagnostic is `file:line:col: message`, then the
source line with a caret under the column."""

from __future__ import annotations

from dataclasses import dataclass

from lang.ir import Pos

# A source line longer than this is shown clipped to this many characters around the column,
# with "..." where it was cut: an error on a line of a megabyte prints a line, not a megabyte.
EXCERPT_WIDTH = 120

# A name or path quoted in a message is clipped to this many characters ("..." in the middle).
QUOTE_WIDTH = 80

# A report prints at most this many diagnostics, then "... and N more errors".
MAX_ERRORS_SHOWN = 50


def printable(text: str) -> str:
    """`text` with each control character (other than tab) replaced by '?', one for one, so
    that a source line cannot drive the terminal and the caret's column stays right."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() or c == "\t" else "?" for c in text)


def clip(text: str, width: int = QUOTE_WIDTH) -> str:
    """`text` for a message: clipped in the middle if long, control characters escaped."""
    if len(text) > width:
        text = text[:width // 2] + "..." + text[-(width // 2 - 3):]
    if not text.isprintable():
        text = "".join(c if c.isprintable() else f"\\x{ord(c):02x}" if ord(c) < 256
                       else f"\\u{ord(c):04x}" for c in text)
    return text


def quote(text: str, width: int = QUOTE_WIDTH) -> str:
    """`'text'` for a message, clipped and escaped as by `clip`."""
    return f"'{clip(text, width)}'"


def source_line(text: str | None, line: int) -> str | None:
    """Line `line` (from 1) of `text`, without its line break. Lines end at '\\n' only, as
    the parser counts them (a form feed or U+2028 inside a line does not start a new one)."""
    if text is None or line < 1:
        return None
    start = 0
    for _ in range(line - 1):
        start = text.find("\n", start) + 1
        if start == 0:
            return None
    end = text.find("\n", start)
    out = text[start:] if end < 0 else text[start:end]
    return out[:-1] if out.endswith("\r") else out


def excerpt(line: str, col: int, width: int = EXCERPT_WIDTH) -> tuple[str, int]:
    """(the part of `line` to print, the 0-based offset of column `col` in it)."""
    line = printable(line.expandtabs(1)).rstrip()
    at = max(col, 1) - 1
    if len(line) <= width:
        return line, at
    start = max(0, min(at - width // 2, len(line) - width))
    end = min(len(line), start + width)
    head = "..." if start > 0 else ""
    tail = "..." if end < len(line) else ""
    return head + line[start:end] + tail, at - start + len(head)


class FilePos(Pos):
    """The position of a problem with a file as a whole, not a place in it (the scene file
    named on the command line does not exist): line and column 0, printed as the file's
    name alone, so a report reads `missing.scene: file not found`."""

    __slots__ = ()

    def __str__(self) -> str:
        return self.file


@dataclass(frozen=True)
class Diagnostic:
    pos: Pos
    message: str
    source_line: str | None = None  # the text of line `pos.line`, without its newline

    def __str__(self) -> str:
        head = f"{self.pos}: {self.message}"
        if self.source_line is None:
            return head
        line, at = excerpt(self.source_line, self.pos.col)
        return f"{head}\n  {line}\n  {' ' * at}^"


class SceneError(Exception):
    """One or more problems with a scene file. `str()` gives the full, printable report:
    the first MAX_ERRORS_SHOWN diagnostics, then how many more there are. `stopped` is set
    when checking stopped early (too many errors, or a runaway scene), so there may be more
    problems than are listed."""

    def __init__(self, diagnostics: list[Diagnostic], stopped: bool = False):
        self.diagnostics = list(diagnostics)
        self.stopped = stopped
        super().__init__(str(self))

    def __str__(self) -> str:
        shown = self.diagnostics[:MAX_ERRORS_SHOWN]
        lines = [str(d) for d in shown]
        more = len(self.diagnostics) - len(shown)
        if more:
            lines.append(f"... and {more} more error{'s' * (more > 1)}"
                         + (" (checking stopped there)" if self.stopped else ""))
        return "\n".join(lines)

    @property
    def first(self) -> Diagnostic:
        return self.diagnostics[0]


def error_at(pos: Pos, message: str, source: str | None = None) -> SceneError:
    """A SceneError for one position; `source` is the whole text of pos.file, if known."""
    return SceneError([Diagnostic(pos, message, source_line(source, pos.line))])
