"""Optics: reflection and refraction directions, Snell's law, Fresnel bounds and limits,
and the energy terms, on random directions (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from renderer import optics as O

angles = st.floats(0.0, math.pi / 2 - 1e-9)
etas = st.floats(0.2, 4.0)


def incoming(theta, phi=0.3):
    """A unit direction INTO a surface with normal +z, at angle theta to the normal."""
    return (math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), -math.cos(theta))


N = (0.0, 0.0, 1.0)


@settings(deadline=None)  # the first call loads jitted code
@given(angles, st.floats(0, 2 * math.pi))
def test_reflect_mirrors_about_the_normal(theta, phi):
    v = incoming(theta, phi)
    r = O.reflect(v, N)
    assert np.isclose(np.linalg.norm(r), 1.0)
    assert np.isclose(r[2], -v[2]) and np.allclose(r[:2], v[:2])


@settings(deadline=None)  # the first call loads jitted code
@given(angles, etas, st.floats(0, 2 * math.pi))
@example(math.asin(1 / 1.5) * (1 - 1e-15), 1.5, 0.0)  # a hair below the critical angle
def test_refract_obeys_snell_or_reports_tir(theta, eta, phi):
    v = incoming(theta, phi)
    tir, t = O.refract(v, N, eta)
    sin_i = math.sin(theta)
    if eta * sin_i > 1.0 + 1e-12:
        assert tir
        return
    if eta * sin_i < 1.0 - 1e-12:
        assert not tir
    if tir:
        return
    assert all(math.isfinite(x) for x in t)
    assert np.isclose(np.linalg.norm(t), 1.0, atol=1e-9)
    sin_t = math.hypot(t[0], t[1])
    assert np.isclose(sin_t, eta * sin_i, atol=1e-9)  # Snell: n_i sin_i = n_t sin_t
    assert t[2] <= 0.0  # continues through the surface
    # The refracted ray stays in the plane of incidence.
    assert abs(np.dot(np.cross(v, N), t)) < 1e-9


@settings(deadline=None)  # the first call loads jitted code
@given(st.floats(0.0, math.pi / 2 - 1e-6), etas)  # (at grazing, rounding may give TIR)
def test_slab_exit_is_parallel_to_entry(theta, eta):
    v = incoming(theta)
    tir, t = O.refract(v, N, 1.0 / eta)
    if tir:
        return
    tir2, out = O.refract(t, N, eta)
    assert not tir2
    # Leaving the slab takes a square root of 1 - eta^2 sin^2, whose rounding error grows
    # as 1 / cos(theta) near grazing: allow a few ulps times that amplification.
    tolerance = 1e-12 + 4 * np.finfo(float).eps * eta * eta / math.cos(theta)
    assert np.allclose(out, v, rtol=0.0, atol=tolerance)


@settings(deadline=None)  # the first call loads jitted code
@given(st.floats(0.0, 1.0), etas)
def test_fresnel_in_unit_interval(cos_i, n):
    f = O.fr_dielectric(cos_i, n)
    assert 0.0 <= f <= 1.0


@settings(deadline=None)  # the first call loads jitted code
@given(etas)
def test_fresnel_at_normal_incidence(n):
    assert np.isclose(O.fr_dielectric(1.0, n), ((n - 1) / (n + 1)) ** 2)
    r0 = ((n - 1) / (n + 1)) ** 2
    assert np.isclose(O.schlick(1.0, r0), r0)
    assert np.isclose(O.schlick(0.0, r0), 1.0)


@settings(deadline=None)  # the first call loads jitted code
@given(st.floats(1.05, 3.0), st.floats(0.0, 1.0 - 1e-9))
def test_fresnel_is_one_past_the_critical_angle(n_inside, frac):
    """Leaving a denser medium (n = 1/n_inside < 1) past the critical angle reflects all.
    (Past it by more than rounding: at the angle itself, hypothesis found n_inside 2.015625
    where the rounded critical cosine leaves g^2 = 2e-16 and F = 1 - 2e-7, continuous.)"""
    n = 1.0 / n_inside
    crit_cos = math.sqrt(1.0 - n * n)
    cos_i = crit_cos * frac
    assert O.fr_dielectric(cos_i, n) == 1.0
    # And refraction agrees that it is total internal reflection.
    theta = math.acos(cos_i)
    if theta < math.pi / 2:
        assert O.refract(incoming(theta), N, n_inside)[0] or cos_i >= crit_cos * (1 - 1e-12)


def test_fresnel_no_nan_near_the_critical_angle():
    n = 1.0 / 1.5
    crit = math.sqrt(1.0 - n * n)
    for k in range(-1000, 1000):
        c = crit + k * 1e-16
        f = O.fr_dielectric(c, n)
        assert math.isfinite(f) and 0.0 <= f <= 1.0
        tir, t = O.refract(incoming(math.acos(min(1.0, c))), N, 1.5)
        assert all(math.isfinite(x) for x in t)


@settings(deadline=None)  # the first call loads jitted code
@given(angles, st.floats(1.1, 3.0))
def test_energy_reflected_plus_transmitted_is_one(theta, n):
    """Fresnel reflectance from both sides at reciprocal angles is equal (Stokes), so
    R + T = 1 with T = 1 - R is consistent: the transmitted fraction computed from the far
    side's reflectance equals 1 - R."""
    cos_i = math.cos(theta)
    r_front = O.fr_dielectric(cos_i, n)
    sin_t = math.sin(theta) / n
    cos_t = math.sqrt(1 - sin_t * sin_t)
    r_back = O.fr_dielectric(cos_t, 1.0 / n)
    assert np.isclose(r_front, r_back, atol=1e-9)
    assert 0.0 <= 1.0 - r_front <= 1.0


def test_fresnel_matches_textbook_polarised_average():
    n = 1.5
    for theta in np.linspace(0, 1.5, 31):
        ci = math.cos(theta)
        st_ = math.sin(theta) / n
        ct = math.sqrt(1 - st_ * st_)
        rs = ((ci - n * ct) / (ci + n * ct)) ** 2
        rp = ((n * ci - ct) / (n * ci + ct)) ** 2
        assert np.isclose(O.fr_dielectric(ci, n), 0.5 * (rs + rp), atol=1e-12)


def test_light_fade_and_interior_fade():
    assert O.fade(0.0, 5.0, 2.0) == 2.0  # POV-Ray's fade is 2 at distance 0
    assert np.isclose(O.fade(5.0, 5.0, 2.0), 1.0)
    assert np.isclose(O.fade(10.0, 5.0, 2.0), 2.0 / 5.0)
    fc = (0.2, 0.5, 1.0)
    a = O.interior_fade(0.0, 2.0, 2.0, fc)
    assert np.allclose(a, (1.0, 1.0, 1.0))
    a = O.interior_fade(1e9, 2.0, 2.0, fc)
    assert np.allclose(a, fc, atol=1e-9)
    e = O.interior_fade(2.0, 2.0, 1000.0, fc)  # the exponential form
    assert np.allclose(e, [math.exp(-(1 - c)) for c in fc])


def test_grey_uses_povray_weights():
    assert np.isclose(O.grey((1.0, 1.0, 1.0)), 1.0)
    assert np.isclose(O.grey((1.0, 0.0, 0.0)), 0.297)
    assert O.grey((5.0, 5.0, 5.0)) == 1.0


def test_metallic_fresnel_and_spot_spline():
    assert 0.0 <= O.metallic_fresnel(1.0) <= 1.0
    assert O.metallic_fresnel(0.0) > O.metallic_fresnel(1.0)
    assert O.cubic_spline(0.5, 0.8, 0.4) == 0.0
    assert O.cubic_spline(0.5, 0.8, 0.9) == 1.0
    assert np.isclose(O.cubic_spline(0.5, 0.8, 0.65), 0.5)



@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 1.0), st.integers(1, O.WHOLE_POWER_MAX))
@example(0.9999999, O.WHOLE_POWER_MAX)
@example(0.0, 1)
@example(0.5, 1)
def test_power_by_squaring_agrees_with_pow_for_whole_exponents(x, n):
    """Whole exponents go by repeated squaring: within about n ulps of the exact power (here
    against the pow of long doubles), and exact for n = 1."""
    got = O.power(x, float(n))
    exact = float(np.longdouble(x) ** n)
    assert abs(got - exact) <= 2.0 * n * np.finfo(float).eps * exact + 1e-300
    if n == 1:
        assert got == x


@given(st.floats(0.0, 1.0), st.floats(0.0, 2000.0))
def test_power_of_other_exponents_is_pow(x, e):
    if e == int(e) and 1 <= e <= O.WHOLE_POWER_MAX:
        e += 0.5
    assert O.power(x, e) == x ** e
