"""Hostile input to `whitted check`: each case once gave a traceback, a wrong position, a hang or
a flood of output; now each is a SceneError (`file:line:col: message`, the line, a caret) or is
accepted, quickly, and never a Python traceback."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest

import lang
from lang import SceneError
from lang._parser import MAX_NESTING
from lang.build import MAX_ERRORS, MAX_EXPANDED_PRIMITIVES, MAX_INCLUDES
from lang.errors import EXCERPT_WIDTH, MAX_ERRORS_SHOWN

SPHERE = "sphere { center 0 radius 1 }\n"


def check(path, timeout=60):
    """`whitted check PATH` in a fresh process: (exit code, stdout, stderr, seconds)."""
    start = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "lang.cli", "check", str(path)],
                       capture_output=True, text=True, timeout=timeout)
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    return r.returncode, r.stdout, r.stderr, time.monotonic() - start


def refused(path, timeout=60) -> str:
    code, out, err, _ = check(path, timeout)
    assert code == 1 and out == "", (code, out, err[-2000:])
    return err


def first_error(source: str, filename: str = "t.scene"):
    with pytest.raises(SceneError) as info:
        lang.parse_text(source, filename)
    return info.value.first


# ------------------------------------------------------------------ 1, 2: include paths
def test_a_million_character_include_path_is_an_error_at_the_include(tmp_path):
    path = tmp_path / "long.scene"
    path.write_text('sphere { center 0 radius 1 }\ninclude "' + "a" * 10**6 + '"\n')
    err = refused(path)
    head = err.splitlines()[0]
    assert head.startswith(f"{path}:2:1: include file 'aaaa")
    assert head.endswith("' cannot be opened: file name too long")
    assert len(err) < 1000  # the path is clipped in the message and in the excerpt


def test_a_nul_in_an_include_path_is_an_error_at_the_include(tmp_path):
    path = tmp_path / "nul.scene"
    path.write_text('include "a\0b.scene"\n')
    err = refused(path)
    assert err.splitlines() == [f"{path}:1:1: include path contains a NUL character",
                                '  include "a?b.scene"', "  ^"]


def test_nul_and_overlong_names_of_mesh_and_image_files_are_errors():
    long = "b" * 10**5
    d = first_error(f'mesh {{ file "{long}.obj" }}')
    assert d.message.startswith("mesh file 'bbbb") and d.message.endswith(
        "' cannot be opened: file name too long")
    d = first_error('sphere { center 0 radius 1 pigment image_map { file "a\0b.png" } }')
    assert d.message == ("image file 'a\\x00b.png' not found: its name contains a NUL "
                         "character")


# ------------------------------------------------------------------ 3: long include chains
def _chain(folder, n, last=SPHERE):
    folder.mkdir()
    for i in range(n):
        text = f'include "f{i + 1}.scene"\n' if i < n - 1 else last
        (folder / f"f{i}.scene").write_text(text)
    return folder / "f0.scene"


def test_a_chain_of_500_includes_is_checked_without_recursion(tmp_path):
    code, out, err, _ = check(_chain(tmp_path / "chain", 500))
    assert code == 0, err[-2000:]
    assert "objects    1 (1 sphere)" in out


def test_an_error_at_the_end_of_a_long_include_chain_names_its_file(tmp_path):
    first = _chain(tmp_path / "chain", 500, last="sphere { center 0 radius -1 }\n")
    err = refused(first)
    last = tmp_path / "chain" / "f499.scene"
    assert err.splitlines()[0] == f"{last}:1:26: 'radius' must be > 0, got -1"


def test_more_includes_than_the_limit_is_a_clear_error(tmp_path):
    first = _chain(tmp_path / "chain", MAX_INCLUDES + 2)
    with pytest.raises(SceneError) as info:
        lang.parse_file(first)
    d = info.value.first
    assert d.message == (f"more than {MAX_INCLUDES} includes (counting a file included again "
                         "each time): is a file included over and over?")
    assert (d.pos.line, d.pos.col) == (1, 1)
    assert d.pos.file.endswith(f"f{MAX_INCLUDES}.scene")


# ------------------------------------------------------------------ 4: huge matrices
def test_a_matrix_of_1e103_is_an_error_at_the_matrix(tmp_path):
    path = tmp_path / "m.scene"
    path.write_text("sphere { center 0 radius 1 matrix <" + ", ".join(["1e103"] * 12) + "> }\n")
    err = refused(path)
    assert err.splitlines()[0] == f"{path}:1:35: 'matrix' is singular: it cannot be inverted"


def test_an_invertible_but_huge_matrix_is_an_error_at_the_matrix():
    d = first_error("sphere { center 0 radius 1 matrix <1e103, 0, 0, 0, 1e103, 0, "
                    "0, 0, 1e103, 0, 0, 0> }")
    assert (d.pos.line, d.pos.col) == (1, 28)
    assert d.message == ("'matrix' makes the combined transform too large: it stretches some "
                         "direction by a factor of about 1e103, beyond the limit 1e100")


def test_a_moderately_large_matrix_is_still_fine():
    lang.parse_text("sphere { center 0 radius 1 matrix <1e30, 0, 0, 0, 1e30, 0, "
                    "0, 0, 1e30, 1e40, 0, 0> }", "t.scene")


# ------------------------------------------------------------------ 5, 6: encodings
def test_a_byte_order_mark_is_skipped(tmp_path):
    good = tmp_path / "bom.scene"
    good.write_bytes(b"\xef\xbb\xbf" + SPHERE.encode())
    code, out, err, _ = check(good)
    assert code == 0, err
    bad = tmp_path / "bombad.scene"
    bad.write_bytes(b"\xef\xbb\xbfsphere { center 0 raduis 1 }\n")
    err = refused(bad)
    assert err.splitlines() == [
        f"{bad}:1:19: unknown parameter 'raduis' in sphere; did you mean 'radius'?",
        "  sphere { center 0 raduis 1 }",
        "                    ^"]


def test_a_byte_order_mark_in_text_is_skipped_too():
    d = first_error("\ufeffsphere { center 0 radius -1 }")
    assert (d.pos.line, d.pos.col, d.source_line) == (1, 26, "sphere { center 0 radius -1 }")


def test_invalid_utf8_is_reported_at_the_bad_byte(tmp_path):
    path = tmp_path / "latin1.scene"
    path.write_bytes(SPHERE.encode() + "let a = 1 // café\n".encode("latin-1"))
    err = refused(path)
    lines = err.splitlines()
    assert lines[0] == (f"{path}:2:17: file is not valid UTF-8: byte 0xe9 here (invalid "
                        "continuation byte); scene files are UTF-8 text")
    assert lines[2] == "  " + " " * 16 + "^"


def test_invalid_utf8_in_an_included_file_is_reported_in_that_file(tmp_path):
    (tmp_path / "lib.scene").write_bytes(b"// \xff\n")
    main = tmp_path / "main.scene"
    main.write_text('include "lib.scene"\n')
    with pytest.raises(SceneError) as info:
        lang.parse_file(main)
    d = info.value.first
    assert (d.pos.file, d.pos.line, d.pos.col) == (str(tmp_path / "lib.scene"), 1, 4)
    assert d.message.startswith("file is not valid UTF-8: byte 0xff here")


# ------------------------------------------------------------------ 7: what is included
def test_including_a_folder_says_it_is_a_folder(tmp_path):
    (tmp_path / "lib.scene").mkdir()
    path = tmp_path / "main.scene"
    path.write_text('include "lib.scene"\n')
    assert refused(path).splitlines()[0] == f"{path}:1:1: include file 'lib.scene' is a folder"


def test_including_dev_zero_is_refused_without_reading_it(tmp_path):
    path = tmp_path / "main.scene"
    path.write_text('include "/dev/zero"\n')
    code, out, err, seconds = check(path, timeout=30)
    assert code == 1 and seconds < 20
    assert err.splitlines()[0] == (f"{path}:1:1: include file '/dev/zero' is not a regular "
                                   "file (a device, pipe or socket)")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_including_a_named_pipe_does_not_wait_for_a_writer(tmp_path):
    os.mkfifo(tmp_path / "pipe.scene")
    path = tmp_path / "main.scene"
    path.write_text('include "pipe.scene"\n')
    err = refused(path, timeout=30)
    assert "include file 'pipe.scene' is not a regular file" in err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_the_file_named_on_the_command_line_may_be_a_pipe(tmp_path):
    """As in `whitted check <(generate-scene)`; only includes must be regular files."""
    import threading
    pipe = tmp_path / "generated.scene"
    os.mkfifo(pipe)
    writer = threading.Thread(target=lambda: pipe.write_text(SPHERE))
    writer.start()
    try:
        assert len(lang.parse_file(pipe).objects) == 1
    finally:
        writer.join(10)


def test_checking_a_folder_or_a_device_says_what_it_is(tmp_path):
    assert refused(tmp_path).splitlines()[0] == f"{tmp_path}:0:0: file is a folder"
    assert refused("/dev/zero", timeout=30).splitlines()[0] == (
        "/dev/zero:0:0: file is not a regular file (a device, pipe or socket)")


# ------------------------------------------------------------------ 8: long lines
def test_an_error_on_a_megabyte_line_prints_a_clipped_excerpt(tmp_path):
    path = tmp_path / "wide.scene"
    path.write_text("sphere { center 0 " + " " * 600_000 + "raduis 1" + " " * 600_000 + "}\n")
    err = refused(path)
    assert len(err) < 1000
    head, line, caret = err.splitlines()
    assert head.endswith(":1:600019: unknown parameter 'raduis' in sphere; did you mean "
                         "'radius'?")
    assert line.startswith("  ...") and line.endswith("...")
    assert len(line) <= 2 + EXCERPT_WIDTH + 6
    at = caret.index("^")
    assert line[at:at + 6] == "raduis"


def test_an_error_at_the_end_of_a_long_line_keeps_its_caret():
    d = first_error("let a = 1 /* " + "x" * 5000 + " */ $")
    head, line, caret = str(SceneError([d])).splitlines()
    at = caret.index("^")
    assert line[at] == "$" and line.startswith("  ...") and not line.endswith("...")


def test_control_characters_in_an_excerpt_are_not_sent_to_the_terminal():
    d = first_error("// \x1b[2J\x07\nsphere { center 0 radius -1 } // \x1b[31m red")
    text = str(SceneError([d]))
    assert "\x1b" not in text and "\x07" not in text
    head, line, caret = text.splitlines()
    assert line[caret.index("^")] == "-"


def test_form_feeds_do_not_shift_the_excerpt_line():
    d = first_error("// page\x0c one\nsphere { center 0 radius -1 }")
    assert d.pos.line == 2 and d.source_line == "sphere { center 0 radius -1 }"


# ------------------------------------------------------------------ 9: tiny transforms
def test_check_refuses_the_tiny_scale_that_render_refuses(tmp_path):
    path = tmp_path / "tiny.scene"
    path.write_text("sphere { center 0 radius 1 scale 1e-110 }\n")
    err = refused(path)
    assert err.splitlines() == [
        f"{path}:1:28: 'scale' makes the combined transform singular: it shrinks some "
        "direction by a factor of about 1e-110, below the limit 1e-100, so the renderer "
        "cannot invert it",
        "  sphere { center 0 radius 1 scale 1e-110 }",
        "                             ^"]


@pytest.mark.parametrize("source,line,col", [
    # two scales that are each fine combine into one that is not: the second is blamed
    ("sphere { center 0 radius 1 scale 1e-60 scale 1e-60 }", 1, 40),
    # an object's transforms combine with those inside it
    ("union { sphere { center 0 radius 1 scale 1e-60 }\n  scale 1e-60 }", 2, 3),
    # and a use's with the named object's
    ("object a = sphere { center 0 radius 1 scale 1e-60 }\nuse a { scale 1e-60 }", 2, 9),
    # the renderer places a cylinder in a frame scaled by its radius
    ("cylinder { base 0 cap y radius 1e-60 scale 1e-60 }", 1, 38),
    # pattern transforms are inverted too
    ("sphere { center 0 radius 1 pigment checker { rgb 1, rgb 0 scale 1e-110 } }", 1, 59),
])
def test_combined_transforms_are_refused_at_the_transform_that_crosses(source, line, col):
    d = first_error(source)
    assert (d.pos.line, d.pos.col) == (line, col), d
    assert "makes the combined transform singular" in d.message


def test_a_thin_cylinder_is_refused_at_the_object():
    d = first_error("cylinder { base 0 cap y radius 1e-110 }")
    assert (d.pos.line, d.pos.col) == (1, 1)
    assert d.message.startswith("cylinder is too thin to render: its radius or length is "
                                "about 1e-110")


def test_huge_combined_transforms_are_refused():
    d = first_error("sphere { center 0 radius 1 scale 1e60 scale 1e60 }")
    assert d.pos.col == 39 and "makes the combined transform too large" in d.message
    d = first_error("sphere { center 0 radius 1 translate 1e60 scale 1e60 }")
    assert d.pos.col == 43 and "move points by about 1e120" in d.message


def test_what_check_accepts_near_the_limit_render_packs_and_what_it_refuses_render_refuses():
    """One rule: the builder's limit is stricter than the renderer's determinant test."""
    import dataclasses

    from lang import ir
    from renderer.pack import pack
    scene = lang.parse_text(
        "sphere { center 0 radius 1 scale 1e-99 }\n"
        "cylinder { base 0 cap y radius 1e-50 scale 1e-49 }\n"
        "union { sphere { center 0 radius 1 scale 1e-49 } scale 1e-49 }\n", "t.scene")
    pack(scene, 8, 6)
    tiny = dataclasses.replace(scene.objects[0], transforms=(ir.Scale((1e-110,) * 3),))
    with pytest.raises(SceneError, match="singular transform"):
        pack(dataclasses.replace(scene, objects=(tiny,)), 8, 6)


# ------------------------------------------------------------------ 10: nesting
def _unions(n: int) -> str:
    return "union { " * n + "sphere { center <0, 0, 0> radius 1 }" + " }" * n


def test_a_sphere_inside_99_unions_is_100_levels_and_allowed():
    lang.parse_text(_unions(MAX_NESTING - 1), "t.scene")


def test_a_sphere_inside_100_unions_is_101_levels_and_refused():
    d = first_error(_unions(MAX_NESTING))
    assert d.message == "nesting deeper than 100 levels"
    assert d.pos.col == len("union { ") * MAX_NESTING + len("sphere ") + 1


def test_fmt_of_a_pigment_nested_to_the_limit_still_parses():
    """A fuzz finding: `fmt` wrapped an object's material in `material { }`, one level past
    the limit for a pigment nested 99 deep in a sphere, so its output no longer parsed."""
    from lang.fmt import format_scene
    p = "checker { rgb 1, rgb 0 }"
    for _ in range(MAX_NESTING - 2):
        p = f"checker {{ pigment {p}, rgb 0 }}"
    scene = lang.parse_text("sphere { center 0 radius 1 pigment " + p + " }", "t.scene")
    assert lang.parse_text(format_scene(scene), "f.scene").objects == scene.objects


def test_100_nested_parentheses_are_allowed_and_101_refused():
    lang.parse_text("let a = " + "(" * 100 + "1" + ")" * 100, "t.scene")
    d = first_error("let a = " + "(" * 101 + "1" + ")" * 101)
    assert (d.message, d.pos.col) == ("nesting deeper than 100 levels", 9 + 100)


def test_brackets_inside_comments_do_not_hide_deep_nesting():
    d = first_error("// " + "}" * 10000 + "\n" + _unions(10000))
    assert (d.message, d.pos.line) == ("nesting deeper than 100 levels", 2)


def _use_chain(n: int) -> str:
    lines = ["object a1 = sphere { center 0 radius 1 }"]
    lines += [f"object a{i} = union {{ use a{i - 1} }}" for i in range(2, n + 1)]
    return "\n".join(lines + [f"use a{n}"])


def test_objects_100_deep_through_use_are_allowed_and_101_refused(tmp_path):
    lang.parse_text(_use_chain(MAX_NESTING), "t.scene")
    d = first_error(_use_chain(MAX_NESTING + 1))
    assert (d.pos.line, d.pos.col) == (MAX_NESTING + 1, 23)
    assert d.message == ("nesting deeper than 100 levels once every 'use' is expanded: "
                         "objects 101 levels deep here")
    path = tmp_path / "chain.scene"
    path.write_text(_use_chain(1200))  # was a RecursionError in `check`'s summary
    assert "nesting deeper than 100 levels" in refused(path)


# ------------------------------------------------------------------ 11: repeated includes
def _diamond(folder, levels: int, leaf: str):
    """f0 includes f1 twice, f1 includes f2 twice, ...: the leaf runs 2**levels times."""
    folder.mkdir()
    for i in range(levels):
        (folder / f"f{i}.scene").write_text(f'include "f{i + 1}.scene"\n' * 2)
    (folder / f"f{levels}.scene").write_text(leaf)
    return folder / "f0.scene"


@pytest.mark.parametrize("leaf", ["let v = 1\n", SPHERE, "// nothing\n"])
def test_a_file_included_exponentially_often_stops_within_seconds(tmp_path, leaf):
    err = refused(_diamond(tmp_path / "d", 25, leaf), timeout=60)
    lines = err.splitlines()
    assert lines[-3].endswith(f"more than {MAX_INCLUDES} includes (counting a file included "
                              "again each time): is a file included over and over?")
    if leaf.startswith("let"):  # defined again by the same statement: reported once
        assert lines[0].endswith(": 'v' is defined twice by this same line: 'f25.scene' is "
                                 "included more than once")
        assert len(lines) == 6


def test_a_file_included_many_times_is_parsed_once_whole(tmp_path, monkeypatch):
    """Each file is streamed the first time it runs (as the main file is) and parsed whole
    once when it runs again, however many times it is included: 2 ** 8 runs of the last
    file, 2 parses."""
    import lang.build
    calls = {"parse_syntax": [], "stream_syntax": []}
    for parse in calls:
        real = getattr(lang.build, parse)
        monkeypatch.setattr(lang.build, parse, lambda text, name, *rest, real=real,
                            log=calls[parse]: log.append(name) or real(text, name, *rest))
    scene = lang.parse_file(_diamond(tmp_path / "d", 8, SPHERE))
    assert len(scene.objects) == 2 ** 8  # including a file again still places its objects
    streamed, whole = calls["stream_syntax"], calls["parse_syntax"]
    assert len(streamed) == 9 and len(set(streamed)) == 9  # the main file and f0..f7
    assert len(whole) == len(set(whole)) == 8  # each included file, run again


def test_errors_are_capped_with_a_count_of_the_rest():
    with pytest.raises(SceneError) as info:
        lang.parse_text("sphere { center 0 radius -1 }\n" * (MAX_ERRORS + 500), "t.scene")
    e = info.value
    assert len(e.diagnostics) == MAX_ERRORS and e.stopped
    lines = str(e).splitlines()
    assert len(lines) == 3 * MAX_ERRORS_SHOWN + 1
    assert lines[-1] == (f"... and {MAX_ERRORS - MAX_ERRORS_SHOWN} more errors "
                         "(checking stopped there)")


def test_a_few_errors_more_than_shown_are_counted_exactly():
    with pytest.raises(SceneError) as info:
        lang.parse_text("sphere { center 0 radius -1 }\n" * (MAX_ERRORS_SHOWN + 7), "t.scene")
    assert str(info.value).splitlines()[-1] == "... and 7 more errors"


# ------------------------------------------------------------------ 12: exponential use
def _doubling(levels: int, placed: int = 1) -> str:
    lines = ["object a0 = sphere { center 0 radius 1 }"]
    lines += [f"object a{i} = union {{ use a{i - 1} use a{i - 1} }}" for i in range(1, levels + 1)]
    return "\n".join(lines + [f"use a{levels}"] * placed) + "\n"


def test_a_use_that_doubles_30_times_is_refused_within_seconds(tmp_path):
    path = tmp_path / "use30.scene"
    path.write_text(_doubling(30))
    start = time.monotonic()
    err = refused(path, timeout=60)
    assert time.monotonic() - start < 20
    level = next(n for n in range(40) if 2 ** n > MAX_EXPANDED_PRIMITIVES)
    assert err.splitlines() == [
        f"{path}:{level + 1}:30: too many primitives: this brings union to {2 ** level:,} "
        f"once every 'use' is expanded, more than the limit of {MAX_EXPANDED_PRIMITIVES:,}",
        f"  object a{level} = union {{ use a{level - 1} use a{level - 1} }}",
        "  " + " " * 29 + "^"]


def test_a_use_that_doubles_10_times_still_works(tmp_path):
    path = tmp_path / "use10.scene"
    path.write_text(_doubling(10))
    code, out, err, _ = check(path)
    assert code == 0, err
    assert "objects    2047 (1024 sphere, 1023 union)" in out


def test_the_whole_scene_is_limited_too():
    level = next(n for n in range(40) if 2 ** (n + 1) > MAX_EXPANDED_PRIMITIVES)
    d = first_error(_doubling(level, placed=2))
    assert (d.pos.line, d.pos.col) == (level + 3, 1)
    assert d.message == (f"too many primitives: this brings the scene to {2 ** (level + 1):,} "
                         "once every 'use' is expanded, more than the limit of "
                         f"{MAX_EXPANDED_PRIMITIVES:,}")


def test_a_number_of_100000_digits_gets_a_short_message():
    """Found by bench/fuzz.py: the message quoted every digit (100,177 characters)."""
    with pytest.raises(lang.SceneError) as e:
        lang.parse_text("let n = " + "7" * 100_000 + "\n", "t.scene")
    first = str(e.value).splitlines()[0]
    assert first.startswith("t.scene:1:9: number out of range: 777") and len(first) < 200


def test_a_nul_in_the_token_before_an_error_is_escaped():
    """Found by bench/fuzz.py: `include"\\0"(` printed a raw NUL in the message."""
    with pytest.raises(lang.SceneError) as e:
        lang.parse_text('include"\0"(', "t.scene")
    assert "\0" not in str(e.value) and "\\x00" in str(e.value)


@pytest.mark.parametrize("location, point_at, unit", [
    ("<0, 0, 0>", "<1e308, 0, 0>", (1.0, 0.0, 0.0)),          # a length that overflows
    ("<-1e308, 0, 0>", "<1e308, 0, 0>", (1.0, 0.0, 0.0)),     # a difference that does
    ("<0, 0, 0>", "<1e-300, 1e-300, 0>", (0.5 ** 0.5, 0.5 ** 0.5, 0.0)),  # one that underflows
])
def test_a_spot_light_aimed_far_or_near_keeps_its_direction(location, point_at, unit):
    """A fuzz finding: `point_at <1e308, 0, 0>` packed a zero direction."""
    from renderer import pack as P
    scene = lang.parse_text(f"camera {{ location <0, 0, -5> look_at 0 }}\n"
                            f"light spot {{ location {location} point_at {point_at} }}\n"
                            "sphere { center 0 radius 1 }\n", "t.scene")
    d = P.pack(scene, 8, 6).light_f[0, P.LF_DIR:P.LF_DIR + 3]
    assert np.allclose(d, unit, rtol=1e-15, atol=0)


def test_objects_the_quick_limit_test_passes_are_within_the_limits():
    """`_plainly_within` (check_extent's shortcut) passes only objects the scan of their
    transforms would pass too: random transforms at the edges of its bounds, in any order,
    never cross a limit (the scan is run on each to be sure)."""
    import random

    from lang import build as B
    from lang.ir import Cylinder, Pos, Rotate, Scale, Translate
    rng = random.Random(7)
    edge = [B._PLAIN, 1.0 / B._PLAIN, -B._PLAIN, -1.0 / B._PLAIN, 1.0, 0.5]
    builder = B._Builder("t.scene")
    passed = 0
    for _ in range(3000):
        ts = []
        for _ in range(rng.randrange(0, 9)):
            kind = rng.randrange(3)
            v = tuple(rng.choice(edge) for _ in range(3))
            ts.append((Translate, Scale, Rotate)[kind](v, pos=Pos("t.scene", 1, 1)))
        r = rng.choice([1.0, B._PLAIN, 1.0 / B._PLAIN, 1e-16, 1e16])
        shape = Cylinder((0.0, 0.0, 0.0), (0.0, rng.choice([1.0, B._PLAIN]), 0.0), r, False,
                         pos=Pos("t.scene", 1, 1))
        inner = builder.extent(shape)
        if B._plainly_within(tuple(ts), inner):
            passed += 1
            lo, hi, move = builder.scan_transforms(tuple(ts), inner, check=False)
            assert lo >= B.LOG_MIN_SCALE and hi <= B.LOG_MAX_SCALE and move <= B.LOG_MAX_SCALE
            for k in range(1, len(ts)):  # every prefix (the scan checks each) too
                lo, hi, move = builder.scan_transforms(tuple(ts[:k]), inner, check=False)
                assert lo >= B.LOG_MIN_SCALE and hi <= B.LOG_MAX_SCALE
                assert move <= B.LOG_MAX_SCALE
    assert 300 < passed < 3000
