"""Small renders checked against closed-form values: every pixel of a lit sphere against a
plain-Python evaluation of POV-Ray's shading formula (docs/pov-semantics.md 3.3), for each finish
term and each light kind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lang import ir
from renderer import render

from test_render_helpers import camera, color, light, material, obj, scene

W, H = 40, 30
CAM_LOC = np.array([0.0, 0.0, -5.0])
ANGLE = 50.0
CENTER, RADIUS = np.array([0.0, 0.0, 0.0]), 1.2


def camera_rays():
    """Pixel-centre rays of the test camera, computed from the textbook mapping."""
    right = np.array([W / H, 0.0, 0.0])
    up = np.array([0.0, 1.0, 0.0])
    focal = np.linalg.norm(right) / math.tan(math.radians(ANGLE) / 2) / 2
    direction = np.array([0.0, 0.0, focal])
    for j in range(H):
        for i in range(W):
            x0 = (i + 0.5) / W - 0.5
            y0 = 0.5 - (j + 0.5) / H
            d = direction + x0 * right + y0 * up
            yield i, j, d / np.linalg.norm(d)


def sphere_hit(o, d):
    f = o - CENTER
    b = np.dot(f, d)
    c = np.dot(f, f) - RADIUS ** 2
    disc = b * b - c
    if disc < 0:
        return None
    t = -b - math.sqrt(disc)
    return t if t > 0 else None


def reference_image(pig, fin, lt, bg=(0.0, 0.0, 0.0)):
    """POV-Ray's single-layer shading, written out plainly (one light, nothing shadows the
    convex sphere's lit side)."""
    pig = np.array(pig, float)
    rgb, filt, trans = pig[:3], pig[3], pig[4]
    opacity = 1 - filt - trans
    out = np.zeros((H, W, 3))
    for i, j, d in camera_rays():
        t = sphere_hit(CAM_LOC, d)
        if t is None:
            out[j, i] = bg
            continue
        P = CAM_LOC + t * d
        N = (P - CENTER) / RADIUS
        ambient = np.array(fin.get("ambient", (0.1,) * 3))
        C = rgb * (ambient + np.array(fin.get("emission", (0,) * 3))) * opacity
        kind = lt["kind"]
        loc = np.array(lt["location"], float)
        if kind == "parallel":
            L = -(np.array(lt["point_at"]) - loc)
            L /= np.linalg.norm(L)
            dist = np.dot(loc - P, L)
        else:
            L = loc - P
            dist = np.linalg.norm(L)
            L /= dist
        att = 1.0
        if kind == "spot":
            sdir = np.array(lt["point_at"]) - loc
            sdir /= np.linalg.norm(sdir)
            cth = -np.dot(L, sdir)
            att = 0.0 if cth <= 0 else cth ** lt.get("tightness", 0.0)
            cr, cf = math.cos(math.radians(lt["radius"])), math.cos(math.radians(lt["falloff"]))
            if cr > 0 and cth < cr:
                if cth < cf:
                    att = 0.0
                else:
                    s = (cth - cf) / (cr - cf)
                    att *= (3 - 2 * s) * s * s
        if lt.get("fade_power", 0) > 0:
            att *= 2 / (1 + (dist / lt["fade_distance"]) ** lt["fade_power"])
        Lc = np.array(lt.get("color", (1.0, 1.0, 1.0))) * att
        cos_l = np.dot(N, L)
        if cos_l >= 1e-10 and att > 0:
            diffuse = fin.get("diffuse", 0.6) * cos_l ** fin.get("brilliance", 1.0)
            C = C + diffuse * opacity * rgb * Lc
            if not lt.get("shadowless", False):
                tint = np.ones(3)
                m = fin.get("metallic", 0.0)
                if m:
                    x = math.acos(cos_l) / (math.pi / 2)
                    F = min(1.0, max(0.0, 0.014567225 / (x - 1.12) ** 2 - 0.011612903))
                    tint = 1 + m * (1 - F) * (rgb - 1)
                R = d - 2 * np.dot(d, N) * N
                c = np.dot(R, L)
                if fin.get("phong", 0) > 0 and c > 0:
                    C = C + fin["phong"] * c ** fin.get("phong_size", 40.0) * Lc * tint
                h = (L - d) / 2
                c = np.dot(h, N) / np.linalg.norm(h)
                if fin.get("specular", 0) > 0 and c > 0:
                    C = C + fin["specular"] * c ** (1 / fin.get("roughness", 0.05)) * Lc * tint
        out[j, i] = C
    return out


def render_sphere(pig, fin, lt, **kw):
    lt = dict(lt)
    kind = lt.pop("kind")
    L = light(kind=kind, **lt)
    m = material(pig[:3], f=pig[3], t=pig[4], **fin)
    sc = scene([obj(ir.Sphere(tuple(CENTER), RADIUS), m)], [L],
               camera(tuple(CAM_LOC), (0.0, 0.0, 0.0), ANGLE), W, H, **kw)
    return render(sc, kernel="all")


POINT = dict(kind="point", location=(3.0, 4.0, -6.0))


def check(pig, fin, lt, atol=2e-6, **kw):
    img = render_sphere(pig, fin, lt, **kw)
    want = reference_image(pig, fin, lt)
    got = img.rgb.astype(np.float64)
    assert np.abs(got - want).max() < atol, np.abs(got - want).max()
    assert img.stats["nan_samples"] == 0
    return img, want


def test_diffuse_sphere_lit_from_the_eye_is_pigment_times_ambient_plus_diffuse_cos():
    pig = (0.8, 0.5, 0.2, 0.0, 0.0)
    img = render_sphere(pig, {}, dict(kind="point", location=tuple(CAM_LOC)))
    for i, j, d in camera_rays():
        t = sphere_hit(CAM_LOC, d)
        if t is None:
            assert np.all(img.rgb[j, i] == 0) and img.object_ids[j, i] == -1
            assert img.alpha[j, i] == 0
            continue
        P = CAM_LOC + t * d
        cos = np.dot((P - CENTER) / RADIUS, -d)  # light at the eye: L = -d
        want = np.array(pig[:3]) * (0.1 + 0.6 * cos)
        assert np.allclose(img.rgb[j, i], want, atol=1e-6), (i, j)
        assert img.object_ids[j, i] == 0 and img.alpha[j, i] == 1


@pytest.mark.parametrize("fin", [
    dict(ambient=(0.2, 0.1, 0.05), diffuse=0.7),
    dict(diffuse=0.5, brilliance=3.0),
    dict(phong=0.9, phong_size=20.0),
    dict(specular=0.7, roughness=0.02),
    dict(phong=0.6, phong_size=60.0, metallic=0.8),
    dict(specular=0.5, roughness=0.1, metallic=1.0),
    dict(emission=(0.3, 0.0, 0.6), ambient=(0.0, 0.0, 0.0)),
], ids=["ambient", "brilliance", "phong", "specular", "metallic_phong", "metallic_specular",
        "emission"])
def test_finish_terms(fin):
    check((0.9, 0.4, 0.3, 0.0, 0.0), fin, POINT)


def test_filtered_pigment_scales_ambient_and_diffuse_not_highlights():
    # max_trace_level 1: what is seen through the surface is black, only its own light stays.
    check((0.9, 0.4, 0.3, 0.3, 0.2), dict(phong=0.8, phong_size=30.0), POINT, max_trace_level=1)


@pytest.mark.parametrize("lt", [
    dict(kind="point", location=(-4.0, 2.0, -3.0), color=(0.5, 0.8, 1.0)),
    dict(kind="point", location=(3.0, 4.0, -6.0), fade_distance=3.0, fade_power=2.0),
    dict(kind="spot", location=(0.0, 0.0, -6.0), point_at=(0.3, 0.2, 0.0), radius=6.0,
         falloff=12.0, tightness=0.0),
    dict(kind="spot", location=(2.0, 1.0, -6.0), point_at=(0.0, 0.0, 0.0), radius=5.0,
         falloff=10.0, tightness=10.0),
    dict(kind="parallel", location=(3.0, 5.0, -4.0), point_at=(0.0, 0.0, 0.0)),
    dict(kind="point", location=(3.0, 4.0, -6.0), shadowless=True),
], ids=["point_coloured", "point_fade", "spot", "spot_tight", "parallel", "shadowless"])
def test_light_kinds(lt):
    img, want = check((0.7, 0.7, 0.7, 0.0, 0.0), dict(phong=0.5, phong_size=25.0), lt)
    assert img.rgb.max() > 0.3  # the light reaches the sphere


def test_area_light_without_occluders_shades_like_a_point_light():
    lt = dict(kind="point", location=(3.0, 4.0, -6.0))
    want = reference_image((0.7, 0.6, 0.5, 0, 0), dict(phong=0.5), lt)
    area = dict(kind="area", location=(3.0, 4.0, -6.0), axis1=(1.0, 0.0, 0.0),
                axis2=(0.0, 1.0, 0.0), size1=3, size2=3)
    img = render_sphere((0.7, 0.6, 0.5, 0, 0), dict(phong=0.5), area)
    # Away from the terminator (where the sphere shadows part of the area from itself).
    lit = want[..., 0] > 0.7 * 0.1 + 0.1
    assert lit.sum() > 100
    assert np.abs(img.rgb[lit] - want[lit]).max() < 2e-6


@pytest.mark.parametrize("n,levels", [(2, 4), (4, 16), (3, 16)])
def test_area_light_shadow_fractions_follow_povray_weights(n, levels):
    """A floor under a small blocker: each floor pixel is the unshadowed value times a sum of
    POV-Ray's sample weights (uniform quarters for 2x2, sixteenths for 4x4 and the 1:2:4
    tent of 3x3)."""
    floor = obj(ir.Plane((0.0, 1.0, 0.0), -1.0),
                material((1, 1, 1), ambient=(0, 0, 0), diffuse=1.0))
    blocker = obj(ir.Box((-1.0, 0.5, -1.0), (1.0, 0.6, 1.0)), material((1, 1, 1)))
    cam = camera((0.0, 4.0, -3.0), (0.0, -1.0, 0.0), 60.0)
    area = light((0.0, 3.0, 0.0), "area", axis1=(2.0, 0.0, 0.0), axis2=(0.0, 0.0, 2.0),
                 size1=n, size2=n)
    point = light((0.0, 3.0, 0.0))
    lit = render(scene([floor], [point], cam, W, H), kernel="all")
    shadowed = render(scene([floor, blocker], [area], cam, W, H), kernel="all")
    on_floor = shadowed.object_ids == 0
    ratio = shadowed.rgb[..., 0][on_floor] / lit.rgb[..., 0][on_floor]
    assert np.all(np.abs(ratio * levels - np.round(ratio * levels)) < 1e-6)
    assert ratio.min() < 0.5 and np.any((ratio > 0.01) & (ratio < 0.99))  # umbra, penumbra
    assert np.isclose(ratio.max(), 1.0)


def test_light_behind_the_surface_adds_nothing_not_even_a_highlight():
    lt = dict(kind="point", location=(0.0, 0.0, 8.0))  # behind the sphere
    img = render_sphere((0.7, 0.7, 0.7, 0, 0), dict(phong=1.0, phong_size=1.0), lt)
    hit = img.object_ids == 0
    assert np.allclose(img.rgb[hit], 0.07, atol=1e-7)  # ambient only


def test_background_and_alpha():
    bg = color(0.2, 0.3, 0.4)
    sc = scene([obj(ir.Sphere((0.0, 0.0, 0.0), 1.0), material((1, 1, 1)))], [light()],
               camera(), W, H, background=bg)
    img = render(sc, kernel="all")
    miss = img.object_ids == -1
    assert np.allclose(img.rgb[miss], (0.2, 0.3, 0.4))
    img_a = render(sc, kernel="all", alpha=True)
    assert np.all(img_a.rgb[miss] == 0) and np.all(img_a.alpha[miss] == 0)
    assert np.all(img_a.alpha[~miss] == 1)
