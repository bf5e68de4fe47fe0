"""Local shading (ambient, emission, diffuse with brilliance, Phong, specular, metallic)
and the reflectivity of a surface, after POV-Ray 3.7's finish model (docs/pov-semantics.md
3)."""

from __future__ import annotations

import math

import numpy as np

from renderer.config import EPSILON
from renderer.optics import fr_dielectric, metallic_fresnel, power, reflect
from renderer.pack import (I_MAT, LF_SHADOWLESS, M_AMBIENT, M_BRILLIANCE,
                           M_DIFFUSE, M_EMISSION, M_FALLOFF, M_FRESNEL, M_METALLIC, M_PHONG,
                           M_PHONG_SIZE, M_REFL_MAX, M_REFL_MIN, M_SPECULAR, M_SPEC_EXP,
                           S_AMBIENT_LIGHT)
from renderer.vec import add, dot, hadamard, madd, max3, mul, sub

from .flags import (F_BRILLIANCE, F_EMISSION, F_FRESNEL, F_METALLIC, F_PHONG,
                    F_SHADOWLESS, F_SPECULAR, internal)
from .lights import interior_index, light_ray, light_shadow

@internal(inline='always')
def shade_local(S, prim, P, ng, N, V, pig, ilist, nint, W, cnt):
    """Ambient, emission and every light's diffuse and highlights at P (docs/pov-semantics.md 3.3):
    highlights are not multiplied by the pigment (unless metallic) nor by opacity, and a
    light with N.L < 1e-10 adds nothing at all."""
    m = S.mat_f
    mat = S.prim_i[prim, I_MAT]
    rgb = (pig[0], pig[1], pig[2])
    opacity = 1.0 - pig[3] - pig[4]
    st = S.settings
    amb = (m[mat, M_AMBIENT] * st[S_AMBIENT_LIGHT], m[mat, M_AMBIENT + 1] * st[S_AMBIENT_LIGHT + 1],
           m[mat, M_AMBIENT + 2] * st[S_AMBIENT_LIGHT + 2])
    if F_EMISSION:
        amb = add(amb, (m[mat, M_EMISSION], m[mat, M_EMISSION + 1], m[mat, M_EMISSION + 2]))
    C = mul(hadamard(rgb, amb), opacity)
    diffuse = m[mat, M_DIFFUSE]
    for l in range(S.light_i.shape[0]):
        L, dist, Lc = light_ray(S.light_f, S.light_i, np.int64(l), P)
        if max3(Lc) <= 0.0:
            continue
        cos_l = dot(N, L)
        if cos_l < EPSILON:
            continue
        shadowless = F_SHADOWLESS and S.light_f[l, LF_SHADOWLESS] != 0.0
        if not shadowless and dist > 0.0:
            Lc = hadamard(Lc, light_shadow(S, l, prim, P, ng, L, dist, ilist, nint, W, cnt))
            if max3(Lc) <= 0.0:
                continue
        # Diffuse, with brilliance.
        intensity = power(cos_l, m[mat, M_BRILLIANCE]) if F_BRILLIANCE else cos_l
        C = add(C, mul(hadamard(rgb, Lc), intensity * diffuse * opacity))
        if shadowless:
            continue  # fill lights give no highlights
        tint = (1.0, 1.0, 1.0)
        if F_METALLIC and m[mat, M_METALLIC] > 0.0:
            k = m[mat, M_METALLIC] * (1.0 - metallic_fresnel(cos_l))
            tint = (1.0 + k * (rgb[0] - 1.0), 1.0 + k * (rgb[1] - 1.0), 1.0 + k * (rgb[2] - 1.0))
        # Phong: the mirrored view ray against L.
        if F_PHONG and m[mat, M_PHONG] > 0.0:
            c = dot(reflect(V, N), L)
            size = m[mat, M_PHONG_SIZE]
            if c > 0.0 and not (size >= 60.0 and c <= 0.0008):
                C = add(C, mul(hadamard(Lc, tint), m[mat, M_PHONG] * power(c, size)))
        # Blinn specular: the half vector, exponent 1/roughness.
        if F_SPECULAR and m[mat, M_SPECULAR] > 0.0:
            h = mul(sub(L, V), 0.5)
            lh = math.sqrt(dot(h, h))
            if lh > 0.0:
                c = dot(h, N) / lh
                if c > 0.0:
                    s = m[mat, M_SPECULAR] * power(c, m[mat, M_SPEC_EXP])
                    C = add(C, mul(hadamard(Lc, tint), s))
    return C


@internal
def relative_ior_fresnel(iors, obj, ilist, nint):
    """n_t / n_i for `fresnel`, with POV-Ray's ComputeRelativeIOR quirk
    (docs/pov-semantics.md 4.6)."""
    ior = iors[obj]
    if interior_index(ilist, nint, obj) < 0:
        return ior / (iors[ilist[nint - 1]] if nint > 0 else 1.0)
    return (iors[ilist[nint - 1]] if nint > 1 else 1.0) / ior


@internal(inline='always')
def reflectivity(m, iors, mat, cos_i, obj, ilist, nint):
    """(reflectivity colour, reflected-ray weight factor) of docs/pov-semantics.md 3.4, from
    the materials `m` and the interiors' iors."""
    rmin = (m[mat, M_REFL_MIN], m[mat, M_REFL_MIN + 1], m[mat, M_REFL_MIN + 2])
    rmax = (m[mat, M_REFL_MAX], m[mat, M_REFL_MAX + 1], m[mat, M_REFL_MAX + 2])
    if F_FRESNEL and m[mat, M_FRESNEL] != 0.0:
        F = fr_dielectric(cos_i, relative_ior_fresnel(iors, obj, ilist, nint))
        r = madd(mul(rmin, 1.0 - F), rmax, F)
        return r, max3(r)
    falloff = m[mat, M_FALLOFF]
    frac = power(1.0 - cos_i, falloff)
    r = madd(mul(rmin, 1.0 - frac), rmax, frac)
    return r, max(max3(rmax), max3(rmin))
