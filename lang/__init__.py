"""whitted's scene language: `.scene` text -> validated, frozen IR (lang.ir)."""

from lang.errors import Diagnostic, SceneError


def parse_text(text: str, filename: str = "<string>"):
    """Parse and validate scene text; raise SceneError on any problem."""
    from lang.build import build_scene
    return build_scene(text, filename)


def parse_file(path):
    """Parse and validate a `.scene` file (includes resolved relative to it)."""
    from lang.build import build_file
    return build_file(path)


__all__ = ["Diagnostic", "SceneError", "parse_file", "parse_text"]
