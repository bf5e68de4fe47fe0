"""The warm render server (lang/warm.py): a served render is the render the process would
have made itself, with the same files, output, exit status and signals."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lang import warm
from tests.conftest import TINY_SCENE

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the warm server needs Linux (abstract sockets)")

SERVER_ENV = {"WHITTED_SERVER": "1", "WHITTED_SERVER_IDLE": "120"}


def whitted(*args, cwd=None, env=None, **kw):
    return subprocess.run([sys.executable, "-m", "lang.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=120, **kw)


def children_of(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry))
    return found


def server_pid(env) -> int | None:
    """The pid of the server a `whitted` run under `env` would use (the key is computed as
    that run computes it: after lang.cli's import, which sets a variable)."""
    r = subprocess.run([sys.executable, "-c", "import lang.cli; from lang import warm; "
                        "print(warm.server_pid())"], capture_output=True, text=True, env=env,
                       timeout=60)
    return None if r.stdout.strip() == "None" else int(r.stdout)


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """An environment whose renders a warm server runs, and that server's pid. The first
    render (in its own process) starts it."""
    env = dict(os.environ, **SERVER_ENV)
    scene = tmp_path_factory.mktemp("warm") / "tiny.scene"
    scene.write_text(TINY_SCENE)
    r = whitted("render", str(scene), "-o", str(scene.with_suffix(".png")), "--quiet",
                env=env)
    assert r.returncode == 0, r.stderr
    pid = None
    for _ in range(100):  # its imports take about a second
        pid = server_pid(env)
        if pid:
            break
        time.sleep(0.1)
    assert pid, "no server started"
    yield env, pid, scene
    os.kill(pid, signal.SIGTERM)


def stats_of(path: Path) -> dict:
    import json
    return json.loads(path.read_text())


def test_a_served_render_is_the_same_render(served, tmp_path):
    env, pid, scene = served
    own = dict(env, WHITTED_SERVER="0")
    outs = {}
    for name, e in (("own", own), ("warm server", env)):
        out, js = tmp_path / f"{name}.png", tmp_path / f"{name}.json"
        r = whitted("render", str(scene), "-o", str(out), "--quiet", "--stats-json", str(js),
                    env=e)
        assert r.returncode == 0, r.stderr
        assert (r.stdout, r.stderr) == ("", "")
        assert stats_of(js)["process"] == name  # the second was served
        outs[name] = out.read_bytes()
    assert outs["own"] == outs["warm server"]


def test_relative_paths_and_umask_are_the_askers(served, tmp_path):
    env, pid, scene = served
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "s.scene").write_text(TINY_SCENE)
    old = os.umask(0o077)
    try:
        r = whitted("render", "s.scene", "-o", "out.png", "--quiet", "--stats-json", "s.json",
                    cwd=tmp_path / "sub", env=env)
    finally:
        os.umask(old)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "sub" / "out.png"
    assert stats_of(tmp_path / "sub" / "s.json")["process"] == "warm server"
    assert out.stat().st_mode & 0o077 == 0  # the asking process's umask, not the server's


@pytest.mark.parametrize("args, code, text", [
    (["render", "missing.scene", "-o", "x.png"], 1, "missing.scene"),
    (["render", "-o", "x.png"], 2, "the following arguments are required: file"),
    (["render", "s.scene", "-o", "x.bmp"], 2, "whitted render: error"),
    (["render", "--help"], 0, "usage: whitted render"),
])
def test_errors_and_exit_codes_are_the_same(served, tmp_path, args, code, text):
    env, pid, scene = served
    (tmp_path / "s.scene").write_text(TINY_SCENE)
    got = {}
    for name, e in (("own", dict(env, WHITTED_SERVER="0")), ("served", env)):
        r = whitted(*args, cwd=tmp_path, env=e)
        got[name] = (r.returncode, r.stdout, r.stderr)
    assert got["own"] == got["served"]
    assert got["served"][0] == code and text in (got["served"][1] + got["served"][2])


@pytest.mark.parametrize("command", [["check"], ["ir"], ["fmt"], ["pov"],
                                     ["pov", "--width", "0"]])
@pytest.mark.parametrize("good", [True, False])
def test_the_language_commands_served_say_what_their_own_process_says(served, tmp_path,
                                                                     command, good):
    """check, ir, fmt and pov are served too: the same output, errors and exit status."""
    env, pid, scene = served
    text = TINY_SCENE if good else TINY_SCENE.replace("radius 0.7", "radius 0.7 radios 2")
    (tmp_path / "s.scene").write_text(text)
    got = {}
    for name, e in (("own", dict(env, WHITTED_SERVER="0")), ("served", env)):
        r = whitted(command[0], "s.scene", *command[1:], cwd=tmp_path, env=e)
        got[name] = (r.returncode, r.stdout, r.stderr)
    assert got["own"] == got["served"]
    assert got["own"][0] == (2 if "--width" in command else 0 if good else 1)
    assert got["own"][1] or got["own"][2]


def test_a_scene_error_is_printed_by_the_child(served, tmp_path):
    env, pid, scene = served
    bad = tmp_path / "bad.scene"
    bad.write_text(TINY_SCENE.replace("radius 0.7", "radius 0.7 radios 2"))
    r = whitted("render", str(bad), "-o", str(tmp_path / "x.png"), env=env)
    assert r.returncode == 1 and f"{bad}:" in r.stderr and "^" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "x.png").exists()


def _long_render(env, tmp_path):
    out = tmp_path / "big.png"
    p = subprocess.Popen([sys.executable, "-m", "lang.cli", "render", str(served_scene(tmp_path)),
                          "-o", str(out), "--width", "3000", "--height", "2250", "--aa", "4",
                          "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env)
    return p, out


def served_scene(tmp_path):
    s = tmp_path / "t.scene"
    s.write_text(TINY_SCENE)
    return s


def _wait_for_child(server: int, before: list[int]) -> int:
    for _ in range(200):
        new = [c for c in children_of(server) if c not in before]
        if new:
            return new[0]
        time.sleep(0.05)
    raise AssertionError("the server forked no child")


@pytest.mark.parametrize("signum, code, text", [(signal.SIGINT, 130, "interrupted"),
                                               (signal.SIGTERM, 143, "terminated (SIGTERM)")])
def test_signals_reach_the_child(served, tmp_path, signum, code, text):
    env, pid, scene = served
    before = children_of(pid)
    p, out = _long_render(env, tmp_path)
    child = _wait_for_child(pid, before)
    time.sleep(1.0)  # rendering by now
    p.send_signal(signum)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == code and text in stderr, stderr
    assert not out.exists() and sorted(f.name for f in tmp_path.iterdir()) == ["t.scene"]
    assert child not in children_of(pid)


def test_a_client_killed_outright_takes_its_child_with_it(served, tmp_path):
    env, pid, scene = served
    before = children_of(pid)
    p, out = _long_render(env, tmp_path)
    child = _wait_for_child(pid, before)
    time.sleep(0.5)
    p.kill()  # SIGKILL: the client cannot forward anything; the server sees it close
    p.communicate(timeout=60)
    for _ in range(200):
        if child not in children_of(pid):
            break
        time.sleep(0.05)
    assert child not in children_of(pid)
    assert not out.exists()


def test_the_key_follows_sources_environment_and_limits(monkeypatch, tmp_path):
    src = tmp_path / "lang"
    src.mkdir()
    (src / "a.py").write_text("x = 1\n")
    monkeypatch.setattr(warm, "_sources", lambda: [str(src)])
    k0 = warm.server_key()
    assert warm.server_key() == k0
    os.utime(src / "a.py", ns=(1, 1))
    k1 = warm.server_key()
    assert k1 != k0
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "n"))
    k2 = warm.server_key()
    assert k2 != k1
    monkeypatch.setenv("WHITTED_SERVER_IDLE", "5")  # the server's own switch: same server
    assert warm.server_key() == k2
    monkeypatch.setenv("SOME_UNRELATED_VARIABLE", "1")  # read when used: the child has it
    assert warm.server_key() == k2
    import resource
    monkeypatch.setattr(resource, "getrlimit", lambda what: (1, 1))
    assert warm.server_key() != k2


def test_an_idle_server_exits(tmp_path):
    env = dict(os.environ, WHITTED_SERVER="1", WHITTED_SERVER_IDLE="3",
               WHITTED_CACHE_DIR=str(tmp_path / "cache"),  # another key: a server of its own
               OPENBLAS_NUM_THREADS="1")
    code = "import lang.cli; from lang.warm import serve, server_key; serve(server_key())"
    p = subprocess.Popen([sys.executable, "-c", code], env=env)
    seen = None
    for _ in range(100):
        seen = server_pid(env)
        if seen or p.poll() is not None:
            break
        time.sleep(0.05)
    assert seen == p.pid  # it listened
    assert p.wait(timeout=60) == 0  # and then, with nothing to do, left


def test_a_server_whose_files_change_exits(tmp_path):
    """An edit of a source file ends the idle server of the old files within seconds."""
    extra = tmp_path / "src"
    extra.mkdir()
    (extra / "a.py").write_text("x = 1\n")
    env = dict(os.environ, WHITTED_SERVER="1", WHITTED_SERVER_IDLE="120",
               WHITTED_CACHE_DIR=str(tmp_path / "cache"), OPENBLAS_NUM_THREADS="1")
    code = ("import lang.cli, lang.warm as w; old = w._sources; "
            f"w._sources = lambda: old() + [{str(extra)!r}]; w.serve(w.server_key())")
    p = subprocess.Popen([sys.executable, "-c", code], env=env)
    try:
        time.sleep(3.0)  # listening by now
        assert p.poll() is None
        os.utime(extra / "a.py", ns=(1, 1))
        assert p.wait(timeout=30) == 0
    finally:
        p.kill()


def test_off_means_in_process(tmp_path):
    assert not warm.enabled({"WHITTED_SERVER": "0"})
    assert warm.enabled({}) == sys.platform.startswith("linux")
