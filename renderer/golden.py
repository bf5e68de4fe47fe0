"""Golden regression tests for a folder of scenes: our render against our stored golden
(tight), POV-Ray's render against its stored golden (notices a POV-Ray upgrade), and ours
against POV-Ray's (perceptual, renderer.compare). A driver above lang and renderer.

Beside `NAME.scene` live `NAME.ours.exr` and `NAME.povray.exr` (half float, linear). On a
failure, ours, the reference, a dE00 heat map, a FLIP map and the statistics go into an
artefacts folder with an offline HTML report.
"""

from __future__ import annotations

import html
import json
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

# Our render against our golden, OpenImageIO's idiff rule: a pixel differs when a channel is
# more than GOLDEN_WARN away; fail when more than GOLDEN_SHARE of pixels differ, or any
# channel is more than GOLDEN_FAIL away. Float rounding across machines stays far below.
GOLDEN_WARN = 0.004
GOLDEN_SHARE = 0.0002
GOLDEN_FAIL = 0.012

# A scene may loosen the POV-Ray comparison with a comment naming the physical reason:
#   // compare: max_p99=4 max_over=1.0 -- reason
_LIMIT_LINE = re.compile(r"^\s*//\s*compare:(?P<rest>.*)$", re.M)
_WITH_REASON = re.compile(r"^\s*(?P<pairs>[^-]*?)\s*--\s*(?P<why>\S.*)$")
_LIMIT_KEYS = {"max_mean": "max_mean", "max_p99": "max_p99", "max_over": "max_share_over_2_3",
               "max_shift": "max_shift", "max_dl": "max_abs_mean_dl",
               "max_masked": "max_masked_fraction"}


@dataclass
class Case:
    name: str
    scene: Path
    ours: Path
    povray: Path


@dataclass
class CaseResult:
    name: str
    passed: bool = True
    notes: list[str] = field(default_factory=list)
    golden: dict | None = None
    povray_golden: dict | None = None
    versus_povray: dict | None = None
    artefacts: dict[str, str] = field(default_factory=dict)

    def fail(self, message: str) -> None:
        self.passed = False
        self.notes.append(message)


def discover(scene_dir, golden_dir=None, prefix: str = "") -> list[Case]:
    """The cases of a folder: each `NAME.scene` that places objects, with its goldens
    `PREFIX + NAME.ours.exr` and `PREFIX + NAME.povray.exr` in `golden_dir` (default: beside
    the scenes). The examples' goldens are `goldens/example-NAME.*`."""
    scene_dir = Path(scene_dir)
    golden_dir = Path(golden_dir) if golden_dir else scene_dir
    cases = []
    import lang
    from lang.errors import SceneError
    for path in sorted(scene_dir.glob("*.scene")):
        try:
            if not lang.parse_file(path).objects:
                continue  # a file of shared definitions for others to include
        except SceneError:
            pass  # kept, so that the check reports the error
        name = prefix + path.stem
        cases.append(Case(name, path, golden_dir / f"{name}.ours.exr",
                          golden_dir / f"{name}.povray.exr"))
    return cases


def scene_limits(text: str):
    """The comparison limits for a scene, with any loosening its comments declare."""
    from renderer.compare import Limits
    limits = Limits()
    for line in _LIMIT_LINE.finditer(text):
        m = _WITH_REASON.match(line.group("rest"))
        if m is None:
            raise ValueError("a loosened compare limit must name its physical reason: "
                             "// compare: max_p99=4 -- reason")
        for pair in m.group("pairs").split():
            key, _, value = pair.partition("=")
            if key not in _LIMIT_KEYS:
                raise ValueError(f"unknown compare limit {key!r}; known: {', '.join(_LIMIT_KEYS)}")
            limits = replace(limits, **{_LIMIT_KEYS[key]: float(value)})
    return limits


def golden_difference(reference: np.ndarray, test: np.ndarray) -> dict:
    """idiff-style statistics of two linear images of the same size."""
    if reference.shape != test.shape:
        return {"passed": False, "reason": f"size {test.shape[1]}x{test.shape[0]} differs "
                f"from the golden's {reference.shape[1]}x{reference.shape[0]}"}
    diff = np.abs(np.nan_to_num(reference.astype(np.float64), nan=np.inf)
                  - np.nan_to_num(test.astype(np.float64), nan=-np.inf)).max(axis=2)
    share = float((diff > GOLDEN_WARN).mean())
    worst = float(diff.max())
    passed = share <= GOLDEN_SHARE and worst <= GOLDEN_FAIL
    reason = "" if passed else (f"{100 * share:.3f} % of pixels differ by more than "
                                f"{GOLDEN_WARN} (limit {100 * GOLDEN_SHARE:.2f} %); the "
                                f"largest difference is {worst:.4f} (limit {GOLDEN_FAIL})")
    return {"passed": passed, "share_over": share, "max": worst, "reason": reason}


def _load_rgb(path: Path) -> np.ndarray:
    from renderer.image import load_image
    pixels, _ = load_image(path)
    return pixels[:, :, :3]


def _write_golden(path: Path, rgb: np.ndarray) -> None:
    from renderer.image import Image
    h, w = rgb.shape[:2]
    Image(rgb, np.ones((h, w), np.float32), np.full((h, w), -1, np.int32)).save(path)


def check(cases, width=None, height=None, povray=True, update=False, artefacts=None,
          render_options=None) -> list[CaseResult]:
    """Check every case; with `update`, rewrite the goldens that fail or are missing (a
    missing golden still fails, asking for review). Writes artefacts for failures."""
    results = [check_case(c, width, height, povray, update, render_options) for c in cases]
    if artefacts is not None:
        write_report(results, artefacts)
    return results


def check_case(case: Case, width=None, height=None, povray=True, update=False,
               render_options=None, povray_image=None) -> CaseResult:
    """One case. `povray_image`, if given, is POV-Ray's render to use (tests render each
    scene with POV-Ray once and share it)."""
    import lang
    from lang.errors import SceneError
    from renderer import render

    result = CaseResult(case.name)
    result._images = {}
    try:
        scene = lang.parse_file(case.scene)
        limits = scene_limits(case.scene.read_text())
        ours = render(scene, width, height, **(render_options or {}))
    except (SceneError, ValueError) as e:
        result.fail(f"cannot render: {e}")
        return result
    result._images["ours"] = ours.rgb
    result._ids = ours.object_ids
    nan = int(ours.stats.get("nan_pixels", 0)) if ours.stats else 0
    if not np.isfinite(ours.rgb).all() or nan:
        result.fail(f"our render has non-finite pixels ({nan} reported)")
    result.golden = _against_golden(result, "ours", ours.rgb, case.ours, update)
    if not povray:
        return result
    if povray_image is None:
        from renderer.povray import PovrayError, povray_image as render_pov
        try:
            povray_image = render_pov(scene, width, height, hdr=True).image
        except (PovrayError, SceneError) as e:
            result.fail(f"POV-Ray failed: {e}")
            return result
    pov = povray_image.rgb
    result._images["povray"] = pov
    result.povray_golden = _against_golden(result, "povray", pov, case.povray, update)
    from renderer.compare import compare
    cmp = compare(pov, ours.rgb, ids=ours.object_ids, limits=limits)
    result.versus_povray = cmp.to_dict()
    result._compare = cmp
    if not cmp.passed:
        result.fail("ours vs POV-Ray: " + "; ".join(cmp.failures))
    return result


def _against_golden(result: CaseResult, which: str, rgb: np.ndarray, path: Path,
                    update: bool) -> dict:
    if not path.exists():  # check writes nothing into the source tree; update writes it
        if update:
            _write_golden(path, rgb)
            result.fail(f"{which}: no golden; wrote {path.name}: review it and commit it")
        else:
            result.fail(f"{which}: no golden {path.name} (`whitted golden update` writes it)")
        return {"passed": False, "reason": "missing"}
    golden = _load_rgb(path)
    result._images[which + "_golden"] = golden
    stats = golden_difference(golden, rgb)
    if not stats["passed"]:
        if update:
            _write_golden(path, rgb)
            result.notes.append(f"{which}: golden updated ({stats['reason']})")
            stats["updated"] = True
        else:
            label = "POV-Ray's render changed (a POV-Ray upgrade?)" if which == "povray" \
                else "differs from our golden"
            result.fail(f"{which}: {label}: {stats['reason']}")
    return stats


# ------------------------------------------------------------------------------- report
def _display(rgb: np.ndarray) -> np.ndarray:
    from renderer.image import srgb_encode
    return srgb_encode(np.clip(np.nan_to_num(rgb), 0.0, 1.0))


def write_report(results: list[CaseResult], folder) -> Path | None:
    """Artefacts for each failed case, and report.html (failures first; hover an image to
    see the reference in its place). Nothing is written when every case passed."""
    from renderer.compare import delta_e_map, flip_map, heatmap_rgb
    from renderer.image import save_display_png

    failed = [r for r in results if not r.passed]
    if not failed:
        return None
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for r in failed:
        images = getattr(r, "_images", {})
        if "ours" not in images:
            continue
        d = folder / r.name
        d.mkdir(exist_ok=True)
        ours = images["ours"]
        reference = images.get("povray")
        ref_name = "povray"
        if r.golden and not r.golden.get("passed", True) and "ours_golden" in images:
            reference, ref_name = images["ours_golden"], "our golden"
        save_display_png(d / "ours.png", _display(ours))
        r.artefacts["ours"] = f"{r.name}/ours.png"
        if reference is not None and reference.shape == ours.shape:
            save_display_png(d / "reference.png", _display(reference))
            de = delta_e_map(reference, ours)
            save_display_png(d / "delta_e.png", heatmap_rgb(de))
            fm, _ = flip_map(reference, ours)
            if fm is not None:
                save_display_png(d / "flip.png", np.repeat(np.clip(fm, 0, 1)[..., None], 3, 2))
                r.artefacts["flip"] = f"{r.name}/flip.png"
            r.artefacts.update(reference=f"{r.name}/reference.png",
                               delta_e=f"{r.name}/delta_e.png", reference_name=ref_name)
        (d / "stats.json").write_text(json.dumps(_stats(r), indent=2) + "\n")
        r.artefacts["stats"] = f"{r.name}/stats.json"
    page = folder / "report.html"
    page.write_text(_html(sorted(results, key=lambda r: r.passed)), encoding="utf-8")
    return page


def _stats(r: CaseResult) -> dict:
    return {"name": r.name, "passed": r.passed, "notes": r.notes, "golden": r.golden,
            "povray_golden": r.povray_golden, "versus_povray": r.versus_povray}


_STYLE = """body{font-family:sans-serif;margin:1em;background:#fafafa}
table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px;vertical-align:top}
.fail{background:#fde8e8}.pass{background:#e8f6e8}img{image-rendering:pixelated;width:240px}
.swap{position:relative;display:inline-block}.swap img.ref{position:absolute;left:0;top:0;
opacity:0}.swap:hover img.ref{opacity:1}pre{margin:0;font-size:11px}"""


def _html(results: list[CaseResult]) -> str:
    rows = []
    for r in results:
        a = r.artefacts
        cls = "pass" if r.passed else "fail"
        if "reference" in a:
            new = (f'<span class="swap"><img src="{a["ours"]}" alt="ours">'
                   f'<img class="ref" src="{a["reference"]}" alt="reference"></span>')
            ref = f'<img src="{a["reference"]}" alt="reference"><br>{html.escape(a["reference_name"])}'
            diff = f'<img src="{a["delta_e"]}" alt="dE00">'
            if "flip" in a:
                diff += f'<br><img src="{a["flip"]}" alt="FLIP">'
        elif "ours" in a:
            new, ref, diff = f'<img src="{a["ours"]}" alt="ours">', "", ""
        else:
            new = ref = diff = ""
        v = r.versus_povray or {}
        figures = " ".join(f"{k}={v[k]:.3g}" for k in ("mean", "p99", "share_over_2_3", "shift")
                           if isinstance(v.get(k), (int, float)))
        notes = html.escape("\n".join(r.notes) or "ok")
        rows.append(f'<tr class="{cls}"><td><b>{html.escape(r.name)}</b><br>'
                    f'{"PASS" if r.passed else "FAIL"}<br><pre>{notes}</pre><pre>{figures}</pre>'
                    f"</td><td>{new}</td><td>{ref}</td><td>{diff}</td></tr>")
    failed = sum(not r.passed for r in results)
    return ("<!doctype html><html><head><meta charset='utf-8'><title>whitted golden report"
            f"</title><style>{_STYLE}</style></head><body><h1>whitted golden report</h1>"
            f"<p>{failed} of {len(results)} cases failed. Hover a new image to see the "
            "reference in its place.</p><table><tr><th>case</th><th>new (hover: reference)"
            "</th><th>reference</th><th>difference (dE00; FLIP)</th></tr>"
            + "".join(rows) + "</table></body></html>\n")


# ---------------------------------------------------------------------------------- CLI
def register(subparsers) -> None:
    p = subparsers.add_parser("golden", help="golden regression tests on a folder of scenes",
                              description="Check (or update) the goldens beside a folder's "
                              ".scene files: NAME.ours.exr and NAME.povray.exr.")
    sub = p.add_subparsers(dest="golden_command", metavar="ACTION")
    sub.required = True
    for name, text in (("check", "compare fresh renders with the goldens"),
                       ("update", "rewrite the goldens that fail or are missing")):
        q = sub.add_parser(name, help=text, description=text)
        q.add_argument("dir", metavar="DIR", help="folder of .scene files")
        q.add_argument("--goldens", metavar="GDIR", help="folder of the goldens (default DIR)")
        q.add_argument("--prefix", default="", metavar="P",
                       help="golden names are P + NAME (the examples': --goldens goldens "
                            "--prefix example- --width 160 --height 120)")
        q.add_argument("--width", type=int, help="render width (default: each scene's)")
        q.add_argument("--height", type=int, help="render height (default: each scene's)")
        q.add_argument("--no-povray", action="store_true",
                       help="skip POV-Ray: check our renders against our goldens only")
        q.add_argument("--artefacts", default="artefacts", metavar="OUT",
                       help="where failures' images and report.html go (default artefacts)")
        q.set_defaults(func=_run, update=name == "update")


def _run(args) -> int:
    import sys
    folder = Path(args.dir)
    if not folder.is_dir():
        print(f"whitted golden: {folder} is not a folder", file=sys.stderr)
        return 2
    cases = discover(folder, args.goldens, args.prefix)
    if not cases:
        print(f"whitted golden: no .scene files in {folder}", file=sys.stderr)
        return 2
    results = check(cases, args.width, args.height, not args.no_povray, args.update,
                    args.artefacts)
    for r in results:
        v = r.versus_povray or {}
        figures = (f"  mean {v['mean']:.3f}  p99 {v['p99']:.3f}  over2.3 "
                   f"{100 * v['share_over_2_3']:.2f}%  shift {v['shift']:.3f}px"
                   if "mean" in v else "")
        print(f"{'PASS' if r.passed else 'FAIL'}  {r.name:<24}{figures}")
        for note in r.notes:
            print(f"      {note}")
    failed = sum(not r.passed for r in results)
    print(f"{len(results) - failed} passed, {failed} failed")
    if failed:
        print(f"report: {Path(args.artefacts) / 'report.html'}")
    return 1 if failed else 0
