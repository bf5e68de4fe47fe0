"""`whitted watch`: renders again when the scene or a file it includes changes, prints errors
and goes on, writes every image whole, and stops cleanly on SIGTERM."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from renderer.image import load_image
from renderer.watch import watched_files

SCENE = """settings { image 80 60 }
camera { location <0, 1, -4> look_at <0, 0.5, 0> angle 40 }
light point { location <-3, 5, -4> }
include "mat.scene"
plane { normal y offset 0 material { pigment rgb 0.6 } }
sphere { center <0, 0.7, 0> radius 0.7 material m }
"""
MATERIAL = "material m { pigment rgb <0.9, 0.3, 0.2> finish { phong 0.5 } }\n"


def _wait_for(pred, timeout=300):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return False


def test_watched_files_follow_includes_even_when_the_scene_fails(tmp_path):
    (tmp_path / "s.scene").write_text('include "a.scene"\nsphere { radius }\n')
    (tmp_path / "a.scene").write_text('include "sub/b.scene"\n')
    files = watched_files(tmp_path / "s.scene")
    assert files == {(tmp_path / n).resolve() for n in ("s.scene", "a.scene", "sub/b.scene")}


def test_watch_renders_again_on_every_change_and_survives_errors(tmp_path):
    scene, mat, out = tmp_path / "w.scene", tmp_path / "mat.scene", tmp_path / "out.png"
    scene.write_text(SCENE)
    mat.write_text(MATERIAL)
    proc = subprocess.Popen([sys.executable, "-m", "lang.cli", "watch", str(scene), "-o",
                             str(out)], stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for(out.exists), "no first image"
        first, _ = load_image(out)
        stamp = out.stat().st_mtime_ns
        mat.write_text(MATERIAL.replace("0.9, 0.3, 0.2", "0.2, 0.3, 0.9"))  # an include
        assert _wait_for(lambda: out.stat().st_mtime_ns != stamp, 60), "no re-render"
        second, _ = load_image(out)
        assert not np.array_equal(first, second)
        stamp = out.stat().st_mtime_ns
        scene.write_text(SCENE + "sphere { radius }\n")  # an error: reported, watch goes on
        time.sleep(1.0)
        assert proc.poll() is None and out.stat().st_mtime_ns == stamp
        scene.write_text(SCENE)
        assert _wait_for(lambda: out.stat().st_mtime_ns != stamp, 60), "no recovery"
        assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert "w.scene:7:17:" in err and "Traceback" not in err
    assert err.count("wrote") >= 3


def test_a_save_made_during_a_render_renders_again(tmp_path, monkeypatch):
    """The files' state is taken before a render reads them: a save that lands while the
    render runs (CI once lost one between the image's write and the next poll) is not
    absorbed into the state the watch compares with."""
    import argparse

    import renderer.watch as watch

    scene = tmp_path / "w.scene"
    scene.write_text(SCENE)
    (tmp_path / "mat.scene").write_text(MATERIAL)
    calls = []

    class Done(Exception):
        pass

    def fake_render(args, t0=None):
        calls.append(t0)
        if len(calls) == 1:  # the editor saves while the first render runs
            (tmp_path / "mat.scene").write_text(MATERIAL.replace("0.5", "0.7"))
            return None
        raise Done

    polls = []

    def sleep(s):  # the watch would wait for a change forever: fail after 1000 polls
        polls.append(s)
        assert len(polls) < 1000, "the save made during the render was not seen"

    monkeypatch.setattr(watch, "_render", fake_render)
    monkeypatch.setattr(watch.time, "sleep", sleep)
    monkeypatch.setattr("renderer.cli.validate_render_args", lambda args: None)
    with pytest.raises(Done):
        watch.run(argparse.Namespace(file=str(scene)))
    assert len(calls) == 2
