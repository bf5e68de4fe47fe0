"""whitted's scene language: `.scene` text -> validated, frozen IR (lang.ir)."""



def __getattr__(name):
    # Loaded on first use, so that `import lang.cli` (the console script) costs no numpy:
    # a render a warm server serves (lang/warm.py) needs none in the asking process.
    if name in ("Diagnostic", "SceneError"):
        import lang.errors
        return getattr(lang.errors, name)
    raise AttributeError(f"module 'lang' has no attribute {name!r}")


def parse_text(text: str, filename: str = "<string>"):
    """Parse and validate scene text; raise SceneError on any problem."""
    from lang.build import build_scene
    return build_scene(text, filename)


def parse_file(path):
    """Parse and validate a `.scene` file (includes resolved relative to it)."""
    from lang.build import build_file
    return build_file(path)


__all__ = ["Diagnostic", "SceneError", "parse_file", "parse_text"]
