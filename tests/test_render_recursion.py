"""Recursion and transparency against POV-Ray's rules (docs/pov-semantics.md 4-5): trace-level
counting, continued rays, adc_bailout, shadows through transparent objects, interior fade,
total internal reflection, reflection forms."""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer import render

from test_render_helpers import camera, color, light, material, obj, scene

W, H = 40, 30
BG = color(0.2, 0.4, 0.8)
CAM = camera((0.0, 0.0, -5.0), (0.0, 0.0, 0.0), 40.0)


def centre(img):
    return img.rgb[H // 2, W // 2].astype(np.float64)


def test_mirror_at_max_trace_level_1_reflects_black():
    mirror = obj(ir.Sphere((0.0, 0.0, 0.0), 1.0),
                 material((1, 1, 1), ambient=(0.1, 0.1, 0.1), diffuse=0.0,
                          reflection=((1, 1, 1), (1, 1, 1), 1.0, False)))
    one = render(scene([mirror], [], CAM, W, H, background=BG, max_trace_level=1),
                 kernel="all")
    two = render(scene([mirror], [], CAM, W, H, background=BG, max_trace_level=2),
                 kernel="all")
    assert np.allclose(centre(one), 0.1)  # local colour only
    assert np.allclose(centre(two), 0.1 + np.array(BG.rgb))  # plus the background
    assert one.stats["max_trace_level_cuts"] > 0


def test_clear_nested_spheres_do_not_use_trace_levels():
    """Ten nested clear (ior 1) spheres at max_trace_level 2: the background shows through."""
    clear = material((1, 1, 1), t=1.0, ambient=(0, 0, 0), diffuse=0.0)
    spheres = [obj(ir.Sphere((0.0, 0.0, 0.0), 0.3 + 0.1 * k), clear) for k in range(10)]
    img = render(scene(spheres, [], CAM, W, H, background=BG, max_trace_level=2), kernel="all")
    assert np.allclose(centre(img), BG.rgb, atol=1e-6)
    assert img.stats["rays"]["transmitted"] > 0 and img.stats["deepest_level"] == 1


def test_adc_bailout_cuts_weak_reflections():
    weak = obj(ir.Sphere((0.0, 0.0, 0.0), 1.0),
               material((1, 1, 1), ambient=(0.1, 0.1, 0.1), diffuse=0.0,
                        reflection=((0.2, 0.2, 0.2), (0.2, 0.2, 0.2), 1.0, False)))
    cut = render(scene([weak], [], CAM, W, H, background=BG, adc_bailout=0.3), kernel="all")
    kept = render(scene([weak], [], CAM, W, H, background=BG, adc_bailout=0.1), kernel="all")
    assert np.allclose(centre(cut), 0.1)
    assert np.allclose(centre(kept), 0.1 + 0.2 * np.array(BG.rgb))
    assert cut.stats["adc_bailout_cuts"] > 0


def test_reflection_falloff_5_is_schlick():
    """reflection {R0, 1 falloff 5}: R = R0 + (1 - R0)(1 - cos)^5; at the sphere's centre
    pixel cos ~ 1, so the reflected background is weighted by ~R0."""
    r0 = 0.04
    s = obj(ir.Sphere((0.0, 0.0, 0.0), 1.0),
            material((1, 1, 1), ambient=(0, 0, 0), diffuse=0.0,
                     reflection=((r0,) * 3, (1, 1, 1), 5.0, False)))
    img = render(scene([s], [], CAM, W, H, background=color(1, 1, 1)), kernel="all")
    # The ray through the centre pixel is off-axis by a fraction of a degree.
    x0, y0 = (W // 2 + 0.5) / W - 0.5, 0.5 - (H // 2 + 0.5) / H
    f = (W / H) / math.tan(math.radians(20)) / 2
    d = np.array([x0 * W / H, y0, f])
    d /= np.linalg.norm(d)
    o = np.array([0.0, 0.0, -5.0])
    b = np.dot(o, d)
    t = -b - math.sqrt(b * b - (np.dot(o, o) - 1))
    n = o + t * d
    cos = -np.dot(d, n)
    assert np.allclose(centre(img), r0 + (1 - r0) * (1 - cos) ** 5, atol=1e-7)


def test_shadow_through_filtered_sphere_is_tinted_twice():
    floor = obj(ir.Plane((0.0, 1.0, 0.0), -1.0), material((1, 1, 1), ambient=(0, 0, 0),
                                                          diffuse=1.0))
    tint = (1.0, 0.6, 0.3)
    glass = obj(ir.Sphere((0.0, 0.0, 0.0), 0.5), material(tint, f=1.0))
    cam = camera((-2.0, 4.0, -3.0), (-0.8, -1.0, 0.0), 40.0)
    lt = light((6.0, 10.0, 0.0))  # the shadow falls beside the sphere, in view
    with_glass = render(scene([floor, glass], [lt], cam, W, H), kernel="all")
    without = render(scene([floor], [lt], cam, W, H), kernel="all")
    on_floor = (with_glass.object_ids == 0)
    ratio = with_glass.rgb[on_floor] / without.rgb[on_floor]
    shadowed = ratio[:, 2] < 0.99
    assert shadowed.sum() > 5
    # Every shadowed point's light crossed the sphere's two surfaces: tint squared.
    assert np.allclose(ratio[shadowed], np.array(tint) ** 2, atol=1e-6)


def test_interior_fade_on_the_exit_surface():
    """A clear (transmit 1, ior 1) sphere with fade: each pixel is the background times
    1 / (1 + (chord / fade_distance)^fade_power) (fade colour black)."""
    fd, fp = 1.5, 2.0
    s = obj(ir.Sphere((0.0, 0.0, 0.0), 1.0),
            material((1, 1, 1), t=1.0, ambient=(0, 0, 0), diffuse=0.0, fade_distance=fd,
                     fade_power=fp))
    img = render(scene([s], [], CAM, W, H, background=color(1, 1, 1)), kernel="all")
    f = (W / H) / math.tan(math.radians(20)) / 2
    o = np.array([0.0, 0.0, -5.0])
    checked = 0
    for j in range(H):
        for i in range(W):
            d = np.array([((i + 0.5) / W - 0.5) * W / H, 0.5 - (j + 0.5) / H, f])
            d /= np.linalg.norm(d)
            b = np.dot(o, d)
            disc = b * b - (np.dot(o, o) - 1)
            if disc <= 1e-6:
                continue
            chord = 2 * math.sqrt(disc)
            assert np.allclose(img.rgb[j, i], 1 / (1 + (chord / fd) ** fp), atol=1e-6)
            checked += 1
    assert checked > 50


def test_total_internal_reflection_in_a_glass_box():
    """Looking into a glass cube through its front face at a steep angle, rays that reach the
    side faces are totally reflected (counted), and nothing is NaN."""
    glass = obj(ir.Box((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0)),
                material((1, 1, 1), f=1.0, ior=1.5, ambient=(0, 0, 0), diffuse=0.0),
                transforms=(ir.Rotate((0.0, 40.0, 0.0)),))
    checker = ir.Checker(ir.Solid(color(1, 1, 1)), ir.Solid(color(0, 0, 0)))
    wall = obj(ir.Plane((0.0, 0.0, -1.0), -4.0), material(pigment=checker, ambient=(1, 1, 1),
                                                         diffuse=0.0))
    img = render(scene([glass, wall], [], CAM, W, H, max_trace_level=10), kernel="all")
    assert img.stats["rays"]["total_internal_reflections"] > 0
    assert img.stats["nan_samples"] == 0


def test_camera_inside_an_object_starts_in_its_interior():
    """The camera at the centre of a clear sphere with fade: every ray leaves through the
    surface at distance R, so every pixel is the background times 1 / (1 + (R / fd)^p)."""
    R, fd, fp = 3.0, 2.0, 2.0
    s = obj(ir.Sphere((0.0, 0.0, 0.0), R),
            material((1, 1, 1), t=1.0, ambient=(0, 0, 0), diffuse=0.0, fade_distance=fd,
                     fade_power=fp))
    cam = camera((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 60.0)
    img = render(scene([s], [], cam, W, H, background=color(1, 1, 1)), kernel="all")
    assert np.allclose(img.rgb, 1 / (1 + (R / fd) ** fp), atol=1e-6)


def test_one_pass_shadows_equal_the_ordered_crossings(monkeypatch):
    """Without interior fade a shadow ray takes all its crossings in one unordered pass (the
    product of filters does not depend on order). Forcing the ordered crossing loop on the
    same scene (overlapping filters, a transparent merge, an opaque box, a filtered box in
    front of it) must give the same image."""
    from renderer import pack as P
    floor = obj(ir.Plane((0.0, 1.0, 0.0), -1.0), material((1, 1, 1), ambient=(0, 0, 0),
                                                          diffuse=1.0))
    a = obj(ir.Sphere((-0.3, 0.0, 0.0), 0.5), material((1.0, 0.6, 0.3), f=1.0))
    b = obj(ir.Sphere((0.2, 0.1, 0.1), 0.45), material((0.4, 0.9, 1.0), f=0.7, t=0.2))
    merged = obj(ir.Csg("merge", (obj(ir.Sphere((1.2, 0.0, 0.8), 0.4)),
                                  obj(ir.Sphere((1.5, 0.0, 0.8), 0.4)))),
                 material((0.9, 0.9, 0.2), f=0.8))
    opaque = obj(ir.Box((-1.6, -0.6, 0.6), (-1.1, 0.2, 1.0)), material((1, 1, 1)))
    filt = obj(ir.Box((-1.7, -0.9, -0.2), (-1.0, -0.5, 0.1)), material((0.5, 1, 0.5), t=0.6))
    cam = camera((-1.0, 4.0, -3.5), (0.0, -1.0, 0.5), 55.0)
    sc = scene([floor, a, b, merged, opaque, filt], [light((4.0, 9.0, -1.0))], cam, 64, 48)
    one_pass = render(sc, kernel="all")
    pack = P.pack

    def ordered(*args, **kwargs):
        S = pack(*args, **kwargs)
        S.settings[P.S_ORDERED_SHADOWS] = 1.0
        return S

    monkeypatch.setattr(P, "pack", ordered)
    crossings = render(sc, kernel="all")
    assert crossings.stats["rays"]["shadow"] > one_pass.stats["rays"]["shadow"]  # loop ran
    on_floor = one_pass.object_ids == 0
    tinted = (one_pass.rgb[on_floor] < 0.99 * one_pass.rgb[on_floor].max()).any(axis=1)
    assert tinted.sum() > 50
    assert np.abs(one_pass.rgb - crossings.rgb).max() <= 1e-6
