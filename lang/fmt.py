"""The canonical printer: IR -> scene text. Every value is written out (defaults included)
with exact float text, so parsing the output gives an equal IR."""

from __future__ import annotations

from dataclasses import fields

from lang.ir import (Checker, Color, Csg, Gradient, ImageMap, Material, Matrix, Mesh, Object,
                     Prism, Rotate, Scale, Scene, Solid, SmoothTriangle, Translate, Triangle,
                     shape_kind)

INDENT = "  "


def num(x: float) -> str:
    """Shortest text that parses back to exactly x."""
    if x == int(x) and abs(x) < 1e15:
        return str(int(x)) if x != 0 or str(x)[0] != "-" else "-0"
    return repr(float(x))


def vec(v) -> str:
    return "<" + ", ".join(num(c) for c in v) + ">"


def color(c: Color) -> str:
    if c.filter and c.transmit:
        return f"rgbft {vec((c.r, c.g, c.b, c.filter, c.transmit))}"
    if c.filter:
        return f"rgbf {vec((c.r, c.g, c.b, c.filter))}"
    if c.transmit:
        return f"rgbt {vec((c.r, c.g, c.b, c.transmit))}"
    return f"rgb {vec((c.r, c.g, c.b))}"


def rgb(v) -> str:
    return f"rgb {vec(v)}"


def onoff(b: bool) -> str:
    return "on" if b else "off"


def format_scene(scene: Scene) -> str:
    out: list[str] = [f"// {scene.file}, in canonical form (whitted fmt)", ""]
    s = scene.settings
    aa = s.antialias
    if aa.method == "none":
        aa_text = "antialias { method none }"
    elif aa.method == "adaptive":
        aa_text = f"antialias {{ method adaptive threshold {num(aa.threshold)} depth {aa.depth} }}"
    else:
        aa_text = f"antialias {{ method {aa.method} samples {aa.samples} }}"
    out += ["settings {",
            f"{INDENT}image {s.width} {s.height}",
            f"{INDENT}{aa_text}",
            f"{INDENT}max_trace_level {s.max_trace_level}",
            f"{INDENT}adc_bailout {num(s.adc_bailout)}",
            f"{INDENT}background {color(s.background)}",
            f"{INDENT}ambient_light {rgb(s.ambient_light)}",
            "}", ""]
    c = scene.camera
    out.append("camera {")
    out.append(f"{INDENT}{c.kind}")
    out.append(f"{INDENT}location {vec(c.location)}")
    if c.look_at is not None:  # absent: the camera is not turned
        out.append(f"{INDENT}look_at {vec(c.look_at)}")
    if c.angle is not None:
        out.append(f"{INDENT}angle {num(c.angle)}")
    if c.up is not None:  # absent matters to an orthographic camera's size
        out.append(f"{INDENT}up {vec(c.up)}")
    if c.right is not None:
        out.append(f"{INDENT}right {vec(c.right)}")
    out.append(f"{INDENT}sky {vec(c.sky)}")
    out.append(f"{INDENT}direction {vec(c.direction)}")
    out += ["}", ""]
    for light in scene.lights:
        out += _light(light) + [""]
    for m in scene.materials:
        out.append(f"material {m.name} {{")
        out += [INDENT + line for line in _material_body(m)]
        out += ["}", ""]
    for obj in scene.objects:
        out += _object(obj, 0) + [""]
    return "\n".join(out).rstrip() + "\n"


def _light(light) -> list[str]:
    lines = [f"light {light.kind} {{",
             f"{INDENT}location {vec(light.location)}",
             f"{INDENT}color {rgb(light.color)}"]
    if light.kind in ("spot", "parallel"):
        lines.append(f"{INDENT}point_at {vec(light.point_at)}")
    if light.kind == "spot":
        lines += [f"{INDENT}radius {num(light.radius)}", f"{INDENT}falloff {num(light.falloff)}",
                  f"{INDENT}tightness {num(light.tightness)}"]
    if light.kind == "area":
        lines += [f"{INDENT}axis1 {vec(light.axis1)}", f"{INDENT}axis2 {vec(light.axis2)}",
                  f"{INDENT}samples {light.size1} {light.size2}",
                  f"{INDENT}jitter {onoff(light.jitter)}", f"{INDENT}seed {light.seed}"]
    lines.append(f"{INDENT}shadowless {onoff(light.shadowless)}")
    if light.fade_distance > 0:
        lines.append(f"{INDENT}fade_distance {num(light.fade_distance)}")
    lines.append(f"{INDENT}fade_power {num(light.fade_power)}")
    return lines + ["}"]


def _transforms(ts) -> list[str]:
    out = []
    for t in ts:
        if isinstance(t, Translate):
            out.append(f"translate {vec(t.v)}")
        elif isinstance(t, Rotate):
            out.append(f"rotate {vec(t.v)}")
        elif isinstance(t, Scale):
            out.append(f"scale {vec(t.v)}")
        elif isinstance(t, Matrix):
            out.append(f"matrix {vec(t.m)}")
    return out


def _pigment(p) -> str:
    if isinstance(p, Solid):
        return color(p.color)
    if isinstance(p, Checker):
        parts = [f"pigment {_pigment(p.even)}", f"pigment {_pigment(p.odd)}"]
        return "checker { " + ", ".join(parts) + "".join(" " + t for t in _transforms(p.transforms)) + " }"
    if isinstance(p, Gradient):
        entries = " ".join(f"[{num(v)} {color(c)}]" for v, c in p.color_map)
        tail = "".join(" " + t for t in _transforms(p.transforms))
        return f"gradient {{ direction {vec(p.direction)} color_map {{ {entries} }}{tail} }}"
    assert isinstance(p, ImageMap)
    tail = "".join(" " + t for t in _transforms(p.transforms))
    return (f"image_map {{ file {_string(p.file)} interpolate {p.interpolate} "
            f"once {onoff(p.once)}{tail} }}")


def _string(s: str) -> str:
    return '"' + s + '"'


def _material_body(m: Material) -> list[str]:
    f, r, i = m.finish, m.finish.reflection, m.interior
    refl = (f"reflection {{ {rgb(r.min)}, {rgb(r.max)} fresnel {onoff(r.fresnel)} "
            f"falloff {num(r.falloff)} }}")
    finish = ["finish {",
              f"{INDENT}ambient {rgb(f.ambient)}  emission {rgb(f.emission)}",
              f"{INDENT}diffuse {num(f.diffuse)}  brilliance {num(f.brilliance)}",
              f"{INDENT}phong {num(f.phong)}  phong_size {num(f.phong_size)}",
              f"{INDENT}specular {num(f.specular)}  roughness {num(f.roughness)}",
              f"{INDENT}metallic {num(f.metallic)}",
              f"{INDENT}{refl}",
              f"{INDENT}conserve_energy {onoff(f.conserve_energy)}",
              "}"]
    fade = f" fade_distance {num(i.fade_distance)}" if i.fade_distance > 0 else ""
    interior = (f"interior {{ ior {num(i.ior)}{fade} fade_power {num(i.fade_power)} "
                f"fade_color {rgb(i.fade_color)} }}")
    return [f"pigment {_pigment(m.pigment)}"] + finish + [interior]


def _shape_params(shape) -> list[str]:
    """The parameters of a shape, one a line. A shape whose block keywords are its IR
    fields, in order, each a vector, a number or an on/off flag (sphere, plane, box,
    cylinder, cone, disc, torus, and a new kind written that way) needs no code here."""
    if isinstance(shape, (Triangle, SmoothTriangle, Prism, Mesh)):  # keywords not fields
        return _special_params(shape)
    return [f"{f.name} {_value(getattr(shape, f.name))}" for f in fields(shape)
            if f.name != "pos"]


def _value(v) -> str:
    if isinstance(v, bool):
        return onoff(v)
    if isinstance(v, tuple):
        return vec(v)
    return num(v)


def _special_params(shape) -> list[str]:
    if isinstance(shape, Triangle):
        return [f"corners {vec(shape.a)}, {vec(shape.b)}, {vec(shape.c)}"]
    if isinstance(shape, SmoothTriangle):
        return [f"corners {vec(shape.a)}, {vec(shape.b)}, {vec(shape.c)}",
                f"normals {vec(shape.na)}, {vec(shape.nb)}, {vec(shape.nc)}"]
    if isinstance(shape, Prism):
        return ([f"height1 {num(shape.height1)}", f"height2 {num(shape.height2)}",
                 "points { " + ", ".join(vec(p) for p in shape.points) + " }"]
                + (["conic_sweep"] if shape.conic else []) + (["open"] if shape.open else []))
    assert isinstance(shape, Mesh)
    flat = ["flat"] if shape.flat else []
    if shape.file is not None:
        return [f"file {_string(shape.file)}"] + flat
    lines = ["vertices { " + ", ".join(vec(v) for v in shape.vertices) + " }",
             "faces { " + ", ".join(vec(f) for f in shape.faces) + " }"]
    if shape.normals:
        lines.append("normals { " + ", ".join(vec(n) for n in shape.normals) + " }")
    return lines + flat


def _object(obj: Object, depth: int) -> list[str]:
    pad = INDENT * depth
    kind = shape_kind(obj.shape)
    lines = [f"{pad}{kind} {{"]
    inner = pad + INDENT
    if isinstance(obj.shape, Csg):
        for child in obj.shape.children:
            lines += _object(child, depth + 1)
    else:
        lines += [inner + p for p in _shape_params(obj.shape)]
    m = obj.material
    if m is not None:
        if m.name is not None:
            lines.append(f"{inner}material {m.name}")
        else:  # its parts, not `material { ... }`: a level deeper would refuse a pigment
            # nested to the limit (MAX_NESTING) that the source was allowed
            lines += [inner + line for line in _material_body(m)]
    lines += [inner + t for t in _transforms(obj.transforms)]
    if obj.inverse:
        lines.append(f"{inner}inverse")
    if obj.no_shadow:
        lines.append(f"{inner}no_shadow")
    return lines + [f"{pad}}}"]
