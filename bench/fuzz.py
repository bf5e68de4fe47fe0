"""Fuzz the scene language and the `whitted` command line for a fixed time budget, and report
what was found.

    python bench/fuzz.py                       # 60 s, seed 0, findings to ./fuzz-findings/
    python bench/fuzz.py --budget 300 --seed 7 --out /tmp/findings
    python bench/fuzz.py --max-inputs 2000     # stop after 2000 inputs (or the budget)

Inputs come three ways: `grammar` (random scenes from the language's real keywords, objects
and parameters, with hostile values: 1e999, 1e-999, 400-digit numbers, Unicode digits, deep
nesting, exponential `use`, repeated and cyclic includes, huge matrices, long lines, Unicode,
invalid UTF-8, a byte order mark, NULs, CR line ends), `mutation` (bit flips, deletions,
duplications, splices and token swaps of examples/*.scene) and `bytes` (raw random bytes).

Input number i of seed s is always the same bytes (it is generated from its own
random.Random seeded with "s:i"), so a run is deterministic for its seed; the budget only
decides how many inputs are tried (--max-inputs fixes that too).

Each input is parsed in a worker process (so that a hang or a crash cannot stop the run),
with `lang.parse_text` (or `lang.parse_file` for bytes that are not UTF-8), under a per-input
time limit, and classified:

  accepted      a scene; then `fmt` must round-trip it (parsing its output gives an equal
                IR), the same text with a byte order mark and with CRLF line ends must give
                the same IR, the JSON and POV-Ray translators must not raise anything but
                SceneError, and the renderer's packer (renderer.pack: numpy, no kernel is
                compiled; --no-pack skips it) must not refuse it: what check accepts,
                render must accept
  scene-error   a clean lang.SceneError: every diagnostic `file:line:col: message` with a real
                position (not 0:0, not past the end of the file), a one-line message, an
                excerpt that is the line it names, nothing unprintable, no traceback or
                internal repr, at most 5,000 characters a diagnostic
  finding       anything else: another exception (deduplicated by its type and innermost
                lang/ frame), a malformed SceneError, a parse over the time limit (its stack
                is sampled by faulthandler), the worker dying (memory, a signal)

Every --cli-every-th input, and the first input of each distinct finding, also goes through
the real command line in a subprocess: `whitted check FILE`, `whitted fmt FILE` and
`whitted pov FILE -o OUT.pov`; a finding there is a traceback on stderr, an exit status other
than 0/1/2, a time-out, a check/fmt status that disagrees with the in-process result, an
error message without a position, or a partial or temporary output file left after a
failure. `render` and `povray` are never run (each compiles Numba kernels).

Each distinct finding is shrunk (lines, then bytes) while it still gives the same finding,
and written to --out (created only when there is a finding) as NN-NAME.scene (the exact
bytes) and NN-NAME.txt (what happened, the traceback, how to reproduce); report.txt there
repeats the report. Includes in a reproducer name the fixture files this script writes in
its scratch folder (leaf.scene, cycle-a.scene, ...; see _make_fixtures) or copies of
examples/. Exit status 0 when nothing was found, 1 when something was, 2 on usage errors.
"""

from __future__ import annotations

import argparse
import dataclasses
import faulthandler
import json
import math
import multiprocessing
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter, deque
from pathlib import Path
from random import Random

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

EXAMPLES_DIR = ROOT / "examples"

GENERATORS = ("grammar", "mutation", "bytes")
WEIGHTS = (0.45, 0.40, 0.15)

PARSE_TIMEOUT = 2.0       # seconds for one input in process (parse and the accepted checks)
SLOW_GRACE = 3.0          # after the limit, wait this many limits more before killing
CLI_TIMEOUT = 30.0        # seconds for one command-line run (start-up included)
MAX_DIAGNOSTIC_CHARS = 5000
MAX_REPORT_CHARS = 100_000
MEMORY_LIMIT_MB = 2048    # address space a worker may add to what it holds at start
BYTES_PER_SECOND = 10_000  # the limit grows by a second for each this many bytes of input
FMT_REPARSE_LIMIT = 2_000_000  # fmt output longer than this: no re-parse, no JSON
SHRINK_SECONDS = 8.0      # per distinct finding, never past the budget
MAIN_NAME = "fuzz.scene"  # the input's name in the scratch folders

_INTERNAL = re.compile(r"Traceback \(most recent call last\)|\bToken\(|\bTree\(|<lark\.|"
                       r"object at 0x|\bUnexpected(Token|Characters|EOF|Input)\b|"
                       r"File \"[^\"]+\", line \d+")
_HEAD = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?P<col>\d+): \S")


# ================================================================================ classify

@dataclasses.dataclass
class Outcome:
    kind: str                 # "accepted" | "error" | "finding"
    key: tuple = ()           # a finding's signature, for deduplication
    title: str = ""           # one line: what happened
    detail: str = ""          # traceback, message, stack sample
    seconds: float = 0.0      # time in process
    notes: tuple = ()         # warnings raised meanwhile: ((category, file, line, text), ...)

    def as_tuple(self):
        return (self.kind, self.key, self.title, self.detail, self.seconds, self.notes)


def parse_bytes(data: bytes, path: str):
    """The in-process target: lang.parse_text on UTF-8 input; bytes that are not UTF-8 go
    through lang.parse_file (the file at `path` holds them), which reports the bad byte."""
    import lang
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return lang.parse_file(path)
    return lang.parse_text(text, path)


def _lang_frame(tb_frames, dirs=("lang",)) -> tuple[str, str, int]:
    """(file relative to the repository, function, line) of the innermost frame in lang/
    (or the other `dirs`), else of the innermost frame at all."""
    frames = list(tb_frames)
    if not frames:
        return ("?", "?", 0)
    chosen = frames[-1]
    for fr in reversed(frames):
        if any(f"{os.sep}{d}{os.sep}" in fr.filename for d in dirs):
            chosen = fr
            break
    name = chosen.filename
    try:
        name = str(Path(name).resolve().relative_to(ROOT))
    except ValueError:
        name = Path(name).name
    return (name, chosen.name, chosen.lineno or 0)


def _exception_finding(stage: str, e: BaseException, seconds: float) -> Outcome:
    file, func, line = _lang_frame(traceback.extract_tb(e.__traceback__))
    name = type(e).__name__
    message = str(e)
    if len(message) > 300:
        message = message[:300] + "..."
    detail = "".join(traceback.format_exception(type(e), e, e.__traceback__))
    where = f"{file}:{line} in {func}"
    prefix = "" if stage == "parse" else f"{stage}: "
    return Outcome("finding", (stage, name, file, func),
                   f"{prefix}{name}: {message} (at {where})", detail[-20000:], seconds)


def _shape(message: str) -> str:
    """A message with its quoted parts and numbers blanked, for deduplication."""
    m = re.sub(r"'(?:[^'\\]|\\.)*'", "'_'", message)
    m = re.sub(r"\d+(\.\d+)?", "N", m)
    return m[:80]


def _lines_of(data: bytes) -> list[str]:
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    text = data.decode("utf-8", "replace")
    if text.startswith("\ufeff"):
        text = text[1:]
    return text.split("\n")


def scene_error_problem(e, data: bytes, path: str) -> tuple[str, str, str] | None:
    """(problem, what was seen, the diagnostic's message) when SceneError `e` is malformed,
    else None."""
    try:
        report = str(e)
        diagnostics = list(e.diagnostics)
    except Exception as x:  # noqa: BLE001 - anything here is a finding
        return ("str(SceneError) raises", f"{type(x).__name__}: {x}", "")
    if not diagnostics:
        return ("SceneError without diagnostics", report[:200], "")
    first = report.split("\n", 1)[0]
    if not _HEAD.match(first):
        return ("report does not start with file:line:col:", first[:200], first)
    lines = None
    has_content = bool(data.strip(b" \t\r\n\x0c"))
    for d in diagnostics:
        msg = getattr(d, "message", None)
        pos = getattr(d, "pos", None)
        if not isinstance(msg, str) or not msg.strip():
            return ("empty message", repr(msg), "")
        if "\n" in msg:
            return ("message over several lines", msg[:200], msg)
        text = str(d)
        if len(text) > MAX_DIAGNOSTIC_CHARS:
            return (f"diagnostic over {MAX_DIAGNOSTIC_CHARS:,} characters",
                    f"{len(text):,} characters: {msg[:150]}", msg)
        found = _INTERNAL.search(text)
        if found:
            return ("traceback or internal repr in message", found.group(0), msg)
        bad = [c for c in text if c != "\n" and c != "\t" and not c.isprintable()]
        if bad:
            return ("unprintable character in message", f"{bad[0]!r} in {msg[:150]}", msg)
        if pos is None or not isinstance(pos.line, int) or not isinstance(pos.col, int):
            return ("diagnostic without a position", msg[:200], msg)
        if not pos.file:
            return ("position without a file name", msg[:200], msg)
        if has_content and (pos.line < 1 or pos.col < 1):
            return (f"position {pos.line}:{pos.col} in a file with content", msg[:200], msg)
        if pos.file == path:
            if lines is None:
                lines = _lines_of(data)
            if pos.line > len(lines):
                return ("line past the end of the file",
                        f"{pos.line} of {len(lines)} lines: {msg[:150]}", msg)
            if pos.line >= 1 and pos.col > len(lines[pos.line - 1]) + 1:
                return ("column past the end of its line",
                        f"{pos.line}:{pos.col}, a line of {len(lines[pos.line - 1])}: "
                        f"{msg[:150]}", msg)
            shown = getattr(d, "source_line", None)
            if shown is not None and pos.line >= 1 and \
                    shown.rstrip("\r") != lines[pos.line - 1].rstrip("\r"):
                return ("excerpt is not the line named", f"{pos.line}:{pos.col}: {msg[:150]}",
                        msg)
    if len(report) > MAX_REPORT_CHARS:
        return (f"report over {MAX_REPORT_CHARS:,} characters", f"{len(report):,} characters",
                "")
    bad = [c for c in report if c != "\n" and c != "\t" and not c.isprintable()]
    if bad or _INTERNAL.search(report):
        return ("malformed report", report[-200:], "")
    return None


def classify(data: bytes, path: str, parse=parse_bytes, extras: bool = True,
             on_parsed=None) -> Outcome:
    """Run one input through `parse(data, path)` and say what happened; `seconds` is the
    parse's time. With `extras`, an accepted scene is also checked (_accepted_checks);
    on_parsed(seconds) is called before those start. Warnings (numpy's overflow, say) are
    returned as notes, not findings."""
    notes = {}

    def show(message, category, filename, lineno, file=None, line=None):
        # Called where the warning is raised: name the innermost lang/ frame, not numpy's.
        stack = [f for f in traceback.extract_stack()[:-1]
                 if not f.filename.endswith(f"{os.sep}warnings.py")]
        file, _, lineno = _lang_frame(stack, ("lang", "renderer"))
        notes.setdefault((category.__name__, file, lineno), str(message)[:200])

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        out = _classify(data, path, parse, extras, on_parsed)
    out.notes = tuple((c, f, n, m) for (c, f, n), m in notes.items())
    return out


def _classify(data: bytes, path: str, parse, extras: bool, on_parsed) -> Outcome:
    from lang import SceneError
    start = time.perf_counter()
    try:
        scene = parse(data, path)
    except SceneError as e:
        seconds = time.perf_counter() - start
        problem = scene_error_problem(e, data, path)
        if problem is None:
            return Outcome("error", (), str(e).split("\n", 1)[0][:200], "", seconds)
        what, message, culprit = problem
        return Outcome("finding", ("parse", "bad SceneError", what, _shape(culprit)),
                       f"malformed SceneError: {what}: {message}"[:300],
                       _safe_str(e)[:20000], seconds)
    except (KeyboardInterrupt, GeneratorExit):
        raise
    except BaseException as e:  # noqa: BLE001 - everything else is what we look for
        return _exception_finding("parse", e, time.perf_counter() - start)
    seconds = time.perf_counter() - start
    if extras and type(scene).__name__ == "Scene":
        if on_parsed is not None:
            on_parsed(seconds)
        found = _accepted_checks(scene, path, data)
        if found is not None:
            found.seconds = seconds
            return found
    return Outcome("accepted", (), "", "", seconds)


def _safe_str(e) -> str:
    try:
        return str(e)
    except Exception as x:  # noqa: BLE001
        return f"<str() raised {type(x).__name__}>"


# What the renderer's packer may refuse in a scene that check accepts (documented gaps).
RENDER_MAY_REFUSE = ("cannot read image map",)
PACK = {"enabled": True, "function": None}  # renderer.pack.pack, imported by the worker


def _packer():
    """renderer.pack.pack (numpy only, no kernel is compiled), or None without it."""
    if PACK["enabled"] and PACK["function"] is None:
        try:
            from renderer.pack import pack
            PACK["function"] = pack
        except Exception:  # noqa: BLE001 - no renderer (numba missing): no pack check
            PACK["enabled"] = False
    return PACK["function"] if PACK["enabled"] else None


def _variants(data: bytes):
    """(name, text) of inputs that must give the same scene as `data`."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return
    if not text.startswith("\ufeff"):
        yield "BOM", "\ufeff" + text
    if "\n" in text and "\r" not in text:
        yield "CRLF", text.replace("\n", "\r\n")


_NON_FINITE = re.compile(r"(?<!material )(?<!object )(?<![A-Za-z_0-9])-?(inf|nan|infinity)"
                         r"(?![A-Za-z_0-9])", re.I)


def _context(text: str, m) -> str:
    return repr(text[max(0, m.start() - 60):m.end() + 20])


def _accepted_checks(scene, path: str, data: bytes) -> Outcome | None:
    """An accepted scene: fmt round trip; the same scene with a byte order mark and with
    CRLF line ends; IR JSON; POV-Ray translation; the renderer's packer (what check
    accepts, render must not refuse)."""
    import lang
    from lang import SceneError
    stage = "fmt"
    try:
        from lang.fmt import format_scene
        text = format_scene(scene)
        big = len(text) > FMT_REPARSE_LIMIT  # uses expanded 100,000 times: minutes to re-parse
        if big:
            text = None
        again_path = str(Path(path).with_name("fuzz-fmt.scene"))
        try:
            again = scene if text is None else lang.parse_text(text, again_path)
        except SceneError as e:
            return Outcome("finding", ("fmt", "output does not parse", _shape(e.first.message)),
                           f"fmt output does not parse: {str(e).splitlines()[0][:200]}",
                           f"{e}\n\n--- fmt output ---\n{text[:20000]}")
        if again != scene:
            fields = [f.name for f in dataclasses.fields(scene)
                      if f.compare and getattr(scene, f.name) != getattr(again, f.name)]
            return Outcome("finding", ("fmt", "round trip changes the IR", tuple(fields)),
                           f"fmt round trip changes the IR (in {', '.join(fields) or '?'})",
                           f"--- fmt output ---\n{text[:20000]}")
        if not big and len(data) <= FMT_REPARSE_LIMIT // 10:
            for stage, variant in _variants(data):
                try:
                    other = lang.parse_text(variant, path)
                except SceneError as e:
                    return Outcome("finding", (stage, "refused", _shape(e.first.message)),
                                   f"accepted, but refused with {stage}: "
                                   f"{str(e).splitlines()[0][:200]}", _safe_str(e)[:20000])
                if other != scene:
                    return Outcome("finding", (stage, "IR differs"),
                                   f"accepted, but with {stage} the IR differs")
        stage = "json"
        from lang.irjson import to_json
        if not big:  # 100,000 objects are 100 MB of JSON
            json.loads(to_json(scene))
        stage = "pov"
        from lang.pov import to_pov
        if text is not None and _NON_FINITE.search(text):
            return Outcome("finding", ("fmt", "non-finite number in output"),
                           "fmt output holds a non-finite number: "
                           f"{_context(text, _NON_FINITE.search(text))}")
        try:
            pov_text, _ = to_pov(scene, approximate=True)
            if _NON_FINITE.search(pov_text):
                return Outcome("finding", ("pov", "non-finite number in output"),
                               "POV-Ray output holds a non-finite number: "
                               f"{_context(pov_text, _NON_FINITE.search(pov_text))}")
            to_pov(scene)
        except SceneError as e:
            problem = scene_error_problem(e, data, path)
            if problem is not None:
                return Outcome("finding", ("pov", "bad SceneError", problem[0],
                                           _shape(problem[2])),
                               f"pov: malformed SceneError: {problem[0]}: {problem[1]}"[:300],
                               _safe_str(e)[:20000])
        stage = "pack"
        pack = None if big else _packer()
        if pack is not None:
            try:
                pack(scene)
            except SceneError as e:
                message = e.first.message
                if not message.startswith(RENDER_MAY_REFUSE):
                    return Outcome("finding", ("pack", "check accepts, render refuses",
                                               _shape(message)),
                                   f"check accepts, but the renderer refuses: "
                                   f"{str(e).splitlines()[0][:200]}", _safe_str(e)[:20000])
    except (KeyboardInterrupt, GeneratorExit):
        raise
    except BaseException as e:  # noqa: BLE001
        return _exception_finding(stage, e, 0.0)
    return None


# ================================================================================ worker

def _worker_main(conn, workdir: str, memory_mb: int, dump_path: str, parse,
                 pack: bool) -> None:
    """Parse inputs sent over `conn` until None arrives; reply with Outcome tuples."""
    os.chdir(workdir)
    PACK["enabled"] = pack
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    dump = open(dump_path, "a")  # noqa: SIM115 - lives as long as the process
    faulthandler.enable(file=dump, all_threads=False)
    faulthandler.register(signal.SIGUSR1, file=dump, all_threads=False, chain=False)
    try:
        import resource
        held = _vm_size()
        if memory_mb > 0 and held:
            limit = held + memory_mb * 2**20
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    except (ImportError, ValueError, OSError):
        pass
    try:
        import lang  # noqa: F401
        import lang.fmt, lang.irjson, lang.pov  # noqa: E401,F401
    except BaseException:  # noqa: BLE001
        conn.send(("import-error", traceback.format_exc()))
        return
    _packer()
    conn.send(("ready", os.getpid()))
    path = os.path.join(workdir, MAIN_NAME)
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        data, extras = msg
        with open(path, "wb") as f:
            f.write(data)
        out = classify(data, path, parse=parse, extras=extras,
                       on_parsed=lambda seconds: conn.send(("parsed", seconds)))
        try:
            conn.send(out.as_tuple())
        except Exception as e:  # noqa: BLE001 - e.g. an exception text that will not pickle
            conn.send(Outcome("finding", ("worker", "reply", type(e).__name__),
                              f"cannot send the result: {e}").as_tuple())


def _vm_size() -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _stack_frame(dump: str) -> tuple[str, str, int, str]:
    """The innermost lang/ frame of a faulthandler dump (most recent call first)."""
    frames = re.findall(r'File "([^"]+)", line (\d+) in (\S+)', dump)
    if not frames:
        return ("?", "?", 0, dump.strip())
    chosen = frames[0]
    for fr in frames:
        if f"{os.sep}lang{os.sep}" in fr[0]:
            chosen = fr
            break
    name = fr_file = chosen[0]
    try:
        name = str(Path(fr_file).resolve().relative_to(ROOT))
    except ValueError:
        name = Path(fr_file).name
    return (name, chosen[2], int(chosen[1]), dump.strip())


class WorkerStartError(RuntimeError):
    pass


class Worker:
    """A process that parses inputs, restarted after a time-out or a crash."""

    def __init__(self, workdir: Path, timeout: float = PARSE_TIMEOUT,
                 memory_mb: int = MEMORY_LIMIT_MB, parse=parse_bytes, pack: bool = True):
        self.workdir = Path(workdir)
        self.pack = pack
        self.timeout = timeout
        self.memory_mb = memory_mb
        self.parse = parse
        self.restarts = 0
        self.proc = None
        methods = multiprocessing.get_all_start_methods()
        self.ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        self._start()

    def _start(self) -> None:
        fd, self.dump_path = tempfile.mkstemp(prefix="fuzz-stack-", suffix=".txt")
        os.close(fd)
        self.conn, child = self.ctx.Pipe()
        self.proc = self.ctx.Process(target=_worker_main, daemon=True,
                                     args=(child, str(self.workdir), self.memory_mb,
                                           self.dump_path, self.parse, self.pack))
        self.proc.start()
        child.close()
        if not self.conn.poll(120):
            self._kill()
            raise WorkerStartError("the parser worker did not start within 120 s")
        try:
            msg = self.conn.recv()
        except EOFError:
            raise WorkerStartError("the parser worker died while starting") from None
        if msg[0] != "ready":
            self._kill()
            raise WorkerStartError(f"the parser worker cannot import lang:\n{msg[1]}")

    def _dump_size(self) -> int:
        try:
            return os.path.getsize(self.dump_path)
        except OSError:
            return 0

    def _dump_from(self, offset: int) -> str:
        try:
            with open(self.dump_path, errors="replace") as f:
                f.seek(offset)
                return f.read(20000)
        except OSError:
            return ""

    def _kill(self) -> None:
        if self.proc is not None and self.proc.is_alive():
            self.proc.kill()
        if self.proc is not None:
            self.proc.join(5)
        try:
            os.unlink(self.dump_path)
        except OSError:
            pass

    def _restart(self) -> None:
        self._kill()
        self.restarts += 1
        self._start()

    def close(self) -> None:
        try:
            self.conn.send(None)
            self.proc.join(2)
        except (OSError, ValueError):
            pass
        self._kill()

    def limit_for(self, data: bytes, timeout: float | None = None) -> float:
        """The time one input may take: the limit, and a second more per BYTES_PER_SECOND
        bytes (a parse proportional to its input is not a hang)."""
        return (self.timeout if timeout is None else timeout) + len(data) / BYTES_PER_SECOND

    def run(self, data: bytes, extras: bool = True, timeout: float | None = None) -> Outcome:
        """Classify `data` in the worker. The parse, and then the checks of an accepted
        scene, each get limit_for(data) seconds; past that the stack is sampled and it gets
        SLOW_GRACE times as long again before the worker is killed."""
        limit = self.limit_for(data, timeout)
        offset = self._dump_size()
        start = time.perf_counter()
        phase, sampled, wait = "parse", None, limit
        try:
            self.conn.send((data, extras))
            while True:
                if self.conn.poll(wait):
                    msg = self.conn.recv()
                    if msg[0] == "parsed":
                        phase = "accepted checks"
                        if sampled is None:
                            wait = limit
                        continue
                    out = Outcome(*msg)
                    if sampled is None or out.kind == "finding":
                        return out
                    file, func, line, dump = _stack_frame(self._dump_from(offset))
                    took = time.perf_counter() - start
                    return Outcome("finding", ("slow", sampled, file, func),
                                   f"slow {sampled}: {took:.1f} s for {len(data):,} bytes, "
                                   f"over the {limit:.3g} s limit (sampled at {file}:{line} "
                                   f"in {func})", dump, out.seconds)
                if sampled is not None:
                    break
                sampled = phase  # over the limit: sample its stack, give it a while longer
                os.kill(self.proc.pid, signal.SIGUSR1)
                wait = limit * SLOW_GRACE
            time.sleep(0.05)
            file, func, line, dump = _stack_frame(self._dump_from(offset))
            self._restart()
            seconds = time.perf_counter() - start
            return Outcome("finding", ("timeout", sampled, file, func),
                           f"timeout in {sampled}: still running after {seconds:.1f} s on "
                           f"{len(data):,} bytes (at {file}:{line} in {func})", dump, seconds)
        except (EOFError, OSError):
            self.proc.join(2)
            code = self.proc.exitcode
            how = (f"killed by {signal.Signals(-code).name}" if code is not None and code < 0
                   else f"exit status {code}")
            file, func, line, dump = _stack_frame(self._dump_from(offset))
            self._restart()
            return Outcome("finding", ("worker died", phase, how, file, func),
                           f"the parser process died in {phase} ({how}) at {file}:{line} in "
                           f"{func}", dump, time.perf_counter() - start)


# ================================================================================ fixtures

def _make_fixtures(folder: Path) -> None:
    """The scratch folder inputs run in: copies of the examples (so their includes and
    textures resolve), and files for hostile includes."""
    folder.mkdir(parents=True, exist_ok=True)
    if EXAMPLES_DIR.is_dir():
        for p in EXAMPLES_DIR.iterdir():
            if p.is_file():
                shutil.copy2(p, folder / p.name)
            elif p.is_dir():
                shutil.copytree(p, folder / p.name, dirs_exist_ok=True)
    files = {
        "leaf.scene": b"sphere { center <0, 1, 0> radius 0.5 }\n",
        "defines.scene": b"let shared = 1\nmaterial shared_mat { pigment rgb 1 }\n",
        "cycle-a.scene": b'include "cycle-b.scene"\n',
        "cycle-b.scene": b'include "cycle-a.scene"\n',
        "self.scene": b'include "self.scene"\n',
        "bad-utf8.scene": b"sphere { center 0 radius 1 }\nlet caf\xe9 = 1\n",
        "bom.scene": b"\xef\xbb\xbflight point { location <0, 5, -5> }\n",
        "syntax-error.scene": b"sphere { center 0 radius }\n}\n",
        "empty.scene": b"",
        "nul.scene": b"sphere { center 0\x00 radius 1 }\n",
    }
    for i in range(24):  # f0 includes f1 twice, ...: 2^24 includes unless capped
        files[f"fan{i}.scene"] = (f'include "fan{i + 1}.scene"\n' * 2).encode()
    files["fan24.scene"] = b"sphere { center 0 radius 1 }\n"
    for name, data in files.items():
        (folder / name).write_bytes(data)
    (folder / "folder.scene").mkdir(exist_ok=True)
    for name, make in (("loop.scene", lambda p: os.symlink("loop.scene", p)),
                       ("dangling.scene", lambda p: os.symlink("nowhere/missing.scene", p)),
                       ("pipe.scene", lambda p: os.mkfifo(p))):
        try:
            make(folder / name)
        except (OSError, AttributeError, NotImplementedError):
            pass


# ================================================================================ generators

def _grammar_vocabulary() -> list[str]:
    """Every keyword the grammar names, quoted or in an alternation (the primitives' rules
    made from their table, as the parser has them)."""
    try:
        from lang._parser import grammar
        text = grammar()
    except (ImportError, OSError):
        return ["sphere", "union", "radius", "center"]
    words = set(re.findall(r'"([A-Za-z_][A-Za-z0-9_]*)"', text))
    for alt in re.findall(r"/\(([a-z_|]+)\)\\b/", text):
        words.update(alt.split("|"))
    return sorted(words)


VOCABULARY = _grammar_vocabulary()
PUNCTUATION = ["{", "}", "(", ")", "<", ">", "[", "]", ",", "=", "+", "-", "*", "/", '"',
               "/*", "*/", "//", "\n"]

OBJECT_PARAMS = {
    "sphere": [("center", "V"), ("radius", "N")],
    "plane": [("normal", "V"), ("offset", "N")],
    "box": [("corner1", "V"), ("corner2", "V")],
    "cylinder": [("base", "V"), ("cap", "V"), ("radius", "N"), ("open", "F")],
    "cone": [("base", "V"), ("base_radius", "N"), ("cap", "V"), ("cap_radius", "N"),
             ("open", "F")],
    "disc": [("center", "V"), ("normal", "V"), ("radius", "N"), ("hole_radius", "N")],
    "torus": [("major", "N"), ("minor", "N")],
    "triangle": [("corners", "V3")],
    "smooth_triangle": [("corners", "V3"), ("normals", "V3")],
    "mesh": [("vertices", "VL"), ("faces", "FL"), ("normals", "VL"), ("file", "S")],
    "prism": [("height1", "N"), ("height2", "N"), ("points", "PL"), ("conic_sweep", "F"),
              ("open", "F")],
}
REQUIRED = {"sphere": 2, "plane": 1, "box": 2, "cylinder": 3, "cone": 4, "disc": 3,
            "torus": 2, "triangle": 1, "smooth_triangle": 2, "mesh": 2, "prism": 3}
CSG_OPS = ["group", "union", "intersection", "difference", "merge"]
SETTINGS_ITEMS = [("image", "I2"), ("width", "I"), ("height", "I"), ("antialias", "AA"),
                  ("max_trace_level", "I"), ("adc_bailout", "N"), ("background", "C"),
                  ("ambient_light", "C")]
CAMERA_ITEMS = [("perspective", ""), ("orthographic", ""), ("location", "V"),
                ("look_at", "V"), ("angle", "N"), ("up", "V"), ("right", "V"), ("sky", "V"),
                ("direction", "V")]
LIGHT_KINDS = ["point", "spot", "parallel", "area"]
LIGHT_ITEMS = [("location", "V"), ("color", "C"), ("point_at", "V"), ("radius", "N"),
               ("falloff", "N"), ("tightness", "N"), ("axis1", "V"), ("axis2", "V"),
               ("samples", "I2"), ("jitter", "F"), ("seed", "I"), ("shadowless", "F"),
               ("fade_distance", "N"), ("fade_power", "N")]
LIGHT_NEEDS = {"point": ["location"], "spot": ["location", "point_at"],
               "parallel": ["location", "point_at"],
               "area": ["location", "axis1", "axis2", "samples"]}
FINISH_ITEMS = [("ambient", "N"), ("emission", "N"), ("diffuse", "N"), ("brilliance", "N"),
                ("phong", "N"), ("phong_size", "N"), ("specular", "N"), ("roughness", "N"),
                ("metallic", "NO"), ("reflection", "R"), ("conserve_energy", "F")]
INTERIOR_ITEMS = [("ior", "N"), ("fade_distance", "N"), ("fade_power", "N"),
                  ("fade_color", "C")]
TRANSFORMS = ["translate", "rotate", "scale", "matrix"]
FUNCTIONS = ["sqrt", "sin", "cos", "tan", "radians", "abs", "pow", "min", "max"]
NOT_FUNCTIONS = ["exp", "log", "floor", "eval", "__import__", "print", "sqr"]
BOOLS = ["on", "off", "true", "false"]
TYPOS = ["raduis", "centre", "spher", "lookat", "colour", "translte", "materail", "uniom",
         "Sphere", "SPHERE", "sphere_", "ior2", "rgbx", "rgbff"]
UNICODE_NAMES = ["sphère", "naïve", "名前", "ｓｐｈｅｒｅ", "x\u200b", "ｘ", "Ω", "a\u0301",
                 "\u202eevil", "🙂", "\u00a0radius", "radius\u2028", "ſphere"]

HOSTILE_NUMBERS = [
    "0", "-0", "0.0", "00000", "1e999", "-1e999", "1e-999", "1e308", "1.7976931348623157e308",
    "1.8e308", "4.9e-324", "2.2250738585072014e-308", "1e-310", "1e100", "1e-100", "1e101",
    "1e-101", "1e103", "1e-110", "9" * 400, "1" + "0" * 400, "0." + "0" * 400 + "1",
    ".5", "5.", "1e", "1e+", "1.2.3", "1..2", "NaN", "nan", "inf", "-inf", "Infinity", "0x1F",
    "1_000", "\u0661\u0662\u0663", "\U0001d7d9\U0001d7da", "\u00b2", "\u0663e\u0663",
    "1e1000000000", "-1e-1000000000", "9e99999999999999999999", "4294967296",
    "9007199254740993", "-2147483649", "65536", "32768", "32769", "257", "256", "1e5",
    "-1", "-1e-9", "1e-9", "0.9999999999999999", "1.0000000000000002", "360", "180", "-180",
    "1e16", "123456789.123456789",
]
HOSTILE_STRINGS = [
    "", ".", "..", "/", "/dev/null", "/dev/zero", "/dev/stdin", "/proc/self/status",
    "missing.scene", "leaf.scene", "defines.scene", "cycle-a.scene", "self.scene",
    "bad-utf8.scene", "bom.scene", "syntax-error.scene", "empty.scene", "nul.scene",
    "fan0.scene", "fan20.scene", "folder.scene", "loop.scene", "dangling.scene",
    "pipe.scene", MAIN_NAME, "textures", "textures/checker16.png", "studio-lights.scene",
    "classic.scene", "x" * 300, "a/" * 200 + "b", "../" * 60 + "etc/hostname",
    "nul\x00inside.scene", "spaces in name.scene", "ünïcödé.scene", "~/x.scene",
    "C:\\x.scene", "\\\\server\\share", "${HOME}/x", "%s%s%n", "model.obj",
]
HOSTILE_SNIPPETS = [
    "\ufeff", "\x00", "\r", "\r\n", "\x0c", "\t", "\u2028", "\u2029", "\u0085", "\x1b[31m",
    "/*", "*/", "//", '"', "{" * 120, "}" * 5, "(" * 120, "<" * 120, "[", "]",
    '"' + "x" * 50, "/* /* */ */", 'include "' + MAIN_NAME + '"', 'include "fan0.scene"',
    "\\", "#include", "#declare", "@", "$", "`", "\u200b", "\ufffd", "\U0010ffff",
]
INVALID_UTF8 = [b"\xff", b"\xfe", b"\xc3", b"\xc3(", b"\xe2\x82", b"\xed\xa0\x80",
                b"\xc0\xaf", b"\xf8\x88\x80\x80\x80", b"\x80", b"\xf4\x90\x80\x80",
                b"\xef\xbb", b"\xe0\x80\x80"]
BOM = b"\xef\xbb\xbf"


class SceneGen:
    """Random scenes in the language, some valid and many subtly not."""

    def __init__(self, rng: Random):
        self.rng = rng
        self.hostility = rng.choice([0.0, 0.0, 0.005, 0.02, 0.05, 0.2])
        self.wrong_type = rng.choice([0.0, 0.0, 0.01, 0.05])
        self.max_depth = rng.choice([2, 3, 4, 6])
        self.values: list[str] = []
        self.materials: list[str] = []
        self.objects: list[str] = []
        self.count = 0

    # ---- names and values
    def fresh(self, prefix: str) -> str:
        rng = self.rng
        self.count += 1
        r = rng.random()
        if r < self.hostility * 0.3:
            return rng.choice(UNICODE_NAMES + TYPOS + VOCABULARY + ["x", "pi", "_", "__"])
        if r < self.hostility * 0.4:
            return prefix + "_" * rng.randint(1, 3) + "a" * rng.choice([1, 100, 5000])
        return f"{prefix}{self.count}"

    def ref(self, pool: list[str]) -> str:
        rng = self.rng
        if pool and rng.random() > self.hostility:
            return rng.choice(pool)
        return rng.choice(["undefined_name", "x", "y", "z", "pi", "R"] + TYPOS
                          + self.values + self.materials + self.objects)

    def number(self) -> str:
        rng = self.rng
        if rng.random() < self.hostility:
            return rng.choice(HOSTILE_NUMBERS)
        r = rng.random()
        if r < 0.35:
            return str(rng.randint(0, 10))
        if r < 0.7:
            return f"{rng.uniform(-5, 5):.3g}"
        if r < 0.9:
            return f"{rng.random():.2f}"
        return rng.choice(["0.5", ".25", "1e-3", "2.5e2", "90", "45", "1.5"])

    def integer(self) -> str:
        rng = self.rng
        if rng.random() < self.hostility:
            return rng.choice(HOSTILE_NUMBERS + ["0", "-1", "1.5", "32768", "32769", "1e9"])
        return str(rng.choice([1, 2, 3, 4, 5, 8, 16, 17, 64, 65, 100, 160, 320, 240]))

    def vector(self, depth: int, n: int = 3) -> str:
        rng = self.rng
        if rng.random() < self.hostility * 0.3:
            n = rng.choice([2, 4, 5, 6, 12, 13, 1])
        if n < 2:
            return "<" + self.expr("N", depth + 1) + ">"
        return "<" + ", ".join(self.expr("N", depth + 1) for _ in range(n)) + ">"

    def colour(self, depth: int) -> str:
        rng = self.rng
        kw = rng.choice(["rgb", "rgb", "rgbf", "rgbt", "rgbft"])
        n = {"rgb": 3, "rgbf": 4, "rgbt": 4, "rgbft": 5}[kw]
        if rng.random() < 0.2:
            return f"{kw} {self.number()}"
        return f"{kw} {self.vector(depth, n)}"

    def expr(self, kind: str, depth: int = 0) -> str:
        rng = self.rng
        if rng.random() < self.wrong_type:
            kind = rng.choice(["N", "V", "C", "B", "S"])
        if depth >= self.max_depth:
            return self.number() if kind != "V" else rng.choice(["x", "y", "z", self.number()])
        r = rng.random()
        if kind == "B":
            return rng.choice(BOOLS)
        if kind == "S":
            return '"' + rng.choice(HOSTILE_STRINGS).replace('"', "") + '"'
        if r < 0.12:
            op = rng.choice(["+", "-", "*", "/"])
            left = self.expr(kind, depth + 1)
            return f"{left} {op} {self.expr(rng.choice([kind, 'N']), depth + 1)}"
        if r < 0.17:
            return f"-{self.expr(kind, depth + 1)}"
        if r < 0.22:
            return f"({self.expr(kind, depth + 1)})"
        if r < 0.27:
            return self.ref(self.values)
        if r < 0.32:
            name = rng.choice(FUNCTIONS) if rng.random() > self.hostility else \
                rng.choice(NOT_FUNCTIONS + VOCABULARY)
            args = rng.choice([1, 1, 2, 3]) if name in ("min", "max", "pow") else 1
            if rng.random() < self.hostility:
                args = rng.choice([0, 1, 2, 5])
            if args == 0:
                return f"{name}()"
            return f"{name}(" + ", ".join(self.expr("N", depth + 1) for _ in range(args)) + ")"
        if kind == "V":
            if r < 0.8:
                return self.vector(depth)
            return rng.choice(["x", "y", "z", "-x", "2 * y", self.number()])
        if kind == "C":
            if r < 0.85:
                return self.colour(depth)
            return rng.choice([self.vector(depth), self.number()])
        return self.number()

    def typed(self, code: str, depth: int) -> str:
        rng = self.rng
        if code == "N":
            return self.expr("N", depth)
        if code == "NO":
            return self.expr("N", depth) if rng.random() < 0.5 else ""
        if code == "I":
            return self.integer()
        if code == "I2":
            return f"{self.integer()} {self.integer()}"
        if code == "V":
            return self.expr("V", depth)
        if code == "C":
            return self.expr("C", depth)
        if code == "F":
            return rng.choice(["", ""] + BOOLS)
        if code == "S":
            return self.expr("S", depth)
        if code == "V3":
            return ", ".join(self.expr("V", depth) for _ in range(3))
        if code == "VL":
            n = rng.choice([0, 1, 3, 4, 8, 30])
            return "{ " + ", ".join(self.vector(depth) for _ in range(n)) + " }"
        if code == "PL":  # prism points: mostly closed outlines of <x, z>
            n = rng.choice([0, 2, 3, 4, 7, 12])
            pts = [f"<{self.number()}, {self.number()}>" for _ in range(n)]
            if pts and rng.random() > self.hostility:
                pts.append(pts[0])
            if rng.random() < self.hostility:
                pts.append(self.vector(depth))
            return "{ " + ", ".join(pts) + " }"
        if code == "FL":
            n = rng.choice([0, 1, 2, 5, 20])
            hi = rng.choice([3, 4, 8, 30])
            faces = []
            for _ in range(n):
                if rng.random() < self.hostility:
                    faces.append(self.vector(depth))
                else:
                    faces.append("<" + ", ".join(str(rng.randrange(hi)) for _ in range(3)) + ">")
            return "{ " + ", ".join(faces) + " }"
        if code == "AA":
            if rng.random() < 0.5:
                return rng.choice(["1", "3", "off", "on", "0", "17", self.integer()])
            items = []
            for k, v in (("method", rng.choice(["none", "grid", "pov", "adaptive", "jitter"])),
                         ("samples", self.integer()), ("threshold", self.number()),
                         ("depth", self.integer())):
                if rng.random() < 0.6:
                    items.append(f"{k} {v}")
            return "{ " + " ".join(items) + " }"
        if code == "R":
            if rng.random() < 0.5:
                return self.expr("N", depth)
            parts = [self.number()]
            if rng.random() < 0.6:
                parts.append(", " + self.number())
            if rng.random() < 0.5:
                parts.append(" fresnel " + rng.choice(["", "on", "off"]))
            if rng.random() < 0.4:
                parts.append(f" falloff {self.number()}")
            return "{ " + "".join(parts) + " }"
        return ""

    def items(self, table, depth: int, required: int = 0, low: int = 0, high: int = 4) -> str:
        rng = self.rng
        chosen = [it for it in table[:required] if rng.random() < 0.9]
        chosen += [rng.choice(table) for _ in range(rng.randint(low, high))]
        if rng.random() < self.hostility * 0.5:
            chosen.append((rng.choice(TYPOS + VOCABULARY), "N"))
        rng.shuffle(chosen)
        return " ".join(f"{k} {self.typed(c, depth)}".rstrip() for k, c in chosen)

    # ---- materials
    def pigment_body(self, depth: int) -> str:
        rng = self.rng
        r = rng.random()
        if r < 0.6 or depth >= self.max_depth:
            return self.expr("C", depth)
        if r < 0.75:
            inner = ""
            if rng.random() < 0.8:
                a = self.expr("C", depth + 1) if rng.random() < 0.7 else \
                    "pigment " + self.pigment_body(depth + 1)
                b = self.expr("C", depth + 1)
                inner = f"{a}, {b}"
            return f"checker {{ {inner} {self.transforms(depth)} }}"
        if r < 0.9:
            entries = " ".join(f"[{self.number()} {self.expr('C', depth + 1)}]"
                               for _ in range(rng.choice([0, 1, 2, 3])))
            return (f"gradient {{ direction {self.expr('V', depth + 1)} "
                    f"color_map {{ {entries} }} {self.transforms(depth)} }}")
        path = "textures/checker16.png" if rng.random() > self.hostility else \
            rng.choice(HOSTILE_STRINGS).replace('"', "")
        return (f'image_map {{ file "{path}" interpolate {rng.choice(["nearest", "bilinear"])}'
                f" {rng.choice(['', 'once', 'once off'])} {self.transforms(depth)} }}")

    def material_items(self, depth: int) -> str:
        rng = self.rng
        parts = []
        for _ in range(rng.randint(0, 3)):
            r = rng.random()
            if r < 0.4:
                parts.append("pigment " + self.pigment_body(depth + 1))
            elif r < 0.8:
                parts.append("finish { " + self.items(FINISH_ITEMS, depth + 1) + " }")
            else:
                parts.append("interior { " + self.items(INTERIOR_ITEMS, depth + 1, 0, 0, 3)
                             + " }")
        return " ".join(parts)

    def material_def(self) -> str:
        name = self.fresh("mat")
        base = ""
        if self.materials and self.rng.random() < 0.3:
            base = " = " + self.ref(self.materials)
        text = f"material {name}{base} {{ {self.material_items(0)} }}"
        self.materials.append(name)
        return text

    # ---- objects
    def transforms(self, depth: int) -> str:
        rng = self.rng
        out = []
        for _ in range(rng.choice([0, 0, 1, 2, 3])):
            op = rng.choice(TRANSFORMS)
            if op == "matrix":
                out.append(f"matrix {self.vector(depth + 1, 12)}")
            elif op == "scale" and rng.random() < 0.5:
                out.append(f"scale {self.expr('N', depth + 1)}")
            else:
                out.append(f"{op} {self.expr('V', depth + 1)}")
        return " ".join(out)

    def object_items(self, depth: int) -> str:
        rng = self.rng
        parts = [self.transforms(depth)]
        r = rng.random()
        if r < 0.25 and self.materials:
            parts.append("material " + self.ref(self.materials))
        elif r < 0.35 and self.materials:
            parts.append(f"material {self.ref(self.materials)} {{ {self.material_items(depth)} }}")
        elif r < 0.5:
            parts.append(f"material {{ {self.material_items(depth)} }}")
        elif r < 0.65:
            parts.append(self.material_items(depth))
        for flag in ("inverse", "no_shadow"):
            if rng.random() < 0.08:
                parts.append(flag + " " + rng.choice(["", "on", "off"]))
        return " ".join(p for p in parts if p)

    def obj(self, depth: int = 0) -> str:
        rng = self.rng
        r = rng.random()
        if (r < 0.18 and depth < self.max_depth) or (depth == 0 and r < 0.25):
            op = rng.choice(CSG_OPS)
            children = " ".join(self.obj(depth + 1) for _ in range(rng.choice([0, 1, 2, 2, 3])))
            return f"{op} {{ {children} {self.object_items(depth)} }}"
        if r < 0.25 and self.objects:
            items = self.object_items(depth) if rng.random() < 0.7 else ""
            return f"use {self.ref(self.objects)}" + (f" {{ {items} }}" if items else "")
        kind = rng.choice(list(OBJECT_PARAMS))
        if rng.random() < self.hostility * 0.2:
            kind = rng.choice(TYPOS + VOCABULARY)
        table = OBJECT_PARAMS.get(kind, OBJECT_PARAMS["sphere"])
        if kind == "mesh" and rng.random() < 0.8:
            table = table[:3]
        params = self.items(table, depth, REQUIRED.get(kind, 0), 0, 1)
        return f"{kind} {{ {params} {self.object_items(depth)} }}"

    def object_def(self) -> str:
        name = self.fresh("obj")
        text = f"object {name} = {self.obj(1)}"
        self.objects.append(name)
        return text

    # ---- statements
    def light(self) -> str:
        rng = self.rng
        kind = rng.choice(LIGHT_KINDS) if rng.random() > self.hostility * 0.3 else \
            rng.choice(["sun", "ambient", "Point", "spotlight"])
        needs = [it for it in LIGHT_ITEMS if it[0] in LIGHT_NEEDS.get(kind, ["location"])]
        return f"light {kind} {{ {self.items(needs, 0, len(needs), 0, 3)} }}"

    def statement(self) -> str:
        rng = self.rng
        r = rng.random()
        if r < 0.14:
            name = self.fresh("v")
            text = f"let {name} = {self.expr(rng.choice(['N', 'V', 'C']))}"
            self.values.append(name)
            return text
        if r < 0.24:
            return self.material_def()
        if r < 0.33:
            return self.object_def()
        if r < 0.68:
            return self.obj()
        if r < 0.75:
            return "settings { " + self.items(SETTINGS_ITEMS, 0, 0, 0, 4) + " }"
        if r < 0.82:
            return "camera { " + self.items(CAMERA_ITEMS[2:4], 0, 2, 0, 3) + " }"
        if r < 0.93:
            return self.light()
        return 'include "' + rng.choice(HOSTILE_STRINGS).replace('"', "") + '"'

    def scene(self) -> str:
        rng = self.rng
        n = rng.choice([0, 1, 2, 3, 4, 6, 10, 20])
        stmts = [self.statement() for _ in range(n)]
        if rng.random() < 0.2:
            stmts.insert(rng.randint(0, len(stmts)), special(rng))
        sep = rng.choice(["\n", "\n", " ", "\n\n", "\n// comment\n", " /* c */ "])
        return sep.join(stmts) + rng.choice(["\n", "", "\n\n"])


def special(rng: Random) -> str:
    """One of the scene shapes that stress limits: nesting, expansion, size, includes."""
    k = rng.choice([10, 50, 98, 99, 100, 101, 102, 150, 1000, 5000])
    sphere = "sphere { center 0 radius 1 }"
    kind = rng.randrange(18)
    if kind == 0:
        return "union { " * k + sphere + " }" * k
    if kind == 1:
        return "let deep = " + "(" * k + "1" + ")" * k
    if kind == 2:
        return "let deep = " + "<" * k + "1, 2" + ">, 3" * k
    if kind == 3:
        body = "rgb 1"
        for _ in range(min(k, 300)):
            body = f"checker {{ pigment {body}, rgb 0 }}"
        return f"sphere {{ center 0 radius 1 pigment {body} }}"
    if kind == 4:  # exponential use
        n = rng.choice([5, 10, 20, 25, 40, 64])
        lines = ["object o0 = " + sphere]
        width = rng.choice([2, 2, 3, 10])
        for i in range(1, n + 1):
            lines.append(f"object o{i} = union {{ " + f"use o{i - 1} " * width + "}")
        lines.append(f"use o{n}")
        return "\n".join(lines)
    if kind == 5:  # a use chain
        n = rng.choice([50, 98, 99, 100, 101, 500])
        lines = ["object c0 = " + sphere]
        lines += [f"object c{i} = union {{ use c{i - 1} translate x }}" for i in range(1, n + 1)]
        return "\n".join(lines + [f"use c{n}"])
    if kind == 6:  # many lets, or a value that doubles until it overflows
        n = rng.choice([100, 1000, 3000])
        op = rng.choice(["+ 1", "* 1.0001", "+ w{p}", "* w{p}"])
        lines = ["let w0 = 1.5"]
        lines += [f"let w{i} = w{i - 1} " + op.format(p=i - 1) for i in range(1, n + 1)]
        return "\n".join(lines)
    if kind == 7:  # huge, tiny and singular transforms
        v = rng.choice(["1e300", "1e103", "1e-103", "1e50", "1e-60", "0", "1e99", "1e101"])
        choice = rng.randrange(5)
        if choice == 0:
            comps = [rng.choice([v, "0", "1"]) for _ in range(12)]
            return f"sphere {{ center 0 radius 1 matrix <{', '.join(comps)}> }}"
        if choice == 1:
            return "box { corner1 0 corner2 1 " + f"scale {v} " * rng.randint(1, 12) + "}"
        if choice == 2:
            return f"sphere {{ center 0 radius 1 rotate <{v}, {v}, {v}> translate {v} }}"
        if choice == 3:
            return (f"object big = sphere {{ center 0 radius 1 scale {v} }}\n"
                    + "\n".join(f"use big {{ scale {v} }}" for _ in range(rng.randint(1, 4))))
        return (f"cylinder {{ base 0 cap <0, {v}, 0> radius {rng.choice(['1e-90', '1', v])} }}")
    if kind == 8:  # a mesh with bad or many faces
        nv = rng.choice([3, 100, 2000])
        nf = rng.choice([1, 100, 3000])
        verts = ", ".join(f"<{i % 7}, {i // 7 % 5}, {i % 3}>" for i in range(nv))
        faces = ", ".join(f"<{rng.choice([i % nv, -1, nv, 2**31, 2**53 + 1, 1e300, 0.5])}, "
                          f"{(i + 1) % nv}, {(i + 2) % nv}>" for i in range(nf))
        return f"mesh {{ vertices {{ {verts} }} faces {{ {faces} }} }}"
    if kind == 9:  # one long line
        size = rng.choice([1000, 10_000, 100_000, 300_000])
        what = rng.randrange(6)
        if what == 0:
            return "let " + "a" * size + " = 1"
        if what == 1:
            return "let n = " + "7" * size
        if what == 2:
            return "// " + "x" * size
        if what == 3:
            return 'include "' + "y" * size + '"'
        if what == 4:
            return "/* " + "z" * size
        return "sphere { center 0 radius 1 }" + " " * size + "raduis"
    if kind == 10:
        return " ".join(sphere for _ in range(rng.choice([10, 100, 300])))
    if kind == 11:  # many errors
        n = rng.choice([20, 49, 50, 51, 999, 1000, 1001, 1500])
        return "\n".join("sphere { radius -1 }" for _ in range(n))
    if kind == 12:  # repeated includes
        n = rng.choice([2, 10, 999, 1000, 1001, 1500])
        name = rng.choice(["leaf.scene", "defines.scene", "empty.scene", "fan10.scene"])
        return "\n".join(f'include "{name}"' for _ in range(n))
    if kind == 13:
        return 'include "' + rng.choice(HOSTILE_STRINGS).replace('"', "") + '"'
    if kind == 14:  # unterminated
        return rng.choice(["sphere {", "/* open", '"open', "union { union {", "let a = (",
                           "let a = <1, 2", "camera { location", "material m {",
                           "mesh { vertices { <0,0,0>,"])
    if kind == 15:
        return rng.choice(["/* /* */ */", "/**/", "/*/", "//*", "*/", "/* a */ */",
                           "// \\\nsphere { center 0 radius 1 }"])
    if kind == 16:  # look-alike keywords
        word = rng.choice(["sphere", "radius", "union", "center", "include"])
        i = rng.randrange(len(word))
        trick = rng.choice(["\u200b", "\u00ad", "\u0301", "\u200d", "\ufeff"])
        return f"{word[:i]}{trick}{word[i:]} {{ center 0 radius 1 }}"
    return "\n".join(rng.choice(HOSTILE_SNIPPETS) + " " + sphere for _ in range(3))


def _hostile_bytes(rng: Random, data: bytes) -> bytes:
    """Byte-level damage that a text generator cannot express."""
    r = rng.random()
    if r < 0.05:
        data = BOM + data
    elif r < 0.07 and data:
        i = rng.randrange(len(data))
        data = data[:i] + BOM + data[i:]
    if rng.random() < 0.04 and data:
        i = rng.randrange(len(data) + 1)
        data = data[:i] + b"\x00" * rng.choice([1, 1, 3]) + data[i:]
    if rng.random() < 0.06:
        i = rng.randrange(len(data) + 1)
        data = data[:i] + rng.choice(INVALID_UTF8) + data[i:]
    r = rng.random()
    if r < 0.05:
        data = data.replace(b"\n", b"\r\n")
    elif r < 0.07:
        data = data.replace(b"\n", b"\r")
    if rng.random() < 0.04 and data:
        data = data[:rng.randrange(len(data))]
    return data


def gen_grammar(rng: Random) -> bytes:
    text = SceneGen(rng).scene()
    data = text.encode("utf-8", "surrogatepass")
    return _hostile_bytes(rng, data)


def _examples() -> list[bytes]:
    out = []
    if EXAMPLES_DIR.is_dir():
        for p in sorted(EXAMPLES_DIR.glob("*.scene")):
            try:
                out.append(p.read_bytes())
            except OSError:
                pass
    return out or [b"sphere { center <0, 1, 0> radius 1 material { pigment rgb 1 } }\n"]


EXAMPLES = _examples()
_NUMBER = re.compile(rb"(?<![A-Za-z_0-9.])(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_WORD = re.compile(rb"[A-Za-z_][A-Za-z0-9_]*")


def _span(rng: Random, n: int, most: int = 64) -> tuple[int, int]:
    i = rng.randrange(n + 1)
    return i, min(n, i + rng.randint(1, most))


def gen_mutation(rng: Random) -> bytes:
    data = bytearray(rng.choice(EXAMPLES))
    for _ in range(rng.choice([1, 1, 2, 3, 5, 8])):
        op = rng.randrange(11)
        n = len(data)
        if n == 0:
            data += rng.choice(EXAMPLES)[:100]
            continue
        if op == 0:  # bit flips
            for _ in range(rng.randint(1, 8)):
                i = rng.randrange(n)
                data[i] ^= 1 << rng.randrange(8)
        elif op == 1:  # interesting bytes
            i = rng.randrange(n)
            data[i] = rng.choice(b"\x00\xff\x7f\x80\xc0\xef{}<>()\",/*\n\r=-+.e9")
        elif op == 2:  # delete a range
            i, j = _span(rng, n, rng.choice([1, 8, 64, 512]))
            del data[i:j]
        elif op == 3:  # duplicate a range, maybe many times
            i, j = _span(rng, n, rng.choice([8, 64, 512]))
            k = rng.randrange(n + 1)
            data[k:k] = bytes(data[i:j]) * rng.choice([1, 1, 2, 10, 100])
        elif op == 4:  # splice in a piece of another example
            other = rng.choice(EXAMPLES)
            a, b = _span(rng, len(other), 400)
            i, j = _span(rng, n, 200)
            data[i:j] = other[a:b]
        elif op == 5:  # a number replaced by a hostile one
            numbers = list(_NUMBER.finditer(data))
            if numbers:
                m = rng.choice(numbers)
                data[m.start():m.end()] = rng.choice(HOSTILE_NUMBERS).encode()
        elif op == 6:  # a word replaced by a keyword, a typo or a look-alike
            words = list(_WORD.finditer(data))
            if words:
                m = rng.choice(words)
                data[m.start():m.end()] = rng.choice(VOCABULARY + TYPOS + UNICODE_NAMES).encode()
        elif op == 7:  # a hostile snippet
            i = rng.randrange(n + 1)
            data[i:i] = rng.choice(HOSTILE_SNIPPETS + PUNCTUATION).encode("utf-8", "surrogatepass")
        elif op == 8:  # invalid UTF-8 or a BOM
            i = rng.randrange(n + 1)
            data[i:i] = rng.choice(INVALID_UTF8 + [BOM])
        elif op == 9:  # swap two lines
            lines = bytes(data).split(b"\n")
            if len(lines) > 1:
                a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
                lines[a], lines[b] = lines[b], lines[a]
                data = bytearray(b"\n".join(lines))
        else:  # truncate
            del data[rng.randrange(n):]
    return bytes(data)


def gen_bytes(rng: Random) -> bytes:
    n = rng.choice([0, 1, 2, 4, 8, 16, 64, 256, 1024, 4096])
    n = rng.randint(0, n)
    mode = rng.randrange(4)
    if mode == 0:
        return rng.randbytes(n)
    if mode == 1:
        return bytes(rng.randrange(32, 127) for _ in range(n))
    if mode == 2:
        alphabet = b"{}<>()[],=+-*/\"\n \t0123456789.eE_abcxyz"
        return bytes(rng.choice(alphabet) for _ in range(n))
    out = []
    for _ in range(n // 2):
        c = rng.choice([rng.randrange(0x80), rng.randrange(0x800), rng.randrange(0x110000)])
        out.append(chr(c))
    return "".join(out).encode("utf-8", "surrogatepass")


GENERATE = {"grammar": gen_grammar, "mutation": gen_mutation, "bytes": gen_bytes}


def make_input(seed: int, index: int) -> tuple[str, bytes]:
    """(generator, bytes) of input `index` for `seed`: the same on every run."""
    rng = Random(f"{seed}:{index}")
    name = rng.choices(GENERATORS, WEIGHTS)[0]
    return name, GENERATE[name](rng)


# ================================================================================ shrink

def shrink(data: bytes, still_fails, deadline: float) -> bytes:
    """A smaller input for which still_fails(input) holds: chunks of lines removed, halving
    the chunk when none goes, then chunks of bytes likewise, until time runs out."""
    best = data
    for unit in ("line", "byte"):
        def split(b: bytes) -> list[bytes]:
            return b.splitlines(keepends=True) if unit == "line" else [b]

        def size(b: bytes) -> int:
            return len(split(b)) if unit == "line" else len(b)

        def cut(b: bytes, i: int, n: int) -> bytes:
            if unit == "byte":
                return b[:i] + b[i + n:]
            parts = split(b)
            return b"".join(parts[:i] + parts[i + n:])

        chunk = size(best) // 2
        while chunk >= 1 and time.monotonic() < deadline:
            removed = False
            i = 0
            while i < size(best) and time.monotonic() < deadline:
                candidate = cut(best, i, chunk)
                if candidate != best and still_fails(candidate):
                    best, removed = candidate, True
                else:
                    i += chunk
            chunk = min(chunk, size(best) // 2) if removed else chunk // 2
    return best


# ================================================================================ CLI

_TB_FRAME = re.compile(r'File "([^"]+)", line (\d+), in (\S+)')


def _cli_traceback_key(stderr: str) -> tuple[str, str, str]:
    frames = _TB_FRAME.findall(stderr)
    chosen = ("?", "0", "?")
    for fr in frames:
        if f"{os.sep}lang{os.sep}" in fr[0] or f"{os.sep}renderer{os.sep}" in fr[0]:
            chosen = fr
    name = chosen[0]
    try:
        name = str(Path(name).resolve().relative_to(ROOT))
    except (ValueError, OSError):
        name = Path(name).name
    last = [ln for ln in stderr.strip().splitlines() if ln and not ln.startswith(" ")]
    exc = last[-1].split(":", 1)[0] if last else "?"
    return exc, name, chosen[2]


@dataclasses.dataclass
class CliJob:
    index: int
    generator: str
    data: bytes
    expected: str           # in-process kind: accepted | error | finding
    commands: list = dataclasses.field(default_factory=lambda: ["check", "fmt", "pov"])


class CliRunner:
    """Runs `whitted check|fmt|pov` on queued inputs one command at a time, without
    blocking the fuzz loop: poll() starts and finishes commands."""

    def __init__(self, folder: Path, timeout: float = CLI_TIMEOUT):
        self.folder = Path(folder)
        self.outdir = self.folder / "cli-out"
        self.outdir.mkdir(exist_ok=True)
        self.timeout = timeout
        self.queue: deque[CliJob] = deque()
        self.job: CliJob | None = None
        self.proc = None
        self.started = 0.0
        self.command = ""
        self.inputs = 0
        self.runs = 0
        self.cut = 0
        self.env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]),
            OPENBLAS_NUM_THREADS="1")
        self.env.pop("PYTHONSTARTUP", None)

    def has_findings(self) -> bool:
        """Whether a finding's input waits for, or is in, a command-line check."""
        return any(j.expected == "finding" for j in self.queue) or (
            self.job is not None and self.job.expected == "finding")

    def pending(self) -> int:
        return len(self.queue) + (self.job is not None)

    def submit(self, job: CliJob) -> None:
        self.queue.append(job)

    def _begin(self) -> None:
        if self.job is None:
            if not self.queue:
                return
            self.job = self.queue.popleft()
            self.inputs += 1
            (self.folder / MAIN_NAME).write_bytes(self.job.data)
        self.command = self.job.commands.pop(0)
        for p in self.outdir.iterdir():
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink()
        argv = [sys.executable, "-m", "lang.cli", self.command, MAIN_NAME]
        if self.command == "pov":
            argv += ["-o", str(self.outdir / "out.pov")]
        # Output goes to files, not pipes: `fmt` of a scene whose uses expand to 100,000
        # objects prints megabytes, and a pipe nobody reads would stall it.
        self.stdout = open(self.folder / "cli-stdout.txt", "w+b")  # noqa: SIM115
        self.stderr = open(self.folder / "cli-stderr.txt", "w+b")  # noqa: SIM115
        self.proc = subprocess.Popen(argv, cwd=self.folder, env=self.env,
                                     stdin=subprocess.DEVNULL, stdout=self.stdout,
                                     stderr=self.stderr, start_new_session=True)
        self.started = time.monotonic()
        self.runs += 1

    def poll(self, wait: float = 0.0) -> list[tuple[CliJob, Outcome]]:
        """Findings of the commands that finished; starts the next command."""
        found = []
        end = time.monotonic() + wait
        while True:
            if self.proc is None:
                self._begin()
                if self.proc is None:
                    return found
            if self.proc.poll() is None:
                if time.monotonic() - self.started > self.timeout:
                    self._stop_proc()
                    found.append((self.job, Outcome(
                        "finding", ("cli", self.command, "timeout"),
                        f"whitted {self.command}: no result after {self.timeout:g} s")))
                    self._next()
                    continue
                if time.monotonic() >= end:
                    return found
                time.sleep(0.01)
                continue
            rc = self.proc.returncode
            out, err = self._outputs()
            finding = self._judge(self.job, self.command, rc, out, err.decode("utf-8", "replace"))
            if finding is not None:
                found.append((self.job, finding))
            self._next()

    def _outputs(self) -> tuple[bytes, bytes]:
        """The command's stdout (its first megabyte) and stderr; closes both files."""
        got = []
        for f in (self.stdout, self.stderr):
            try:
                f.seek(0)
                got.append(f.read(2**20))
                f.close()
            except (OSError, ValueError):
                got.append(b"")
        return got[0], got[1]

    def _next(self) -> None:
        self.proc = None
        if self.job is not None and not self.job.commands:
            self.job = None

    def _stop_proc(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5)
        except (subprocess.TimeoutExpired, OSError):
            pass
        self._outputs()

    def stop(self) -> int:
        """Kill what runs and drop the queue; returns how many inputs were cut off."""
        cut = len(self.queue) + (self.job is not None)
        if self.proc is not None and self.proc.poll() is None:
            self._stop_proc()
        self.proc = None
        self.job = None
        self.queue.clear()
        self.cut += cut
        return cut

    def _judge(self, job: CliJob, command: str, rc: int, out: bytes, err: str) -> Outcome | None:
        name = f"whitted {command}"
        if "Traceback (most recent call last)" in err:
            exc, file, func = _cli_traceback_key(err)
            return Outcome("finding", ("cli", command, "traceback", exc, file, func),
                           f"{name}: traceback on stderr ({exc} in {file} {func}), exit {rc}",
                           err[-20000:])
        if rc not in (0, 1, 2):
            return Outcome("finding", ("cli", command, "exit status", rc),
                           f"{name}: exit status {rc}", err[-20000:])
        if command in ("check", "fmt") and job.expected in ("accepted", "error"):
            want = 0 if job.expected == "accepted" else 1
            if rc != want:
                return Outcome("finding", ("cli", command, "disagrees", job.expected, rc),
                               f"{name}: exit {rc}, but in process the input was "
                               f"{'accepted' if want == 0 else 'a scene error'}", err[-20000:])
        if rc == 1:
            first = err.lstrip("\n").split("\n", 1)[0]
            if not (_HEAD.match(first) or first.startswith("whitted ")):
                return Outcome("finding", ("cli", command, "message without a position"),
                               f"{name}: exit 1 with a message without a position: "
                               f"{first[:200]!r}", err[-20000:])
        if command == "pov":
            left = sorted(p.name for p in self.outdir.iterdir())
            if rc != 0 and left:
                return Outcome("finding", ("cli", "pov", "partial output"),
                               f"{name}: exit {rc} left {', '.join(left)} behind", err[-20000:])
            if rc == 0 and (left != ["out.pov"] or (self.outdir / "out.pov").stat().st_size == 0):
                return Outcome("finding", ("cli", "pov", "bad output"),
                               f"{name}: exit 0 and the output folder holds {left}", err[-20000:])
        return None


# ================================================================================ the run

@dataclasses.dataclass
class Finding:
    number: int
    key: tuple
    title: str
    detail: str
    generator: str
    index: int
    data: bytes
    where: str                  # in-process | cli
    count: int = 1
    reproducer: bytes | None = None
    first: int = -1             # the input that found it (index is the smallest one's)
    files: list = dataclasses.field(default_factory=list)


class Run:
    def __init__(self, args):
        self.args = args
        self.tried = Counter()
        self.kinds = {g: Counter() for g in GENERATORS}
        self.findings: dict[tuple, Finding] = {}
        self.cli_sent: set[tuple] = set()
        self.cli_skipped = 0
        self.slowest = (0.0, -1, "", 0)
        self.parse_seconds = 0.0
        self.notes: dict[tuple, list] = {}  # (category, file, line) -> [text, first, count]

    def note(self, notes, index: int) -> None:
        for category, file, line, text in notes:
            n = self.notes.setdefault((category, file, line), [text, index, 0])
            n[2] += 1

    def record(self, key, title, detail, generator, index, data, where) -> Finding | None:
        """Count a finding; returns it when it is new."""
        f = self.findings.get(key)
        if f is not None:
            f.count += 1
            if len(data) < len(f.data):  # keep the smallest example seen
                f.data, f.index, f.generator = data, index, generator
            return None
        f = Finding(len(self.findings) + 1, key, title, detail, generator, index, data, where,
                    first=index)
        self.findings[key] = f
        return f


def _printable(text: str) -> str:
    """`text` with control and other unprintable characters escaped, for the report."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)


def _slug(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()
    return s[:50] or "finding"


def run(args) -> int:
    start = time.monotonic()
    deadline = start + args.budget
    drain = min(10.0, 0.15 * args.budget)       # time kept to finish CLI checks of findings
    loop_end = deadline - drain
    scratch = Path(tempfile.mkdtemp(prefix="whitted-fuzz-"))
    state = Run(args)
    worker = cli = None
    try:
        inproc = scratch / "in-process"
        clidir = scratch / "cli"
        _make_fixtures(inproc)
        _make_fixtures(clidir)
        try:
            import lang  # noqa: F401  (forked workers start warm)
        except BaseException:  # noqa: BLE001 - the worker reports it
            pass
        PACK["enabled"] = not args.no_pack
        _packer()
        try:
            worker = Worker(inproc, args.timeout, args.memory, pack=not args.no_pack)
        except WorkerStartError as e:
            print(f"fuzz: {e}", file=sys.stderr)
            return 2
        cli = CliRunner(clidir, args.cli_timeout) if args.cli_every > 0 else None
        index = 0
        last_progress = start
        while (args.max_inputs <= 0 or index < args.max_inputs) and time.monotonic() < (
                loop_end if cli is not None and cli.has_findings() else deadline - 1.0):
            generator, data = make_input(args.seed, index)
            out = worker.run(data)
            state.tried[generator] += 1
            state.kinds[generator][out.kind] += 1
            state.parse_seconds += out.seconds
            state.note(out.notes, index)
            if out.seconds > state.slowest[0]:
                state.slowest = (out.seconds, index, generator, len(data))
            if out.kind == "finding":
                new = state.record(out.key, out.title, out.detail, generator, index, data,
                                   "in-process")
                if new is not None:
                    _shrink_finding(new, worker, min(deadline - drain / 2,
                                                     time.monotonic() + args.shrink_seconds))
                    print(f"fuzz: finding {new.number}: {_printable(new.title)}",
                          file=sys.stderr)
                    if cli is not None:
                        cli.submit(CliJob(index, generator, new.reproducer or data, "finding"))
            elif cli is not None and index % args.cli_every == 0:
                if cli.pending() < 2:
                    cli.submit(CliJob(index, generator, data, out.kind))
                else:
                    state.cli_skipped += 1
            if cli is not None:
                for job, f in cli.poll():
                    _record_cli(state, job, f)
            index += 1
            now = time.monotonic()
            if now - last_progress >= 10 and not args.quiet:
                last_progress = now
                print(f"fuzz: {now - start:.0f} s, {index} inputs, {len(state.findings)} "
                      "distinct findings", file=sys.stderr)
        if cli is not None:
            # Let the queued checks finish within the budget, the findings' first.
            cli.queue = deque(sorted(cli.queue, key=lambda j: j.expected != "finding"))
            while cli.pending() and time.monotonic() < deadline:
                for job, f in cli.poll(wait=min(0.5, max(0.0, deadline - time.monotonic()))):
                    _record_cli(state, job, f)
            cli.stop()
        elapsed = time.monotonic() - start
        if state.findings:
            _write_findings(state, Path(args.out), scratch)
        report = _report(state, elapsed, worker, cli, scratch)
        if state.findings:
            (Path(args.out) / "report.txt").write_text(report, errors="backslashreplace")
            report += f"\nreproducers and this report: {Path(args.out)}/\n"
        print(report, end="")
        return 1 if state.findings else 0
    finally:
        if worker is not None:
            worker.close()
        if cli is not None:
            cli.stop()
        shutil.rmtree(scratch, ignore_errors=True)


def _record_cli(state: Run, job: CliJob, f: Outcome) -> None:
    new = state.record(f.key, f.title, f.detail, job.generator, job.index, job.data, "cli")
    if new is not None:
        new.reproducer = job.data
        print(f"fuzz: finding {new.number}: {_printable(new.title)}", file=sys.stderr)


def _shrink_finding(f: Finding, worker: Worker, deadline: float) -> None:
    key = f.key
    hang = key[0] in ("timeout", "slow")

    def still_fails(candidate: bytes) -> bool:
        cost = worker.limit_for(candidate) * (2 + 2 * SLOW_GRACE) if hang else 0.0
        if time.monotonic() + cost > deadline:
            return False
        return worker.run(candidate).key == key

    f.reproducer = shrink(f.data, still_fails, deadline)


def _report(state: Run, elapsed: float, worker: Worker, cli: CliRunner | None,
            scratch: Path) -> str:
    args = state.args
    total = sum(state.tried.values())
    lines = [f"whitted fuzz: seed {args.seed}, budget {args.budget:g} s, ran {elapsed:.1f} s, "
             f"per-input limit {args.timeout:g} s",
             f"inputs: {total} ({total / max(elapsed, 1e-9):.1f} inputs/s; "
             f"{state.parse_seconds:.1f} s in the parser)",
             f"  {'generator':<10} {'tried':>7} {'accepted':>9} {'scene-error':>12} "
             f"{'finding':>8}"]
    sums = Counter()
    for g in GENERATORS:
        k = state.kinds[g]
        sums.update(k)
        lines.append(f"  {g:<10} {state.tried[g]:>7} {k['accepted']:>9} {k['error']:>12} "
                     f"{k['finding']:>8}")
    lines.append(f"  {'total':<10} {total:>7} {sums['accepted']:>9} {sums['error']:>12} "
                 f"{sums['finding']:>8}")
    if state.slowest[1] >= 0:
        s = state.slowest
        lines.append(f"slowest input: #{s[1]} ({s[2]}, {s[3]:,} bytes), {s[0]:.2f} s")
    lines.append(f"parser worker restarts: {worker.restarts}; accepted scenes also checked: "
                 "fmt round trip, with a BOM, with CRLF, JSON, pov"
                 + (", renderer pack" if PACK["enabled"] else " (no renderer pack)"))
    if cli is not None:
        lines.append(f"CLI: {cli.inputs} inputs through check, fmt and pov ({cli.runs} runs, "
                     f"every {args.cli_every}th input and each new finding); "
                     f"{state.cli_skipped} samples skipped while busy, {cli.cut} cut off by "
                     f"the budget")
    else:
        lines.append("CLI: not run (--cli-every 0)")
    if state.notes:
        lines.append(f"warnings (not findings): {len(state.notes)} distinct")
        for (category, file, line), (text, first, count) in state.notes.items():
            lines.append(f"  {category} at {file}:{line}: {_printable(text)[:120]} "
                         f"({count} input{'s' * (count != 1)}, first #{first})")
    n = len(state.findings)
    lines.append(f"distinct findings: {n}")
    for f in state.findings.values():
        size = min(len(d) for d in (f.reproducer, f.data) if d is not None)
        lines.append(f"  {f.number}. [{f.where}] {_printable(f.title)}")
        smallest = "" if f.index == f.first else \
            f", smallest #{f.index} ({f.generator}, {len(f.data):,} bytes)"
        lines.append(f"     seen {f.count} time{'s' * (f.count != 1)}: first at input #{f.first}"
                     f"{smallest}; reproducer {size:,} bytes"
                     + (f": {f.files[0]}" if f.files else ""))
    return "\n".join(lines).replace(str(scratch), "<scratch>") + "\n"


def _how_to_reproduce(key: tuple, scene: Path) -> str:
    cli = "python -m lang.cli"
    stage = key[0]
    if stage == "cli":
        extra = f" -o {scene.with_suffix('.pov')}" if key[1] == "pov" else ""
        return f"{cli} {key[1]} {scene}{extra}"
    if stage == "fmt":
        return (f"{cli} fmt {scene} > /tmp/fmt.scene && {cli} check /tmp/fmt.scene  "
                "(fmt's output must parse to the same IR)")
    if stage in ("BOM", "CRLF"):
        return (f"{cli} check {scene}  (accepted; the same text with "
                f"{'a byte order mark' if stage == 'BOM' else 'CRLF line ends'} is not)")
    if stage == "pack":
        return (f"{cli} check {scene}  (accepted) and python -c \"import lang, renderer.pack; "
                f"renderer.pack.pack(lang.parse_file('{scene}'))\"  (refused)")
    if stage in ("json", "pov"):
        return f"{cli} {'ir' if stage == 'json' else 'pov'} {scene}"
    return f"{cli} check {scene}"


def _write_findings(state: Run, out: Path, scratch: Path) -> None:
    """NN-NAME.scene and NN-NAME.txt for each finding (report.txt is written after)."""
    out.mkdir(parents=True, exist_ok=True)
    for f in state.findings.values():
        base = f"{f.number:02d}-{_slug(' '.join(str(k) for k in f.key))}"
        data = min((d for d in (f.reproducer, f.data) if d is not None), key=len)
        scene = out / f"{base}.scene"
        scene.write_bytes(data)
        f.files = [str(scene)]
        preview = data[:600].decode("utf-8", "backslashreplace")
        note = [f"finding {f.number}: {_printable(f.title)}",
                f"signature: {f.key}",
                f"found by: {f.where}; seed {state.args.seed}, first at input #{f.first}, "
                f"seen {f.count} time{'s' * (f.count != 1)}; smallest: input #{f.index} "
                f"({f.generator}, {len(f.data):,} bytes)",
                f"reproducer: {scene.name} ({len(data):,} bytes; make_input(seed, index) in "
                "bench/fuzz.py gives the original input)",
                "reproduce: " + _how_to_reproduce(f.key, scene),
                "  (includes in the reproducer name files of the fuzz scratch folder: copies",
                "  of examples/ and the fixtures of bench/fuzz.py's _make_fixtures; the",
                f"  input was parsed as lang.parse_text(text, '<scratch>/{MAIN_NAME}'))",
                "", "--- reproducer (first 600 bytes) ---", preview,
                "", "--- detail ---", f.detail]
        text = "\n".join(note).replace(str(scratch), "<scratch>") + "\n"
        (out / f"{base}.txt").write_text(text, errors="backslashreplace")


def _positive(kind):
    def check(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"must be above 0: {text!r}")
        return v
    return check


def _non_negative_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more: {text!r}")
    return v


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="fuzz.py", description="Fuzz the scene parser and the whitted CLI for a fixed "
        "budget and report what was found (exit 0: nothing, 1: findings, 2: usage).")
    p.add_argument("--budget", type=_positive(float), default=60.0, metavar="SECONDS",
                   help="total time, everything included (default 60)")
    p.add_argument("--seed", type=int, default=0, help="input i is the same for a seed")
    p.add_argument("--out", default="fuzz-findings", metavar="DIR",
                   help="where reproducers go, created only if there are findings "
                   "(default ./fuzz-findings)")
    p.add_argument("--timeout", type=_positive(float), default=PARSE_TIMEOUT,
                   metavar="SECONDS", help="per-input limit in process (default 2)")
    p.add_argument("--cli-every", type=_non_negative_int, default=25, metavar="N",
                   help="also run the CLI on every Nth input (0: never; default 25)")
    p.add_argument("--cli-timeout", type=_positive(float), default=CLI_TIMEOUT,
                   metavar="SECONDS", help="per CLI command (default 30)")
    p.add_argument("--max-inputs", type=_non_negative_int, default=0, metavar="N",
                   help="stop after N inputs (0: only the budget)")
    p.add_argument("--shrink-seconds", type=_positive(float), default=SHRINK_SECONDS,
                   metavar="SECONDS", help="time to shrink each finding (default 8)")
    p.add_argument("--memory", type=_non_negative_int, default=MEMORY_LIMIT_MB, metavar="MB",
                   help="address space a parse may add, in MB (0: no limit; default 2048)")
    p.add_argument("--no-pack", action="store_true",
                   help="do not pack accepted scenes with the renderer's packer (numpy; "
                   "it compiles no kernel)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = p.parse_args(argv)
    try:
        return run(args)
    except KeyboardInterrupt:
        print("fuzz: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
