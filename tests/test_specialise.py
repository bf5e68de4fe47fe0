"""The kernel cache key covers every renderer module the kernel's code depends on, found by
following imports (no hand-kept list can miss a new module)."""

import ast
import shutil
import sys
from pathlib import Path

from renderer import specialise

RENDERER = Path(specialise.__file__).parent


def test_kernel_sources_follow_every_renderer_import():
    found = set(specialise.KERNEL_SOURCES)
    for name in found:
        for node in ast.walk(ast.parse((RENDERER / name).read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("renderer."):
                rel = node.module.split(".", 1)[1].replace(".", "/")
                if (RENDERER / rel).is_dir():
                    assert f"{rel}/__init__.py" in found, (name, node.module)
                    assert all(f"{rel}/{a.name}.py" in found for a in node.names
                               if (RENDERER / rel / f"{a.name}.py").exists()), (name, node.module)
                else:
                    assert f"{rel}.py" in found, (name, node.module)
    assert {"config.py", "intersect.py", "optics.py", "vec.py", "bvh.py", "pack.py",
            "stats.py", "patterns.py", "camera.py", "shapes/__init__.py", "shapes/sphere.py",
            "shapes/torus.py"} <= found
    assert "cli.py" not in found and "compare.py" not in found  # not the kernel's


def test_the_import_scan_finds_what_ast_finds():
    """kernel_sources scans imports as text (fast at start-up): on every renderer source it
    must find each absolute import that ast finds, with its names."""
    for path in sorted(RENDERER.rglob("*.py")):
        text = path.read_text()
        want = []
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                want.append((node.module, [a.name for a in node.names]))
            elif isinstance(node, ast.Import):
                want.extend((a.name, []) for a in node.names)
        got = list(specialise._imports(text))
        for item in want:
            assert item in got, (path.name, item)


def test_kernel_sources_list_every_file_of_the_package(tmp_path, monkeypatch):
    package = {f"kernel/{p.name}" for p in (RENDERER / "kernel").glob("*.py")}
    assert {"kernel/__init__.py", "kernel/flags.py", "kernel/traverse.py"} <= package
    assert package <= set(specialise.KERNEL_SOURCES)
    # a module added to the package is in the key without being named anywhere
    fake = tmp_path / "renderer"
    shutil.copytree(RENDERER / "kernel", fake / "kernel")
    (fake / "kernel" / "newconcern.py").write_text("X = 1\n")
    monkeypatch.setattr(specialise, "_HERE", fake)
    monkeypatch.setattr(specialise, "_PACKAGE", fake / "kernel")
    assert "kernel/newconcern.py" in specialise.kernel_sources()


def test_a_generated_kernel_is_the_whole_package_with_its_flags(tmp_path, monkeypatch):
    monkeypatch.setenv("WHITTED_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(specialise, "_loaded", {})  # not one an earlier test loaded elsewhere
    flags = {k: k in ("F_SPHERE", "F_PLANE") for k in specialise.FLAGS}
    K = specialise.kernel_module(flags)
    path = Path(K.__file__).parent
    assert path.parent == tmp_path and path.name == specialise.kernel_name(flags)
    assert {p.name for p in path.glob("*.py")} == set(specialise.package_files())
    assert K.pixels.__name__ == f"{path.name}.pixels"  # its own modules, not the template's
    flags_mod = sys.modules[f"{path.name}.flags"]
    assert flags_mod.F_SPHERE is True and flags_mod.F_CSG is False
    assert flags_mod.PYTHON_CALLS is False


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


def test_the_template_dispatch_is_generated_from_the_registry():
    """renderer/kernel/dispatch.py is dispatch_source() for every kind: after a change to
    renderer/shapes, `python -m renderer.regen` rewrites it."""
    assert (RENDERER / "kernel" / "dispatch.py").read_text() == specialise.dispatch_source()


def test_a_kernel_dispatches_over_its_own_kinds_only(tmp_path, monkeypatch):
    monkeypatch.setenv("WHITTED_CACHE_DIR", str(tmp_path))
    flags = {k: k in ("F_TORUS", "F_PLANE", "F_PHONG") for k in specialise.FLAGS}
    K = specialise.kernel_module(flags)
    text = (Path(K.__file__).parent / "dispatch.py").read_text()
    assert "torus.hits" in text and "plane.hits" in text and "sphere" not in text
    flags_mod = sys.modules[f"{K.__name__}.flags"]
    assert flags_mod.KINDS == ("plane", "torus")
    assert flags_mod.F_TORUS and flags_mod.F_PLANE and not flags_mod.F_SPHERE


def test_no_called_kernel_function_gets_a_literal_bool_or_int():
    """Numba compiles a called (not inlined) function again for every literal bool or int
    it is passed: `sample_call(..., False)` and `(..., True)` made the adaptive pass compile
    the whole trace twice (classic's adaptive kernel 28-30 s, 16-19 s with typed booleans).
    So no call in the kernel package passes a bare literal to such a function: a constant,
    a negated one, or a module constant by its upper-case name (typed as a literal too: the
    shadow pass's `SLOT_SHADOW` and `-1` compiled the all-features kernel's closest hit
    twice). A function whose inlining is a name (flags.INLINE_LARGE) may be a call."""
    decorators = ("internal", "internal_alloc", "jit", "jit_alloc")
    called, calls = set(), []
    for path in sorted((RENDERER / "kernel").glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in tree.body:
            if not isinstance(node, ast.FunctionDef):
                continue
            for d in node.decorator_list:
                name = getattr(d.func if isinstance(d, ast.Call) else d, "id", None)
                inlined = isinstance(d, ast.Call) and any(
                    k.arg == "inline" and isinstance(k.value, ast.Constant)
                    and k.value.value == "always" for k in d.keywords)
                if name in decorators and not inlined:
                    called.add(node.name)
        calls += [(path.name, n) for n in ast.walk(tree) if isinstance(n, ast.Call)
                  and isinstance(n.func, ast.Name)]
    assert {"sample_call", "push_ray", "csg_hits", "closest_hit"} <= called

    def literal(a):
        if isinstance(a, ast.UnaryOp) and isinstance(a.op, (ast.USub, ast.UAdd)):
            a = a.operand
        return (isinstance(a, ast.Constant) and isinstance(a.value, (bool, int))
                or isinstance(a, ast.Name) and a.id.isupper() and len(a.id) > 1)
    bad = [f"{name}:{n.lineno} {n.func.id}" for name, n in calls if n.func.id in called
           and any(literal(a) for a in n.args)]
    assert bad == []


def test_only_the_all_features_kernel_splits_its_largest_routines(tmp_path, monkeypatch):
    """flags.INLINE_LARGE: the all-features kernel calls its closest hit (it compiled in
    179 s with it inlined); every other kernel inlines it."""
    monkeypatch.setenv("WHITTED_CACHE_DIR", str(tmp_path))
    fewer = dict(specialise.ALL_FLAGS, F_CSG=False)
    no_torus = dict(specialise.ALL_FLAGS, F_TORUS=False)  # (a kind's flag counts too)
    for flags, inline in ((specialise.ALL_FLAGS, "never"), (fewer, "always"),
                          (no_torus, "always")):
        K = specialise.kernel_module(flags)
        assert sys.modules[f"{K.__name__}.flags"].INLINE_LARGE == inline
