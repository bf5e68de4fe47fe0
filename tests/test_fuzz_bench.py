"""bench/fuzz.py runs end to end, reports its counts, and its classifier and watchdog flag
planted failures. Real findings (lang bugs) do not fail this test: it checks the report's
shape, not that nothing was found."""

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lang import SceneError
from lang.errors import Diagnostic
from lang.ir import Pos

from conftest import load_bench

ROOT = Path(__file__).parent.parent
SCRIPT = ROOT / "bench" / "fuzz.py"


fuzz = load_bench("fuzz")


def test_a_five_second_run_prints_the_report_with_its_counts(tmp_path):
    out = tmp_path / "findings"
    start = time.monotonic()
    proc = subprocess.run([sys.executable, str(SCRIPT), "--budget", "5", "--seed", "1",
                           "--out", str(out), "--quiet"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=90)
    took = time.monotonic() - start
    assert proc.returncode in (0, 1), proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    report = proc.stdout
    assert re.search(r"^whitted fuzz: seed 1, budget 5 s, ran [\d.]+ s", report, re.M), report
    m = re.search(r"^inputs: (\d+) \(([\d.]+) inputs/s", report, re.M)
    assert m and int(m.group(1)) > 0, report
    assert re.search(r"generator\s+tried\s+accepted\s+scene-error\s+finding", report)
    rows = {}
    for name in ("grammar", "mutation", "bytes", "total"):
        row = re.search(rf"^  {name}\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)$", report, re.M)
        assert row, f"no {name} row in:\n{report}"
        rows[name] = [int(x) for x in row.groups()]
        assert rows[name][0] == sum(rows[name][1:]), row.group(0)
    assert rows["total"][0] == int(m.group(1))
    assert [sum(rows[g][i] for g in ("grammar", "mutation", "bytes")) for i in range(4)] \
        == rows["total"]
    assert re.search(r"^CLI: \d+ inputs through check, fmt and pov", report, re.M), report
    found = re.search(r"^distinct findings: (\d+)$", report, re.M)
    assert found, report
    n = int(found.group(1))
    assert (proc.returncode == 1) == (n > 0)
    if n:
        scenes = sorted(out.glob("*.scene"))
        assert len(scenes) == n and (out / "report.txt").is_file()
        assert len(list(out.glob("*.txt"))) == n + 1
        assert len(re.findall(r"^  \d+\. \[(in-process|cli)\] ", report, re.M)) == n
    else:
        assert not out.exists(), "the findings folder is made only when there are findings"
    assert took < 60


def test_usage_errors_exit_2(tmp_path):
    for argv in (["--budget", "-1"], ["--budget", "soon"], ["--seed", "x"], ["--what"]):
        proc = subprocess.run([sys.executable, str(SCRIPT), *argv], cwd=tmp_path,
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, (argv, proc.stdout, proc.stderr)
        assert not (tmp_path / "fuzz-findings").exists()


def test_inputs_are_the_same_for_a_seed():
    assert [fuzz.make_input(3, i) for i in range(40)] == [fuzz.make_input(3, i) for i in range(40)]
    assert [fuzz.make_input(3, i) for i in range(40)] != [fuzz.make_input(4, i) for i in range(40)]
    kinds = {fuzz.make_input(3, i)[0] for i in range(200)}
    assert kinds == set(fuzz.GENERATORS)


def _divide(data, path):
    return 1 / 0


def test_an_exception_other_than_scene_error_is_a_finding(tmp_path):
    path = str(tmp_path / "a.scene")
    out = fuzz.classify(b"sphere { }", path, parse=_divide)
    assert out.kind == "finding"
    assert "ZeroDivisionError" in out.key and "ZeroDivisionError" in out.title
    assert "Traceback" in out.detail


def _raiser(*diagnostics):
    def parse(data, path):
        raise SceneError(list(diagnostics))
    return parse


def test_malformed_scene_errors_are_findings(tmp_path):
    path = str(tmp_path / "a.scene")
    data = b"sphere { center 0 radius -1 }\n"
    cases = {
        "no position": _raiser(Diagnostic(Pos("", 0, 0), "boom")),
        "0:0 in a file with content": _raiser(Diagnostic(Pos(path, 0, 0), "boom")),
        "past the end": _raiser(Diagnostic(Pos(path, 9, 1), "boom")),
        "empty message": _raiser(Diagnostic(Pos(path, 1, 1), "")),
        "traceback": _raiser(Diagnostic(Pos(path, 1, 1),
                                        "Traceback (most recent call last): oops")),
        "too long": _raiser(Diagnostic(Pos(path, 1, 1), "x" * 6000)),
        "escape code": _raiser(Diagnostic(Pos(path, 1, 1), "bad \x1b[2J")),
        "two lines": _raiser(Diagnostic(Pos(path, 1, 1), "one\ntwo")),
        "wrong excerpt": _raiser(Diagnostic(Pos(path, 1, 1), "boom", "another line")),
        "no diagnostics": _raiser(),
    }
    for name, parse in cases.items():
        out = fuzz.classify(data, path, parse=parse)
        assert out.kind == "finding", name
    good = _raiser(Diagnostic(Pos(path, 1, 26), "'radius' must be > 0, got -1",
                              "sphere { center 0 radius -1 }"))
    assert fuzz.classify(data, path, parse=good).kind == "error"


def test_the_real_parser_is_classified(tmp_path):
    path = tmp_path / "a.scene"
    for data, kind in ((b"sphere { center 0 radius 1 }\n", "accepted"),
                       (b"sphere { center 0 raduis 1 }\n", "error"),
                       (b"\xef\xbb\xbfsphere { center 0 radius 1 }\n", "accepted")):
        path.write_bytes(data)
        assert fuzz.classify(data, str(path)).kind == kind, data


def _sleepy(data, path):
    if data == b"hang":
        time.sleep(60)
    return None


@pytest.mark.skipif(sys.platform == "win32", reason="the watchdog uses SIGUSR1")
def test_the_watchdog_reports_a_hang_and_the_worker_carries_on(tmp_path):
    worker = fuzz.Worker(tmp_path, timeout=0.3, parse=_sleepy)
    try:
        out = worker.run(b"hang")
        assert out.kind == "finding" and out.key[0] == "timeout", out
        assert out.key[1] == "parse" and out.key[3] == "_sleepy", out.key
        assert worker.restarts == 1
        assert worker.run(b"fine").kind == "accepted"
    finally:
        worker.close()


def test_shrinking_keeps_the_failure_and_drops_the_rest():
    data = b"line one\nline two\nthe BAD line\nline four\n" * 3
    small = fuzz.shrink(data, lambda b: b"BAD" in b, time.monotonic() + 10)
    assert small == b"BAD"
