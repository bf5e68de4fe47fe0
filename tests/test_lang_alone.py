"""The language half stands alone: `lang` imports neither `renderer` nor Numba, so `whitted
check`, `ir`, `fmt` and `pov` run where Numba cannot be imported at all."""

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.scene"))


def test_no_lang_module_imports_the_renderer_or_numba():
    for path in sorted((ROOT / "lang").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                top = name.split(".")[0]
                assert top not in ("renderer", "numba", "llvmlite"), \
                    f"{path.name}:{node.lineno} imports {name}"


@pytest.mark.parametrize("command", ["check", "ir", "fmt", "pov"])
def test_language_commands_run_with_numba_unimportable(command, tmp_path):
    code = f"""
        import sys
        for blocked in ("numba", "llvmlite", "renderer"):
            sys.modules[blocked] = None  # any import of them now fails
        from lang.cli import main
        codes = []
        for path in {[str(p) for p in EXAMPLES]!r}:
            extra = ["-o", {str(tmp_path / "x.pov")!r}] if {command!r} == "pov" else []
            codes.append(main([{command!r}, path, *extra]))
        print("codes", codes)
        assert not any(m in sys.modules and sys.modules[m] is not None
                       for m in ("numba", "renderer")), "loaded"
        sys.exit(max(codes))
    """
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr
