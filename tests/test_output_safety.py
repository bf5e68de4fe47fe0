"""No output is ever lost: a full disk, two options naming one file, a bad output path and
SIGTERM during a write each leave the files that were there as they were, no temporary file
behind, and a one-line message with the right exit status."""

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import uuid

import numpy as np
import pytest

from conftest import TINY_SCENE, needs_povray
from lang import outfiles

SCENE = TINY_SCENE
GOOD = b"a good file that must survive"


def whitted(*args, **kw):
    return subprocess.run([sys.executable, "-m", "lang.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600, **kw)


@pytest.fixture
def scene(tmp_path):
    p = tmp_path / "s.scene"
    p.write_text(SCENE)
    return p


def _one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if ".tmp" in p.name)


@pytest.fixture
def full_dir(tmp_path):
    """A folder on a small filesystem that is already full: a tmpfs where this process may
    mount one (root on Linux); elsewhere the test skips, and the RLIMIT_FSIZE tests below
    cover the same writers."""
    mnt = tmp_path / f"full-{uuid.uuid4().hex[:6]}"
    mnt.mkdir()
    if shutil.which("mount") is None or os.geteuid() != 0:
        pytest.skip("a full filesystem needs a tmpfs mount (root on Linux)")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        (mnt / "a.png").write_bytes(GOOD)
        (mnt / "a.exr").write_bytes(GOOD)
        (mnt / "s.json").write_bytes(GOOD)
        (mnt / "a.pov").write_bytes(GOOD)
        with open(mnt / "filler", "wb", buffering=0) as f:  # fill what is left
            try:
                while True:
                    f.write(b"\0" * 4096)
            except OSError:
                pass
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.mark.parametrize("args", [("a.png",), ("a.png", "--bits", "16"), ("a.exr",),
                                  ("a.png", "--band-rows", "16"), ("a.exr", "--band-rows", "16")],
                         ids=["png8", "png16", "exr", "png8 streamed", "exr streamed"])
def test_render_to_a_full_disk_keeps_the_old_file(scene, full_dir, args):
    out = full_dir / args[0]
    r = whitted("render", scene, "-o", out, *args[1:], "--width", "320", "--height", "240",
                "--quiet")
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert str(out) in _one_line(r.stderr)
    assert out.read_bytes() == GOOD
    assert _leftovers(full_dir) == []


def test_stats_json_and_pov_to_a_full_disk_keep_the_old_file(scene, full_dir, tmp_path):
    r = whitted("render", scene, "-o", tmp_path / "ok.png", "--stats-json",
                full_dir / "s.json", "--quiet")
    assert r.returncode == 1 and "s.json" in _one_line(r.stderr)
    assert (full_dir / "s.json").read_bytes() == GOOD
    big = tmp_path / "big.scene"  # a .pov larger than the space left
    big.write_text(SCENE + "".join(f"sphere {{ center <{i}, 0, 9> radius 0.1 }}\n"
                                   for i in range(4000)))
    r = whitted("pov", big, "-o", full_dir / "a.pov")
    assert r.returncode == 1 and "a.pov" in _one_line(r.stderr)
    assert (full_dir / "a.pov").read_bytes() == GOOD
    assert _leftovers(full_dir) == []


@needs_povray
def test_povray_to_a_full_disk_keeps_the_old_file(scene, full_dir):
    out = full_dir / "a.png"
    r = whitted("povray", scene, "-o", out, "--width", "320", "--height", "240")
    assert r.returncode == 1 and str(out) in _one_line(r.stderr)
    assert out.read_bytes() == GOOD and _leftovers(full_dir) == []


def _save_with_file_size_limit(tmp_path, save_call: str, limit: int):
    """Run `save_call` (with `img` a 400x300 render-like image) in a child whose files may
    not grow past `limit` bytes: the writes past it fail (EFBIG), as on a full disk."""
    code = f"""
        import resource, signal, numpy as np
        from renderer.image import Image
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        rng = np.random.default_rng(1)
        img = Image(rng.random((300, 400, 3), dtype=np.float32),
                    np.ones((300, 400), np.float32),
                    rng.integers(0, 1000, (300, 400), dtype=np.int32))
        resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))
        {save_call}
    """
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("call", ["img.save('a.png')", "img.save('a.png', bits=16)",
                                  "img.save('a.exr')", "img.save_ids('a.exr')"])
def test_a_writer_whose_writes_fail_keeps_the_old_file(tmp_path, call):
    target = tmp_path / call.split("'")[1]
    target.write_bytes(GOOD)
    r = _save_with_file_size_limit(tmp_path, call, 20_000)
    assert r.returncode != 0 and "ImageWriteError" in r.stderr, r.stderr
    assert target.read_bytes() == GOOD
    assert _leftovers(tmp_path) == []


def test_the_same_writer_succeeds_under_a_large_limit(tmp_path):
    r = _save_with_file_size_limit(tmp_path, "img.save('a.png')", 10_000_000)
    assert r.returncode == 0, r.stderr
    outfiles.check_png(tmp_path / "a.png")


def test_check_png_finds_every_truncation(tmp_path):
    from renderer.image import Image
    rng = np.random.default_rng(2)
    img = Image(rng.random((40, 50, 3), dtype=np.float32), np.ones((40, 50), np.float32),
                np.zeros((40, 50), np.int32))
    good = img.save(tmp_path / "g.png").read_bytes()
    outfiles.check_png(tmp_path / "g.png")
    bad = tmp_path / "b.png"
    for n in (0, 7, 8, 33, len(good) // 2, len(good) - 12, len(good) - 1):
        bad.write_bytes(good[:n])
        with pytest.raises(outfiles.OutputError):
            outfiles.check_png(bad)
    hole = bytearray(good)
    hole[100:200] = bytes(100)  # a block of zeros where data was
    bad.write_bytes(bytes(hole))
    with pytest.raises(outfiles.OutputError):
        outfiles.check_png(bad)


@pytest.mark.parametrize("a,b", [("-o", "--stats-json"), ("-o", "--ids"),
                                 ("--ids", "--stats-json")])
def test_two_outputs_naming_one_file_are_a_usage_error(scene, tmp_path, a, b):
    same = tmp_path / ("x.exr" if "--ids" in (a, b) else "x.png")
    same.write_bytes(GOOD)
    other = {"-o": tmp_path / "o.exr", "--ids": tmp_path / "i.exr",
             "--stats-json": tmp_path / "s.json"}
    args = {a: same, b: same}
    if "-o" not in args:
        args["-o"] = other["-o"]
    flat = [x for k, v in args.items() for x in (k, v)]
    r = whitted("render", scene, *flat, "--quiet")
    assert r.returncode == 2 and "same file" in _one_line(r.stderr)
    assert same.read_bytes() == GOOD


def test_the_same_file_through_a_link_or_the_scene_itself_is_refused(scene, tmp_path):
    (tmp_path / "x.png").write_bytes(GOOD)
    os.link(tmp_path / "x.png", tmp_path / "hard.png")
    os.symlink(tmp_path / "x.png", tmp_path / "soft.png")
    for alias in ("hard.png", "soft.png"):
        r = whitted("render", scene, "-o", tmp_path / "x.png", "--stats-json",
                    tmp_path / alias, "--quiet")
        assert r.returncode == 2 and "same file" in r.stderr
    r = whitted("render", scene, "-o", tmp_path / "o.png", "--stats-json", scene, "--quiet")
    assert r.returncode == 2 and scene.read_text() == SCENE
    r = whitted("pov", scene, "-o", scene)
    assert r.returncode == 2 and scene.read_text() == SCENE


@pytest.mark.parametrize("option", ["-o", "--stats-json", "--ids"])
@pytest.mark.parametrize("where", ["missing", "folder", "file-as-folder"])
def test_bad_output_paths_are_refused_before_rendering(scene, tmp_path, option, where):
    (tmp_path / "plain").write_text("x")
    name = {"-o": "o.png", "--stats-json": "s.json", "--ids": "i.exr"}[option]
    path = {"missing": tmp_path / "nowhere" / name,
            "folder": tmp_path / "dir.exr" if option == "--ids" else tmp_path,
            "file-as-folder": tmp_path / "plain" / name}[where]
    (tmp_path / "dir.exr").mkdir(exist_ok=True)
    args = {"-o": tmp_path / "o.png", option: path}
    flat = [x for k, v in args.items() for x in (k, v)]
    t = time.perf_counter()
    r = whitted("render", scene, *flat, "--quiet", "--width", "2000", "--height", "2000")
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "cannot write" in _one_line(r.stderr)
    assert not (tmp_path / "o.png").exists()  # nothing was rendered or written
    assert time.perf_counter() - t < 60


def test_povray_and_pov_check_their_output_first(scene, tmp_path):
    for cmd in ("pov", "povray"):
        r = whitted(cmd, scene, "-o", tmp_path / "nowhere" / "x.png")
        assert r.returncode == 2 and "does not exist" in _one_line(r.stderr)


def test_sigterm_during_a_write_removes_the_temporary_file(scene, tmp_path):
    """SIGTERM while the image is being written: exit 143, no temporary file, the old file
    as it was. The write is slowed (a large image) and the signal sent once the temporary
    file appears."""
    out = tmp_path / "a.png"
    out.write_bytes(GOOD)
    proc = subprocess.Popen([sys.executable, "-m", "lang.cli", "render", str(scene), "-o",
                             str(out), "--quiet", "--width", "2400", "--height", "1800",
                             "--bits", "16"], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while not _leftovers(tmp_path) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    if proc.poll() is not None:
        pytest.fail(f"the render ended before its write was seen: {proc.stderr.read()}")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    assert out.read_bytes() == GOOD and _leftovers(tmp_path) == []


def test_sigterm_during_the_render_exits_143(scene, tmp_path):
    out = tmp_path / "a.png"
    proc = subprocess.Popen([sys.executable, "-m", "lang.cli", "render", str(scene), "-o",
                             str(out), "--width", "3000", "--height", "3000", "--aa", "4",
                             "--quiet"], stderr=subprocess.PIPE, text=True)
    time.sleep(4)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert not out.exists() and _leftovers(tmp_path) == []


@needs_povray
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_povray_stopped_on_a_signal_leaves_no_process_or_folder(scene, tmp_path, sig):
    tmp = _own_tmp(tmp_path)
    proc = subprocess.Popen([sys.executable, "-m", "lang.cli", "povray", str(scene), "-o",
                             str(tmp_path / "a.png"), "--width", "2000", "--height", "1500",
                             "--aa", "2"], stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint, env=dict(os.environ, TMPDIR=str(tmp)))
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not _povray_pids(tmp):
        time.sleep(0.05)
    assert _povray_pids(tmp), "POV-Ray did not start"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    time.sleep(0.2)
    assert _povray_pids(tmp) == []
    assert os.listdir(tmp) == []  # no whitted-povray-* folder left
    assert not (tmp_path / "a.png").exists()


def _default_sigint():
    """In the child: Ctrl-C's default action, as an interactive shell gives it. A test run
    started in the background inherits SIGINT ignored, and Python then keeps it ignored
    (as it should), so whitted would never see the signal."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _own_tmp(tmp_path):
    """A temporary folder (TMPDIR) for one whitted process, so that the POV-Ray it starts
    runs in a folder of this test's: another test's POV-Ray, on the other worker, is not
    taken for it (one run signalled whitted before its POV-Ray had started)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    return tmp


def _povray_pids(tmp):
    """POV-Ray processes whose working folder is under tmp (run_povray's folder)."""
    r = subprocess.run(["pgrep", "-f", "povray \\+Iscene.pov"], capture_output=True, text=True)
    pids = []
    for pid in r.stdout.split():
        try:
            cwd = os.readlink(f"/proc/{pid}/cwd")
        except OSError:  # gone meanwhile
            continue
        if cwd.startswith(str(tmp) + os.sep):
            pids.append(pid)
    return pids


def test_povray_timeout_leaves_no_process(scene, tmp_path):
    if shutil.which("povray") is None:
        pytest.skip("POV-Ray 3.7 is not installed (apt-get install -y povray)")
    tmp = _own_tmp(tmp_path)
    r = whitted("povray", scene, "-o", tmp_path / "a.png", "--width", "2000", "--height",
                "1500", "--aa", "2", "--timeout", "1", env=dict(os.environ, TMPDIR=str(tmp)))
    assert r.returncode == 1 and "did not finish" in r.stderr
    time.sleep(0.2)
    assert _povray_pids(tmp) == [] and os.listdir(tmp) == []


def test_stats_json_is_whole_json(scene, tmp_path):
    r = whitted("render", scene, "-o", tmp_path / "a.png", "--stats-json",
                tmp_path / "s.json", "--quiet")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "s.json").read_text())["width"] == 80
