"""Optics as small pure functions with textbook names (pbrt's scattering.h, POV-Ray's
trace.cpp). Directions are unit tuples; `wo` points INTO the surface, as POV-Ray's V does."""

from __future__ import annotations

import math

from renderer.config import jit

# Whole exponents up to this go by repeated squaring (`power`): relative error at most about
# n ulps, under 3e-13 here, where libm's pow is within one.
WHOLE_POWER_MAX = 1024

# POV-Ray's grey weights for "how transparent is this filter colour" (RED_INTENSITY etc.).
GREY_WEIGHTS = (0.297, 0.589, 0.114)


@jit
def power(x, e):
    """x ** e for the finish's exponents (Phong size, specular 1/roughness, reflection
    falloff, brilliance, spot tightness): by repeated squaring when e is a whole number in
    [1, WHOLE_POWER_MAX], as they mostly are (libm's pow took 8 % of the classic scene's
    render), otherwise pow."""
    n = int(e) if 1.0 <= e <= WHOLE_POWER_MAX else 0
    if n == 0 or n != e:
        return x ** e
    r = 1.0
    while True:
        if n & 1:
            r *= x
        n >>= 1
        if n == 0:
            return r
        x *= x


@jit
def transmitted(pig):
    """The light a pigment (r, g, b, filter, transmit) lets through, per channel: the colour
    times filter, plus transmit (POV-Ray's `pigment * filter + transmit`)."""
    return (pig[0] * pig[3] + pig[4], pig[1] * pig[3] + pig[4], pig[2] * pig[3] + pig[4])


@jit
def reflect(v, n):
    """Mirror the incoming direction v about the normal n: v - 2 (v.n) n."""
    k = 2.0 * (v[0] * n[0] + v[1] * n[1] + v[2] * n[2])
    return (v[0] - k * n[0], v[1] - k * n[1], v[2] - k * n[2])


@jit
def refract(v, n, eta):
    """Heckbert's refraction of v (into the surface) through n (facing v's origin) with
    eta = n_incident / n_transmitted. Returns (tir, direction): one sin^2 test decides
    total internal reflection, and the root is taken of that same clamped quantity."""
    cos_i = -(v[0] * n[0] + v[1] * n[1] + v[2] * n[2])
    cos_i = min(1.0, max(-1.0, cos_i))
    sin2_t = eta * eta * (1.0 - cos_i * cos_i)
    if sin2_t >= 1.0:
        return True, v
    cos_t = math.sqrt(max(0.0, 1.0 - sin2_t))
    k = eta * cos_i - cos_t
    return False, (eta * v[0] + k * n[0], eta * v[1] + k * n[1], eta * v[2] + k * n[2])


@jit
def fr_dielectric(cos_i, n):
    """POV-Ray's exact unpolarised dielectric Fresnel reflectance; n = n_t / n_i, cos_i >= 0.
    Returns 1 past the critical angle."""
    cos_i = min(1.0, max(0.0, cos_i))
    g2 = n * n + cos_i * cos_i - 1.0
    if g2 <= 0.0:
        return 1.0
    g = math.sqrt(g2)
    a = (g - cos_i) / (g + cos_i)
    b = (cos_i * (g + cos_i) - 1.0) / (cos_i * (g - cos_i) + 1.0)
    f = 0.5 * a * a * (1.0 + b * b)
    return min(1.0, max(0.0, f))


@jit
def schlick(cos_i, r0):
    """Schlick's approximation R0 + (1 - R0)(1 - cos)^5 (POV-Ray: reflection {R0, 1 falloff 5})."""
    c = 1.0 - min(1.0, max(0.0, cos_i))
    return r0 + (1.0 - r0) * c * c * c * c * c


@jit
def fade(depth, fade_distance, fade_power):
    """POV-Ray's distance fade factor 2 / (1 + (d/fd)^p) for lights (2 at distance 0)."""
    return 2.0 / (1.0 + (depth / fade_distance) ** fade_power)


@jit
def interior_fade(depth, fade_distance, fade_power, fade_color):
    """Attenuation of light travelling `depth` inside an interior (POV-Ray's two forms)."""
    x = depth / fade_distance
    if fade_power >= 1000.0:
        return (math.exp(-(1.0 - fade_color[0]) * x), math.exp(-(1.0 - fade_color[1]) * x),
                math.exp(-(1.0 - fade_color[2]) * x))
    k = 1.0 / (1.0 + x ** fade_power)
    return (fade_color[0] + (1.0 - fade_color[0]) * k, fade_color[1] + (1.0 - fade_color[1]) * k,
            fade_color[2] + (1.0 - fade_color[2]) * k)


@jit
def grey(c):
    """POV-Ray's scalar transparency of a filter colour, min(1, |weighted sum|)."""
    return min(1.0, abs(GREY_WEIGHTS[0] * c[0] + GREY_WEIGHTS[1] * c[1] + GREY_WEIGHTS[2] * c[2]))


@jit
def metallic_fresnel(cos_x):
    """POV-Ray's empirical metallic Fresnel term F(x), x = acos(cos)/(pi/2)."""
    x = math.acos(min(1.0, max(-1.0, cos_x))) / (0.5 * math.pi)
    f = 0.014567225 / ((x - 1.12) * (x - 1.12)) - 0.011612903
    return min(1.0, max(0.0, f))


@jit
def cubic_spline(lo, hi, x):
    """POV-Ray's spotlight edge: 0 below lo, 1 at or above hi, (3 - 2t) t^2 between."""
    if x < lo:
        return 0.0
    if x >= hi:
        return 1.0
    t = (x - lo) / (hi - lo)
    return (3.0 - 2.0 * t) * t * t
