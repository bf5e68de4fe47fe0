"""Benchmark: run time against error, whitted and POV-Ray 3.7, on every example and on
generated stress scenes.

    python bench/time_vs_error.py [--scenes a,b,...] [--quick] [--out DIR] [--runs N]
                                  [--width W] [--height H] [--threads T] [--adc X]
                                  [--match COLUMN] [--list]

For each scene it sweeps the anti-aliasing (and ray-weight cut) settings of both renderers,
times each one as a whole process and as render only, and measures its error (CIEDE2000,
`renderer.compare`'s colour pipeline) against a converged reference of each renderer:

* whitted: `whitted render` (`python -m lang.cli render`) on a copy of the scene whose
  settings block holds the setting (`--aa N` for the grids): no anti-aliasing, grid 2 and 3,
  pov 2 and 3, adaptive threshold 0.3 / 0.1 with depth 2 / 3; each also with a larger
  `adc_bailout` (`--adc`, default 0.02 against the scene's own, usually 1/255).
  Render-only time is `--stats-json`'s `times.render`.
* POV-Ray: `povray` run directly on the scene as `lang.pov` translates it (what `whitted
  povray` runs, with the same options from `renderer.povray.aa_plan`), with `-D -P +V` so that
  its statistics give the render-only time ("Trace Time"). Its whole-process time is the
  `povray` process alone: the translation (whitted's Python, about 0.5 s) is done once,
  outside the timing, so POV-Ray is not charged for it. Settings: -A; +A0.3 +AM1 +R2/+R3,
  +A0.1 +AM1 +R3, +A0.0 +AM1 +R3 (= whitted's pov 3, every pixel); +A0.3 +AM2 +R2/+R3,
  +A0.1 +AM2 +R3/+R4; each also with the larger adc_bailout (POV-Ray has the same knob).
* References: whitted `render --aa 8` (an 8 x 8 grid, 64 samples a pixel) and `whitted povray
  --aa 8` (POV-Ray -A at 8 times the size, box-downsampled: the same grid), both with the
  scene's own adc_bailout and max_trace_level, 32-bit EXR. Each measurement's error is taken
  against both: its own renderer's (sampling error) and the other's (sampling error plus
  what the renderers still disagree on: the "reference" rows show that floor).
* Error: per-pixel dE00 over every pixel (no silhouette mask: the bench measures error, it
  does not excuse any), mean and 99th percentile, unblurred and after the protocol's Gaussian
  blur (sigma 1 px in linear light, `renderer.compare.BLUR_SIGMA_PX`).

Timing: one unmeasured run of every setting first (whitted with `--kernel exact`, so the
scene's own kernel is compiled and cached; detached background compiles are off for the
whole bench, WHITTED_BACKGROUND_COMPILE=0), then --runs rounds, each running every setting
once with the renderers interleaved (whitted, POV-Ray, whitted, ...); the median is kept.
Both renderers get the same threads (--threads, default every core; POV-Ray +WT).
whitted's timed runs are answered by its warm server (lang/warm.py: the interpreter and its
libraries loaded once), as a user's renders are after the first; `--own-process` times each
run as a process of its own instead.

Output in --out (default bench/results/): time_vs_error.csv, time_vs_error.txt (the printed
table and the summary lines), plots/SCENE.png (a Pareto plot per scene, when matplotlib is
installed: `pip install -e '.[bench]'`), images/SCENE/*.exr (every measured image, linear).
The summary line of a scene says, at each POV-Ray point, POV-Ray's time over whitted's
fastest time at matched or lower error (the --match column, default mean dE00 against the
renderer's own reference; "matched": within 2 % + 0.005).

--quick: one tiny scene at 64x48, two settings per renderer, one run: for CI.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import lang  # noqa: E402
from renderer.compare import BLUR_SIGMA_PX, delta_e_map  # noqa: E402

EXAMPLES = ROOT / "examples"
DEFAULT_OUT = ROOT / "bench" / "results"
DEFAULT_WIDTH = 320
QUICK_SIZE = (64, 48)
REFERENCE_GRID = 8
LARGER_ADC = 0.02  # against the default 1/255: cuts rays carrying under 2 % of the pixel
# "Matched or lower error": a whitted point qualifies when its error is at most the POV-Ray
# point's times (1 + MATCH_REL) plus MATCH_ABS (render noise between equal settings).
MATCH_REL = 0.02
MATCH_ABS = 0.005
ERROR_COLUMNS = ("mean_own", "p99_own", "mean_own_blur", "p99_own_blur",
                 "mean_other", "p99_other", "mean_other_blur", "p99_other_blur")
CSV_COLUMNS = ("scene", "width", "height", "renderer", "setting", "reference", "runs",
               "whole_s", "render_s", "whole_s_runs", "render_s_runs", "samples_per_pixel",
               *ERROR_COLUMNS, "phases", "image", "kernel", "notes")
# POV-Ray's render-only time: the "Trace Time" of its render statistics.
TRACE_TIME = re.compile(r"Trace Time:.*?\(\s*([\d.]+) seconds\)", re.S)
POV_PHASES = {"parse": re.compile(r"Parse Time:.*?\(\s*([\d.]+) seconds\)", re.S),
              "bounding": re.compile(r"Bounding Time:.*?\(\s*([\d.]+) seconds\)", re.S)}


# ---------------------------------------------------------------------------------------
# Error
# ---------------------------------------------------------------------------------------


def error_stats(ref_rgb, test_rgb, blur_sigma: float = BLUR_SIGMA_PX) -> dict[str, float]:
    """CIEDE2000 of a test image against a reference (both linear RGB, same size), over
    every pixel: mean and 99th percentile, unblurred and blurred by a Gaussian of
    `blur_sigma` px in linear light. renderer.compare's pipeline: clipped [0, 1] linear
    sRGB -> XYZ (D65) -> Lab -> dE00."""
    out = {}
    for suffix, sigma in (("", 0.0), ("_blur", blur_sigma)):
        de = delta_e_map(ref_rgb, test_rgb, blur_sigma=sigma)
        out["mean" + suffix] = float(de.mean())
        out["p99" + suffix] = float(np.percentile(de, 99))
    return out


def load_rgb(path) -> np.ndarray:
    from renderer.image import load_image
    pixels, _ = load_image(path)
    return np.asarray(pixels[:, :, :3], np.float64)


# ---------------------------------------------------------------------------------------
# Settings swept
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Setting:
    renderer: str  # "whitted" or "povray"
    name: str
    antialias: str  # whitted: the settings block's antialias value; POV-Ray: for aa_plan
    grid: int | None = None  # whitted: --aa N
    adc: float | None = None  # None: the scene's own adc_bailout

    @property
    def label(self) -> str:
        return self.name + (f" adc {self.adc:g}" if self.adc is not None else "")

    @property
    def slug(self) -> str:
        return re.sub(r"[^A-Za-z0-9.]+", "_", f"{self.renderer} {self.label}").strip("_")


def whitted_settings(adc: float | None, quick: bool) -> list[Setting]:
    base = [Setting("whitted", "none", "{ method none }")]
    base += [Setting("whitted", f"grid {n}", "{ method none }", grid=n) for n in (2, 3)]
    if quick:
        return base[:2]
    base += [Setting("whitted", f"pov {n}", f"{{ method pov samples {n} }}") for n in (2, 3)]
    base += [Setting("whitted", f"adaptive {t:g} d{d}",
                     f"{{ method adaptive threshold {t!r} depth {d} }}")
             for t in (0.3, 0.1) for d in (2, 3)]
    return base + ([dataclasses.replace(s, adc=adc) for s in base] if adc else [])


def povray_settings(adc: float | None, quick: bool) -> list[Setting]:
    # antialias here is (method, threshold, depth) for renderer.povray.aa_plan
    items = [("-A", "none", 0.0, 1)]
    if quick:
        items.append(("+A0.3 +AM2 +R2", "adaptive", 0.3, 2))
    else:
        items += [(f"+A{t} +AM1 +R{d}", "pov", t, d)
                  for t, d in ((0.3, 2), (0.3, 3), (0.1, 3), (0.0, 3))]
        items += [(f"+A{t} +AM2 +R{d}", "adaptive", t, d)
                  for t, d in ((0.3, 2), (0.3, 3), (0.1, 3), (0.1, 4))]
    base = [Setting("povray", name, json.dumps([m, t, d])) for name, m, t, d in items]
    if quick:
        return base
    return base + ([dataclasses.replace(s, adc=adc) for s in base] if adc else [])


def povray_options(setting: Setting) -> tuple[str, ...]:
    from lang.ir import Antialias
    from renderer.povray import aa_plan
    method, threshold, depth = json.loads(setting.antialias)
    aa = (Antialias("none") if method == "none" else
          Antialias(method, samples=depth, threshold=threshold, depth=depth))
    factor, options = aa_plan(aa)
    assert factor == 1
    return options


# ---------------------------------------------------------------------------------------
# Scenes: the examples and generated stress scenes
# ---------------------------------------------------------------------------------------

GLASS = """material glass {
  pigment rgbf <1, 1, 1, 0.95>
  finish { ambient 0  diffuse 0  phong 1  phong_size 120
           reflection { 0, 1  fresnel }  conserve_energy }
  interior { ior 1.5 }
}
"""

QUICK_SCENE = """// the bench's --quick scene (the test suite's tiny scene: its kernel is shared)
settings { image 64 48 }
camera { location <0, 1, -4> look_at <0, 0.5, 0> angle 40 }
light point { location <-3, 5, -4> }
plane { normal y offset 0 material { pigment rgb 0.6 } }
sphere { center <0, 0.7, 0> radius 0.7 material { pigment rgb <0.9, 0.3, 0.2> finish { phong 0.5 } } }
"""


def _rand(seed: int):
    import random
    return random.Random(seed)


def _v(*c) -> str:
    return "<" + ", ".join(f"{x:.4g}" for x in c) + ">"


def scene_csg(folder: Path) -> str:
    """Nested differences and intersections of many primitives, planes as half-spaces."""
    r = _rand(1)
    parts = ["""// stress: CSG (nested differences and intersections; planes as half-spaces)
settings { image 320 240  max_trace_level 6  background rgb <0.3, 0.35, 0.45> }
camera { location <0, 7, -12>  look_at <0, 0.3, 1>  angle 55 }
light point { location <-6, 12, -9>  color rgb 0.9 }
light point { location <7, 8, -5>  color rgb 0.4 }
plane { normal y  offset -1  pigment checker { rgb 0.8, rgb 0.35 }  finish { ambient 0.1  diffuse 0.8 } }
material metal { pigment rgb <0.8, 0.7, 0.5>  finish { ambient 0.05  diffuse 0.5  phong 0.8  phong_size 60  reflection 0.3 } }
material paint { pigment rgb <0.2, 0.5, 0.8>  finish { ambient 0.1  diffuse 0.7  phong 0.4 } }
"""]
    k = 0
    for row in range(3):
        for col in range(4):
            k += 1
            x, z = -4.5 + 3 * col, -1 + 3 * row
            a, b = r.uniform(-0.4, 0.4), r.uniform(-0.4, 0.4)
            parts.append(f"""difference {{
  intersection {{
    box {{ corner1 -1  corner2 1 }}
    sphere {{ center 0  radius {1.3 + 0.1 * r.random():.3f} }}
    plane {{ normal {_v(1, 1, -1)}  offset {1.1 + 0.2 * r.random():.3f} }}
    plane {{ normal {_v(a, -1, b)}  offset 0.8 }}
    difference {{
      cylinder {{ base <0, -2, 0>  cap <0, 2, 0>  radius 1.25 }}
      plane {{ normal {_v(-1, 0.3, a)}  offset 0.9  inverse }}
    }}
  }}
  cylinder {{ base <-2, 0, 0>  cap <2, 0, 0>  radius 0.42 }}
  cylinder {{ base <0, -2, 0>  cap <0, 2, 0>  radius 0.42 }}
  cylinder {{ base <0, 0, -2>  cap <0, 0, 2>  radius 0.42 }}
  intersection {{
    sphere {{ center <0.75, 0.75, -0.75>  radius 0.55 }}
    box {{ corner1 <0.3, 0.3, -1.2>  corner2 <1.2, 1.2, -0.3> }}
  }}
  sphere {{ center {_v(-0.8, 0.8, -0.8)}  radius 0.35 }}
  material {"metal" if k % 2 else "paint"}
  scale 0.85  rotate {_v(0, 37 * k, 0)}  translate {_v(x, 0, z)}
}}
""")
    return "".join(parts)


def scene_refraction(folder: Path) -> str:
    """A cluster of glass spheres and boxes, max_trace_level 20."""
    r = _rand(2)
    parts = ["""// stress: refraction (a cluster of glass spheres and boxes, ior 1.5)
settings { image 320 240  max_trace_level 20  background rgb <0.35, 0.55, 0.9> }
camera { location <0, 3, -8>  look_at <0, 0.8, 0>  angle 45 }
light point { location <-5, 9, -7>  color rgb 1 }
plane { normal y  offset 0  pigment checker { rgb <0.9, 0.1, 0.1>, rgb <0.95, 0.95, 0.2> }
        finish { ambient 0.1  diffuse 0.8 } }
""", GLASS]
    for i in range(14):
        x, z, rad = r.uniform(-2.6, 2.6), r.uniform(-1.5, 2.5), r.uniform(0.3, 0.7)
        parts.append(f"sphere {{ center {_v(x, rad + r.uniform(0, 1.2), z)}  radius {rad:.3f}"
                     f"  material glass }}\n")
    for i in range(8):
        s = r.uniform(0.3, 0.6)
        turn = _v(r.uniform(0, 90), r.uniform(0, 90), 0)
        at = _v(r.uniform(-2.5, 2.5), s + r.uniform(0, 1.5), r.uniform(-1, 2.5))
        parts.append(f"box {{ corner1 {-s:.3f}  corner2 {s:.3f}  material glass"
                     f"  rotate {turn}  translate {at} }}\n")
    return "".join(parts)


def scene_many(n: int):
    def build(folder: Path) -> str:
        """n spheres and mixed primitives, transformed, on a field."""
        r = _rand(3)
        side = math.sqrt(320.0 / n)  # the field is 20 x 16 units: one cell per object
        size = 0.35 * side
        parts = [f"""// stress: {n} objects (spheres and mixed primitives, transformed)
settings {{ image 320 240  max_trace_level 5  background rgb <0.3, 0.35, 0.45> }}
camera {{ location <0, 9, -13>  look_at <0, 0, 5>  angle 60 }}
light point {{ location <-8, 15, -10>  color rgb 0.9 }}
light point {{ location <9, 10, -6>  color rgb 0.35 }}
plane {{ normal y  offset 0  pigment rgb 0.5  finish {{ ambient 0.1  diffuse 0.7 }} }}
"""]
        for m in range(8):
            rgb = _v(r.uniform(0.1, 0.95), r.uniform(0.1, 0.95), r.uniform(0.1, 0.95))
            refl = "  reflection 0.35" if m % 4 == 0 else ""
            parts.append(f"material m{m} {{ pigment rgb {rgb}  finish {{ ambient 0.1  "
                         f"diffuse 0.7  phong 0.5{refl} }} }}\n")
        for i in range(n):
            x, z = r.uniform(-10, 10), r.uniform(-2, 14)
            s = size * r.uniform(0.6, 1.4)
            kind = r.random()
            if kind < 0.5:
                shape = "sphere { center 0  radius 1"
            elif kind < 0.65:
                shape = "box { corner1 -0.8  corner2 0.8"
            elif kind < 0.78:
                shape = "cylinder { base <0, -1, 0>  cap <0, 1, 0>  radius 0.5"
            elif kind < 0.9:
                shape = "cone { base <0, -1, 0>  base_radius 0.8  cap <0, 1, 0>  cap_radius 0.2"
            else:
                shape = "torus { major 0.8  minor 0.25"
            parts.append(f"{shape}  material m{i % 8}  scale {s:.4g}"
                         f"  rotate {_v(r.uniform(0, 360), r.uniform(0, 360), 0)}"
                         f"  translate {_v(x, s * r.uniform(0.8, 2.5), z)} }}\n")
        return "".join(parts)
    build.__doc__ = f"{n} objects"
    return build


def scene_area_lights(folder: Path) -> str:
    """Several area lights (soft shadows)."""
    return """// stress: several area lights (no jitter: POV-Ray's is random)
settings { image 320 240  max_trace_level 5  background rgb <0.1, 0.1, 0.15> }
camera { location <0, 3.5, -8>  look_at <0, 0.6, 0>  angle 50 }
light area { location <-4, 6, -3>  axis1 <1.5, 0, 0>  axis2 <0, 0, 1.5>  samples 5 5  color rgb 0.45 }
light area { location <4, 5, -2>  axis1 <1, 0, 0>  axis2 <0, 1, 0>  samples 4 4  color rgb 0.35 }
light area { location <0, 7, 4>  axis1 <2, 0, 0>  axis2 <0, 0, 2>  samples 6 6  color rgb 0.3 }
light area { location <-1, 3, -6>  axis1 <0.5, 0, 0>  axis2 <0, 0.5, 0>  samples 3 3  color rgb 0.2 }
plane { normal y  offset 0  pigment rgb 0.75  finish { ambient 0.05  diffuse 0.8 } }
sphere { center <-1.6, 0.8, 0>  radius 0.8  pigment rgb <0.9, 0.3, 0.2>  finish { phong 0.6 } }
sphere { center <1.4, 0.6, -0.8>  radius 0.6  pigment rgb <0.2, 0.6, 0.9>  finish { phong 0.6  reflection 0.2 } }
box { corner1 <-0.4, 0, 0.8>  corner2 <0.6, 1.6, 1.8>  rotate <0, 30, 0>  pigment rgb <0.8, 0.8, 0.3> }
cylinder { base <2.4, 0, 1>  cap <2.4, 2.2, 1>  radius 0.25  pigment rgb 0.9 }
cylinder { base <-3, 0, 1.5>  cap <-3, 1.4, 1.5>  radius 0.3  pigment rgb <0.3, 0.8, 0.4> }
torus { major 0.6  minor 0.18  rotate <70, 0, 0>  translate <0.3, 0.6, -2>  pigment rgb <0.9, 0.5, 0.9> }
"""


def scene_textures(folder: Path) -> str:
    """Checker, gradient and image_map pigments."""
    from renderer.image import Image
    n = 32
    yy, xx = np.mgrid[0:n, 0:n] / (n - 1)
    rgb = np.stack([xx, yy, 0.5 + 0.5 * np.sin(12 * xx * yy)], axis=2) ** 2.2
    rgb[(np.arange(n)[:, None] // 4 + np.arange(n)[None, :] // 4) % 2 == 0] *= 0.3
    Image(rgb, np.ones((n, n)), np.full((n, n), -1)).save(folder / "bench-texture.png")
    return """// stress: textured surfaces (checker, gradient, image_map)
settings { image 320 240  max_trace_level 5  background rgb <0.3, 0.35, 0.45> }
camera { location <0, 2.5, -6.5>  look_at <0, 0.8, 0>  angle 55 }
light point { location <-5, 9, -7>  color rgb 1 }
light point { location <6, 5, -6>  color rgb 0.3 }
plane { normal y  offset 0
        pigment checker { rgb 0.9, pigment checker { rgb <0.2, 0.3, 0.7>, rgb 0.1  scale 0.2 }  scale 0.6 }
        finish { ambient 0.1  diffuse 0.8 } }
sphere { center <-2.2, 0.8, 0>  radius 0.8
         pigment checker { rgb <0.9, 0.1, 0.1>, rgb <0.95, 0.9, 0.8>  scale 0.15 }
         finish { ambient 0.1  phong 0.4 } }
sphere { center <2.2, 0.8, 0.5>  radius 0.8
         pigment gradient { direction <1, 1, 0>  color_map { [0 rgb <1, 0, 0>] [0.3 rgb <1, 1, 0>]
                            [0.6 rgb <0, 0.6, 1>] [1 rgb <1, 0, 0>] }  scale 0.3 }
         finish { ambient 0.1  phong 0.4 } }
box { corner1 <-0.9, 0, -0.1>  corner2 <0.9, 1.8, 0.1>  translate <0, 0, 1.2>
      pigment image_map { file "bench-texture.png"  interpolate nearest  scale 1.8  translate <-0.9, 0, 0> }
      finish { ambient 0.15  diffuse 0.8 } }
sphere { center <0, 0.45, -1.2>  radius 0.45
         pigment image_map { file "bench-texture.png"  interpolate bilinear  scale 0.3 }
         finish { ambient 0.15  diffuse 0.8  reflection 0.1 } }
cylinder { base <-1.2, 0, -2>  cap <-1.2, 1.2, -2>  radius 0.2
           pigment gradient { direction y  color_map { [0 rgb 0.1] [0.5 rgb 1] [1 rgb 0.1] }  scale 0.2 } }
"""


def scene_quick(folder: Path) -> str:
    """The tiny --quick scene."""
    return QUICK_SCENE


STRESS = {
    "stress-csg": scene_csg,
    "stress-refraction": scene_refraction,
    "stress-many-1k": scene_many(1_000),
    "stress-many-10k": scene_many(10_000),
    "stress-many-100k": scene_many(100_000),
    "stress-area-lights": scene_area_lights,
    "stress-textures": scene_textures,
}
# Scenes whose whitted process takes long today: a reduced sweep (REDUCED_*, no adc
# variants) and one run, or the bench would take hours.
SLOW = {"stress-many-100k": "100,000 transformed objects: about 24 s a whitted process on "
                            "the 2-core machine (parse 5.5 s, the rest mostly the packer's "
                            "per-object transforms), so a reduced sweep and one run"}
REDUCED_WHITTED = ("none", "grid 2", "adaptive 0.3 d3")
REDUCED_POVRAY = ("-A", "+A0.3 +AM2 +R3", "+A0.0 +AM1 +R3")


def example_scenes() -> dict[str, Path]:
    """Every examples/*.scene; those that place no objects (include libraries such as
    studio-lights.scene) are skipped when their turn comes (`places_objects`)."""
    return {path.stem: path for path in sorted(EXAMPLES.glob("*.scene"))}


def places_objects(path: Path) -> bool:
    return bool(lang.parse_file(path).objects)


def check_scene(path: Path) -> None:
    """`whitted check` on a generated scene; raises with its message when it fails."""
    proc = subprocess.run([sys.executable, "-m", "lang.cli", "check", str(path)], cwd=ROOT,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"generated scene {path.name} does not check:\n{proc.stderr}")


# ---------------------------------------------------------------------------------------
# Running the renderers
# ---------------------------------------------------------------------------------------


@dataclass
class Row:
    scene: str
    width: int
    height: int
    renderer: str
    setting: str
    reference: bool = False
    whole: list[float] = field(default_factory=list)
    render: list[float] = field(default_factory=list)
    samples_per_pixel: float | None = None
    errors: dict[str, float] = field(default_factory=dict)
    image: str = ""
    kernel: str = ""
    phases: str = ""  # the last run's own breakdown (whitted's times; POV-Ray's statistics)
    notes: list[str] = field(default_factory=list)

    @property
    def whole_s(self) -> float | None:
        return statistics.median(self.whole) if self.whole else None

    @property
    def render_s(self) -> float | None:
        return statistics.median(self.render) if self.render else None

    def get(self, column: str) -> float | None:
        if column == "whole_s":
            return self.whole_s
        if column == "render_s":
            return self.render_s
        return self.errors.get(column)

    def csv(self) -> dict:
        def f(v):
            return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) \
                else f"{v:.6g}"
        d = dict(scene=self.scene, width=self.width, height=self.height,
                 renderer=self.renderer, setting=self.setting,
                 reference="yes" if self.reference else "", runs=len(self.whole),
                 whole_s=f(self.whole_s), render_s=f(self.render_s),
                 whole_s_runs=";".join(f"{t:.4f}" for t in self.whole),
                 render_s_runs=";".join(f"{t:.4f}" for t in self.render),
                 samples_per_pixel=f(self.samples_per_pixel),
                 phases=self.phases, image=self.image, kernel=self.kernel,
                 notes="; ".join(self.notes))
        d.update({c: f(self.errors.get(c)) for c in ERROR_COLUMNS})
        return d


# Whether whitted's runs may be answered by a warm server (lang/warm.py), as a user's are
# after their first render; --own-process: each run in a process of its own.
SERVED = True


def bench_env() -> dict[str, str]:
    # No detached compiles stealing the cores while we time.
    return dict(os.environ, WHITTED_BACKGROUND_COMPILE="0",
                WHITTED_SERVER="1" if SERVED else "0")


def wait_for_server(timeout_s: float = 30.0) -> bool:
    """Wait until the warm server that whitted's runs under bench_env() use listens."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        r = subprocess.run([sys.executable, "-c", "import lang.cli; from lang import warm; "
                            "print(warm.server_pid())"], env=bench_env(), cwd=ROOT,
                           capture_output=True, text=True)
        if r.stdout.strip() not in ("", "None"):
            return True
        time.sleep(0.1)
    return False


class RenderFailed(RuntimeError):
    pass


def run_whitted(scene: Path, out: Path, width: int, height: int, threads: int,
                grid: int | None = None, kernel: str | None = None,
                float32: bool = False) -> tuple[float, dict]:
    """One `whitted render` process: (wall seconds, its --stats-json)."""
    stats = out.with_name(out.stem + ".stats.json")
    cmd = [sys.executable, "-m", "lang.cli", "render", str(scene), "-o", str(out),
           "--width", str(width), "--height", str(height), "--threads", str(threads),
           "--quiet", "--stats-json", str(stats)]
    if grid:
        cmd += ["--aa", str(grid)]
    if kernel:
        cmd += ["--kernel", kernel]
    if float32:
        cmd.append("--float")
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=bench_env())
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RenderFailed(f"whitted render failed ({proc.returncode}): "
                           + proc.stderr.strip()[-1500:])
    data = json.loads(stats.read_text())
    stats.unlink()
    return wall, data


def run_povray_direct(pov: Path, out_name: str, width: int, height: int, threads: int,
                      options: tuple[str, ...]) -> tuple[float, float | None, str]:
    """One `povray` process on a translated scene in its folder: (wall seconds, its Trace
    Time or None, its parse and bounding times as text)."""
    cmd = ["povray", f"+I{pov.name}", f"+O{out_name}", f"+W{width}", f"+H{height}",
           "-D", "-P", "+V", "+Q9", "+FE", "-UA", *options, f"+WT{threads}"]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=pov.parent, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    log = proc.stderr + proc.stdout
    if proc.returncode != 0 or not (pov.parent / out_name).is_file():
        from renderer.povray import povray_errors
        raise RenderFailed(f"povray failed ({proc.returncode}):\n"
                           + povray_errors(log, pov.read_text()))
    m = TRACE_TIME.search(log)
    phases = " ".join(f"{name} {found.group(1)}" for name, pattern in POV_PHASES.items()
                      if (found := pattern.search(log)))
    return wall, (float(m.group(1)) if m else None), phases


def run_whitted_povray(scene: Path, out: Path, width: int, height: int, aa: int) -> float:
    """`whitted povray --aa N --float`: the POV-Ray reference. Returns the wall time."""
    cmd = [sys.executable, "-m", "lang.cli", "povray", str(scene), "-o", str(out), "--float",
           "--width", str(width), "--height", str(height), "--aa", str(aa)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=bench_env())
    if proc.returncode != 0:
        cmd.append("--approximate")
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=bench_env())
    if proc.returncode != 0:
        raise RenderFailed("whitted povray failed: " + proc.stderr.strip()[-1500:])
    return time.perf_counter() - start


# ---------------------------------------------------------------------------------------
# One scene
# ---------------------------------------------------------------------------------------

SETTINGS_BLOCK = re.compile(r"^settings \{\n(.*?)^\}\n", re.S | re.M)


def split_canonical(scene) -> tuple[list[str], str]:
    """The canonical form (whitted fmt) of a scene: its settings block's lines and the rest
    (every path absolute, includes and uses resolved)."""
    from lang.fmt import format_scene
    text = format_scene(scene)
    m = SETTINGS_BLOCK.search(text)
    if m is None:
        raise ValueError("the canonical form has no settings block")
    return m.group(1).splitlines(), text[:m.start()] + text[m.end():]


def settings_text(lines: list[str], antialias: str, adc: float | None) -> str:
    out = []
    for line in lines:
        key = line.split()[0] if line.split() else ""
        if key == "antialias":
            line = f"  antialias {antialias}"
        elif key == "adc_bailout" and adc is not None:
            line = f"  adc_bailout {adc!r}"
        out.append(line)
    return "settings {\n" + "\n".join(out) + "\n}\n"


class SceneBench:
    def __init__(self, name: str, source: Path, work: Path, out: Path, size, threads: int,
                 runs: int, whitted: list[Setting], povray: list[Setting] | None,
                 log=print):
        self.name, self.source, self.threads, self.runs = name, source, threads, runs
        self.work = work / name
        self.images = out / "images" / name
        self.work.mkdir(parents=True, exist_ok=True)
        self.images.mkdir(parents=True, exist_ok=True)
        self.size = size
        self.whitted = whitted
        self.povray = povray or []
        self.log = log
        self.rows: dict[Setting, Row] = {}
        self.failures: list[str] = []

    def prepare(self) -> None:
        from lang.imagesize import image_size
        start = time.perf_counter()
        scene = lang.parse_file(self.source)
        parse_s = time.perf_counter() - start
        self.scene = scene
        self.width, self.height = image_size(scene.settings, *self.size)
        self.settings_lines, body = split_canonical(scene)
        (self.work / "body.scene").write_text(body)
        self.files = {}
        for s in self.whitted:
            path = self.work / f"{s.slug}.scene"
            path.write_text(settings_text(self.settings_lines, s.antialias, s.adc)
                            + 'include "body.scene"\n')
            self.files[s] = path
        self.base = self.work / "base.scene"
        self.base.write_text(settings_text(self.settings_lines, "{ method none }", None)
                             + 'include "body.scene"\n')
        self.log(f"[{self.name}] {self.width}x{self.height}, "
                 f"{len(scene.objects)} top-level objects, parsed in {parse_s:.2f} s here; "
                 f"features: {', '.join(sorted(scene.features))}")
        if self.povray:
            self.prepare_povray()
        for s in self.whitted + self.povray:
            self.rows[s] = Row(self.name, self.width, self.height, s.renderer, s.label)

    def prepare_povray(self) -> None:
        from lang.pov import image_files, translate
        pov_dir = self.work / "pov"
        pov_dir.mkdir(exist_ok=True)
        names = {path: f"image{i}{Path(path).suffix.lower()}"
                 for i, path in enumerate(image_files(self.scene))}
        for path, name in names.items():
            shutil.copyfile(path, pov_dir / name)
        self.pov_files, self.pov_notes = {}, {}
        extra = ("+WT1",) if any(light.kind == "area" and light.jitter
                                 for light in self.scene.lights) else ()
        for adc in sorted({s.adc for s in self.povray}, key=lambda a: a or 0.0):
            settings = self.scene.settings
            if adc is not None:
                settings = dataclasses.replace(settings, adc_bailout=adc)
            scene = dataclasses.replace(self.scene, settings=settings)
            try:
                text, _ = translate(scene, self.width, self.height, False,
                                    image_path=lambda p: names[p])
                notes = []
            except lang.SceneError as e:
                text, diffs = translate(scene, self.width, self.height, True,
                                        image_path=lambda p: names[p])
                notes = [f"approximate translation: {len(diffs)} difference(s)"]
                self.log(f"[{self.name}] POV-Ray gets an approximate translation: {e}")
            path = pov_dir / f"scene-{'default' if adc is None else 'adc'}.pov"
            path.write_text(text, encoding="ascii", errors="replace")
            self.pov_files[adc], self.pov_notes[adc] = path, notes
        self.pov_options = {s: povray_options(s) + extra for s in self.povray}

    # -- runs -----------------------------------------------------------------------------

    def run_one(self, s: Setting, warm: bool = False) -> None:
        row = self.rows[s]
        out = self.images / f"{s.slug}.exr"
        try:
            if s.renderer == "whitted":
                wall, st = run_whitted(self.files[s], out, self.width, self.height,
                                       self.threads, grid=s.grid,
                                       kernel="exact" if warm else None)
                if warm:
                    return
                row.whole.append(wall)
                row.render.append(float(st["times"]["render"]))
                row.samples_per_pixel = st["samples"] / (self.width * self.height)
                row.kernel = f"{st.get('kernel_served', '')}"
                row.phases = " ".join(f"{k} {v:.4f}" for k, v in st["times"].items())
            else:
                pov = self.pov_files[s.adc]
                wall, trace, phases = run_povray_direct(pov, out.name, self.width,
                                                        self.height, self.threads,
                                                        self.pov_options[s])
                shutil.move(pov.parent / out.name, out)
                if warm:
                    return
                row.whole.append(wall)
                if trace is not None:
                    row.render.append(trace)
                row.phases = phases
                row.notes = list(self.pov_notes[s.adc])
            row.image = str(out)
        except RenderFailed as e:
            msg = f"{self.name} {s.renderer} {s.label}: {e}"
            if msg not in self.failures:
                self.failures.append(msg)
                self.log("FAILED " + msg)
            row.notes.append("failed")

    def references(self) -> None:
        ref_w = self.images / "reference-whitted.exr"
        row = Row(self.name, self.width, self.height, "whitted",
                  f"ref grid {REFERENCE_GRID}", reference=True)
        try:
            wall, st = run_whitted(self.base, ref_w, self.width, self.height, self.threads,
                                   grid=REFERENCE_GRID, kernel="exact", float32=True)
            row.whole, row.render = [wall], [float(st["times"]["render"])]
            row.samples_per_pixel = REFERENCE_GRID ** 2
            row.kernel, row.image = st.get("kernel_served", ""), str(ref_w)
            row.notes = ["one run, unwarmed: whole_s may include compiling the kernel"]
            self.ref_whitted = load_rgb(ref_w)
        except RenderFailed as e:
            self.failures.append(f"{self.name} whitted reference: {e}")
            self.log(f"FAILED {self.failures[-1]}")
            self.ref_whitted = None
        self.ref_rows = [row]
        self.ref_povray = None
        if self.povray:
            ref_p = self.images / "reference-povray.exr"
            prow = Row(self.name, self.width, self.height, "povray",
                       f"ref --aa {REFERENCE_GRID}",
                       reference=True)
            try:
                prow.whole = [run_whitted_povray(self.base, ref_p, self.width, self.height,
                                                 REFERENCE_GRID)]
                prow.image = str(ref_p)
                prow.notes = ["whole_s is `whitted povray` (translation and read-back "
                              "included)"]
                self.ref_povray = load_rgb(ref_p)
            except RenderFailed as e:
                self.failures.append(f"{self.name} POV-Ray reference: {e}")
                self.log(f"FAILED {self.failures[-1]}")
            self.ref_rows.append(prow)

    def measure(self) -> None:
        self.references()
        self.log(f"[{self.name}] warm-up: one unmeasured run of each of "
                 f"{len(self.whitted)} whitted and {len(self.povray)} POV-Ray settings")
        for s in self.whitted + self.povray:
            self.run_one(s, warm=True)
        if SERVED and self.whitted and not wait_for_server():
            self.log(f"[{self.name}] no warm server answered: whitted's runs are their own "
                     "processes")
        order = interleave(self.whitted, self.povray)
        for r in range(self.runs):
            start = time.perf_counter()
            for s in order:
                if "failed" not in self.rows[s].notes:
                    self.run_one(s)
            self.log(f"[{self.name}] round {r + 1}/{self.runs}: "
                     f"{time.perf_counter() - start:.1f} s")
        self.errors()

    def errors(self) -> None:
        refs = {"whitted": self.ref_whitted, "povray": self.ref_povray}
        other = {"whitted": "povray", "povray": "whitted"}
        for row in list(self.rows.values()) + self.ref_rows:
            if not row.image or not Path(row.image).is_file():
                continue
            test = load_rgb(row.image)
            for which, ref in (("own", refs[row.renderer]), ("other", refs[other[row.renderer]])):
                if ref is None:
                    continue
                for k, v in error_stats(ref, test).items():
                    row.errors[f"{k.split('_')[0]}_{which}"
                               + ("_blur" if k.endswith("_blur") else "")] = v

    def all_rows(self) -> list[Row]:
        return [self.rows[s] for s in self.whitted + self.povray] + self.ref_rows


def interleave(a: list, b: list) -> list:
    out = []
    for i in range(max(len(a), len(b))):
        out += [x[i] for x in (a, b) if i < len(x)]
    return out


# ---------------------------------------------------------------------------------------
# Reporting
# ---------------------------------------------------------------------------------------


def speedups(rows: list[Row], metric: str = "mean_own", time_column: str = "whole_s"
             ) -> list[tuple[Row, Row | None, float | None]]:
    """At each POV-Ray point: (the POV-Ray row, whitted's fastest row whose `metric` is at
    most the POV-Ray row's (within MATCH_REL and MATCH_ABS), POV-Ray's time over that
    row's). Reference rows and rows without the figures are left out."""
    def usable(r):
        return not r.reference and r.get(metric) is not None and r.get(time_column)
    ours = [r for r in rows if r.renderer == "whitted" and usable(r)]
    out = []
    for p in (r for r in rows if r.renderer == "povray" and usable(r)):
        limit = p.get(metric) * (1 + MATCH_REL) + MATCH_ABS
        ok = [w for w in ours if w.get(metric) <= limit]
        best = min(ok, key=lambda w: w.get(time_column)) if ok else None
        out.append((p, best, p.get(time_column) / best.get(time_column) if best else None))
    return out


def summary_lines(scene: str, rows: list[Row], metric: str) -> list[str]:
    """The scene's summary line, then one line per POV-Ray point: POV-Ray's time over
    whitted's fastest time at matched or lower error (whole process, and render only)."""
    whole = speedups(rows, metric, "whole_s")
    render = {id(p): (b, x) for p, b, x in speedups(rows, metric, "render_s")}
    size = f"{rows[0].width}x{rows[0].height}" if rows else ""
    if not whole:
        return [f"summary {scene} {size}: no POV-Ray points (POV-Ray missing or failed): "
                "nothing to compare"]
    details, ratios, render_ratios = [], [], []
    for p, best, ratio in whole:
        rb, rx = render.get(id(p), (None, None))
        if rx is not None:
            render_ratios.append(rx)
        if best is None:
            details.append(f"  at POV-Ray {p.setting} ({p.whole_s:.2f} s, {metric} "
                           f"{p.get(metric):.3f}): no whitted setting has as low an error")
            continue
        ratios.append(ratio)
        text = (f"  at POV-Ray {p.setting} ({p.whole_s:.2f} s, {metric} {p.get(metric):.3f}):"
                f" whitted {best.setting} {best.whole_s:.2f} s ({best.get(metric):.3f})"
                f" -> {ratio:.2f}x")
        if rx is not None:
            text += (f"; render only {p.render_s:.3f} s / {rb.render_s:.3f} s "
                     f"({rb.setting}) -> {rx:.2f}x")
        details.append(text)
    beaten = sum(1 for x in ratios if x > 1.0)
    head = (f"summary {scene} {size}: POV-Ray time / whitted's fastest at matched or lower "
            f"{metric}: ")
    if ratios:
        head += (f"whole process min {min(ratios):.2f}x median "
                 f"{statistics.median(ratios):.2f}x (whitted faster at {beaten}/{len(whole)} "
                 f"POV-Ray points")
        head += (f", no whitted match at {len(whole) - len(ratios)})"
                 if len(ratios) < len(whole) else ")")
    else:
        head += f"no whitted setting matches any of the {len(whole)} POV-Ray points"
    if render_ratios:
        head += (f", render only min {min(render_ratios):.2f}x median "
                 f"{statistics.median(render_ratios):.2f}x")
    return [head, *details]


def text_table(rows: list[Row]) -> str:
    def f(v, fmt):
        return "-" if v is None else format(v, fmt)
    head = (f"{'scene':<20} {'renderer':<8} {'setting':<28} {'whole s':>8} {'render s':>9} "
            f"{'own mean/p99':>13} {'own blur':>13} {'other mean/p99':>15} "
            f"{'other blur':>13}")
    lines = [head, "-" * len(head)]
    for r in rows:
        e = r.errors

        def pair(a, b):
            return f"{f(e.get(a), '.3f')}/{f(e.get(b), '.2f')}"
        setting = r.setting + (" *FAILED*" if "failed" in r.notes else "")
        lines.append(f"{r.scene[:20]:<20} {r.renderer:<8} {setting[:28]:<28} "
                     f"{f(r.whole_s, '.3f'):>8} {f(r.render_s, '.4f'):>9} "
                     f"{pair('mean_own', 'p99_own'):>13} "
                     f"{pair('mean_own_blur', 'p99_own_blur'):>13} "
                     f"{pair('mean_other', 'p99_other'):>15} "
                     f"{pair('mean_other_blur', 'p99_other_blur'):>13}")
    return "\n".join(lines)


def write_csv(path: Path, rows: list[Row]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow(r.csv())
    tmp.replace(path)


def pareto(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points no other point beats on both time and error, by time."""
    front, best = [], math.inf
    for t, e in sorted(points):
        if e < best:
            front.append((t, e))
            best = e
    return front


def _pyplot():
    """matplotlib.pyplot (Agg), or None when matplotlib is not installed. colour puts a
    MagicMock in sys.modules["matplotlib"] when it is missing, so importing is no test."""
    mod = sys.modules.get("matplotlib")
    if mod is not None and getattr(mod, "__file__", None) is None:
        return None
    try:
        import matplotlib
    except ImportError:
        return None
    if not isinstance(getattr(matplotlib, "__version__", None), str):
        return None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_scene(path: Path, scene: str, rows: list[Row]) -> bool:
    plt = _pyplot()
    if plt is None:
        return False
    from matplotlib import ticker
    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5))
    colours = {"whitted": "tab:blue", "povray": "tab:orange"}
    panels = [(axes[i, j], tc, tl, metric, title)
              for i, (tc, tl) in enumerate((("whole_s", "whole-process time"),
                                            ("render_s", "render-only time")))
              for j, (metric, title) in enumerate((("mean_own", "its own reference"),
                                                   ("mean_other", "the other's reference")))]
    for ax, time_column, time_label, metric, title in panels:
        for renderer in ("whitted", "povray"):
            pts = [(r.get(time_column), r.get(metric), r.setting) for r in rows
                   if r.renderer == renderer and not r.reference and r.get(time_column)
                   and r.get(metric) is not None]
            if not pts:
                continue
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=18,
                       color=colours[renderer], label="POV-Ray 3.7" if renderer == "povray"
                       else "whitted")
            front = pareto([(t, e) for t, e, _ in pts])
            ax.step([p[0] for p in front], [p[1] for p in front], where="post",
                    color=colours[renderer], alpha=0.6)
            for t, e, label in pts:
                ax.annotate(label, (t, e), fontsize=5.5, alpha=0.75,
                            xytext=(2, 2), textcoords="offset points")
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
        ax.xaxis.set_minor_formatter(ticker.NullFormatter())
        ax.set_xlabel(f"{time_label} (s, median of runs)")
        ax.set_ylabel("mean CIEDE2000")
        ax.set_title(f"{scene} {rows[0].width}x{rows[0].height}: {time_label}, "
                     f"error against {title}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


# ---------------------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[2:5]))
    ap.add_argument("--scenes", help="comma-separated scene names (see --list) or .scene paths")
    ap.add_argument("--quick", action="store_true",
                    help="one tiny scene at 64x48, two settings per renderer, one run (CI)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    ap.add_argument("--runs", type=int, default=None,
                    help="timed runs of each setting, median kept (default 3; --quick 1)")
    ap.add_argument("--width", type=int, default=None,
                    help=f"image width (default {DEFAULT_WIDTH}; --quick {QUICK_SIZE[0]})")
    ap.add_argument("--height", type=int, default=None,
                    help="image height (default: from the width and the scene's aspect)")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                    help="threads for both renderers (default: every core)")
    ap.add_argument("--adc", type=float, default=LARGER_ADC,
                    help=f"the larger adc_bailout swept (default {LARGER_ADC}; 0: none)")
    ap.add_argument("--match", default="mean_own", choices=ERROR_COLUMNS,
                    help="the error the summary matches on (default mean_own)")
    ap.add_argument("--list", action="store_true", help="list the scene names and exit")
    ap.add_argument("--own-process", action="store_true",
                    help="each whitted run in a process of its own (WHITTED_SERVER=0); by "
                         "default runs after the first are served by a warm server, as a "
                         "user's are")
    a = ap.parse_args(argv)
    global SERVED
    SERVED = not a.own_process

    examples = example_scenes()
    if a.list:
        for name, path in examples.items():
            print(f"{name:<22} {path.relative_to(ROOT)}" + (
                "" if places_objects(path) else " (places no objects: skipped)"))
        for name, build in STRESS.items():
            print(f"{name:<22} generated: {build.__doc__.strip().splitlines()[0]}"
                  + (f" ({SLOW[name]})" if name in SLOW else ""))
        return 0
    runs = a.runs if a.runs is not None else (1 if a.quick else 3)
    if runs < 1:
        ap.error("--runs must be at least 1")
    size = (a.width, a.height)
    if a.quick and a.width is None and a.height is None:
        size = QUICK_SIZE
    elif a.width is None and a.height is None:
        size = (DEFAULT_WIDTH, None)
    have_povray = shutil.which("povray") is not None

    if a.scenes:
        names = [n.strip() for n in a.scenes.split(",") if n.strip()]
    elif a.quick:
        names = ["quick"]
    else:
        names = list(examples) + list(STRESS)
    known = {**{n: None for n in examples}, **{n: None for n in STRESS}, "quick": None}
    for n in names:
        if n not in known and not n.endswith(".scene"):
            ap.error(f"unknown scene {n!r}; --list shows the names")

    out = a.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    report_lines: list[str] = []

    def log(msg=""):
        print(msg, flush=True)
        report_lines.append(msg)

    if not have_povray:
        log("povray is not installed (apt-get install -y povray): whitted only, no POV-Ray "
            "points and no summary ratios")
    log(f"time vs error: {len(names)} scene(s), {runs} run(s), {a.threads} thread(s), "
        f"whitted {'in processes of its own' if a.own_process else 'served warm'}, out {out}")
    all_rows: list[Row] = []
    summaries: list[str] = []
    failures: list[str] = []
    plots_missing = False
    with tempfile.TemporaryDirectory(prefix="whitted-tve-") as tmp:
        tmp = Path(tmp)
        generated = tmp / "scenes"
        generated.mkdir()
        for name in names:
            if name in examples:
                source = examples[name]
                if not places_objects(source):
                    log(f"[{name}] places no objects (an include library): skipped")
                    continue
            elif name in STRESS or name == "quick":
                build = STRESS.get(name, scene_quick)
                if name in SLOW:
                    log(f"[{name}] {SLOW[name]}")
                start = time.perf_counter()
                source = generated / f"{name}.scene"
                source.write_text(build(generated))
                check_scene(source)
                log(f"[{name}] generated and checked (`whitted check`) in "
                    f"{time.perf_counter() - start:.1f} s")
            else:
                source = Path(name).resolve()
                name = source.stem
                if not places_objects(source):
                    log(f"[{name}] places no objects: skipped")
                    continue
            ours = whitted_settings(a.adc or None, a.quick)
            theirs = povray_settings(a.adc or None, a.quick) if have_povray else []
            scene_runs = runs
            if name in SLOW and not a.quick:
                ours = [s for s in ours if s.adc is None and s.name in REDUCED_WHITTED]
                theirs = [s for s in theirs if s.adc is None and s.name in REDUCED_POVRAY]
                scene_runs = 1
            bench = SceneBench(name, source, tmp / "work", out, size, a.threads, scene_runs,
                               ours, theirs, log=log)
            start = time.perf_counter()
            bench.prepare()
            bench.measure()
            rows = bench.all_rows()
            all_rows += rows
            failures += bench.failures
            log(f"[{name}] done in {time.perf_counter() - start:.1f} s")
            log(text_table(rows))
            lines = summary_lines(name, rows, a.match)
            summaries.append(lines[0])
            for line in lines:
                log(line)
            if not plot_scene(out / "plots" / f"{name}.png", name, rows):
                plots_missing = True
            write_csv(out / "time_vs_error.csv", all_rows)  # after each scene
            log()
    log("=" * 100)
    log(text_table(all_rows))
    log()
    for line in summaries:
        log(line)
    if plots_missing:
        log("matplotlib is not installed: no Pareto plots (pip install -e '.[bench]')")
    else:
        log(f"Pareto plots in {out / 'plots'}")
    if failures:
        log(f"{len(failures)} failure(s):")
        for f in failures:
            log("  " + f.splitlines()[0])
    write_csv(out / "time_vs_error.csv", all_rows)
    (out / "time_vs_error.txt").write_text("\n".join(report_lines) + "\n")
    log(f"wrote {out / 'time_vs_error.csv'} and {out / 'time_vs_error.txt'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
