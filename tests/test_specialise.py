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
    real = Path.read_bytes

    def edited(self):
        data = real(self)
        return data + b"\n# edited" if self.name == "vec.py" else data
    monkeypatch.setattr(Path, "read_bytes", edited)
    assert specialise._sources_digest() != before
