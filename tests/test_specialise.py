"""The kernel cache key covers every renderer module the kernel's code depends on, found by
following imports (no hand-kept list can miss a new module)."""

import ast
from pathlib import Path

from renderer import specialise

RENDERER = Path(specialise.__file__).parent


def test_kernel_sources_follow_every_renderer_import():
    found = set(specialise.KERNEL_SOURCES)
    for name in found:
        for node in ast.walk(ast.parse((RENDERER / name).read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("renderer."):
                assert node.module.split(".", 1)[1] + ".py" in found, (name, node.module)
    assert {"kernel.py", "config.py", "intersect.py", "optics.py", "vec.py", "bvh.py",
            "pack.py", "stats.py"} <= found
    assert "cli.py" not in found and "compare.py" not in found  # not the kernel's


def test_the_kernel_key_changes_with_any_source(monkeypatch):
    before = specialise._sources_digest()
    specialise._sources_digest.cache_clear()  # it is computed once per process
    monkeypatch.setattr(specialise, "_sources_digest",
                        specialise._sources_digest.__wrapped__)
    real = Path.read_bytes

    def edited(self):
        data = real(self)
        return data + b"\n# edited" if self.name == "vec.py" else data
    monkeypatch.setattr(Path, "read_bytes", edited)
    assert specialise._sources_digest() != before


def test_a_slow_compile_says_so_on_a_terminal(capsys):
    import time
    from renderer.render import COMPILE_NOTE_AFTER_S, _CompileNote
    note = _CompileNote(["sphere", "plane"], True)
    time.sleep(COMPILE_NOTE_AFTER_S + 0.6)
    note.close()
    err = capsys.readouterr().err
    assert "compiling kernel: sphere, plane (first use)" in err and err.endswith("\n")
    quick = _CompileNote(["sphere"], True)
    quick.close()  # a kernel loaded from the cache: nothing shown
    assert capsys.readouterr().err == ""


def test_stats_say_whether_the_kernel_was_compiled_or_loaded(tmp_path):
    import json
    import subprocess
    import sys
    scene = tmp_path / "s.scene"
    scene.write_text('settings { image 40 30 }\ncamera { location <0, 1, -4> look_at 0 }\n'
                     'light point { location <-3, 5, -4> }\n'
                     'plane { normal y offset 0 material { pigment rgb 0.6 } }\n')
    runs = []
    for k in range(2):
        r = subprocess.run([sys.executable, "-m", "lang.cli", "render", str(scene), "-o",
                            str(tmp_path / "a.png"), "--stats-json", str(tmp_path / "s.json"),
                            "--quiet"], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        runs.append(json.loads((tmp_path / "s.json").read_text()))
    assert runs[1]["kernel_compiled"] is False and runs[1]["kernel"] == runs[0]["kernel"]
