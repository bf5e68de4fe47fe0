"""Helpers for the renderer's tests: build scene IR directly (no parser needed)."""

from __future__ import annotations

import dataclasses as dc

from lang import ir
from lang.defaults import CAMERA, FINISH, INTERIOR, LIGHT, SETTINGS


def color(r, g, b, f=0.0, t=0.0) -> ir.Color:
    return ir.Color(float(r), float(g), float(b), float(f), float(t))


def material(rgb=(1.0, 1.0, 1.0), f=0.0, t=0.0, pigment=None, ior=1.0, fade_distance=0.0,
             fade_power=0.0, fade_color=(0.0, 0.0, 0.0), reflection=None, **finish):
    """A material: solid pigment rgb (+ filter f, transmit t) unless `pigment` is given;
    finish keywords as in ir.Finish; reflection as (min, max, falloff, fresnel)."""
    pig = pigment if pigment is not None else ir.Solid(color(*rgb, f, t))
    fin = dc.replace(FINISH, **{k: (tuple(float(x) for x in v) if isinstance(v, tuple) else v)
                                for k, v in finish.items()})
    if reflection is not None:
        mn, mx, falloff, fresnel = reflection
        fin = dc.replace(fin, reflection=ir.Reflection(tuple(map(float, mn)),
                                                       tuple(map(float, mx)),
                                                       float(falloff), bool(fresnel)))
    inter = dc.replace(INTERIOR, ior=float(ior), fade_distance=float(fade_distance),
                       fade_power=float(fade_power), fade_color=tuple(map(float, fade_color)))
    return ir.Material(pig, fin, inter)


def light(location=(0.0, 0.0, -10.0), kind="point", **kw) -> ir.Light:
    vals = {**LIGHT, **kw, "location": tuple(map(float, location))}
    return ir.Light(kind=kind, **vals)


def camera(location=(0.0, 0.0, -5.0), look_at=(0.0, 0.0, 0.0), angle=60.0, **kw) -> ir.Camera:
    return ir.Camera(**{**CAMERA, "location": tuple(map(float, location)),
                        "look_at": tuple(map(float, look_at)), "angle": angle, **kw})


def obj(shape, mat=None, transforms=(), **kw) -> ir.Object:
    return ir.Object(shape, mat, tuple(transforms), **kw)


def scene(objects, lights=(), cam=None, width=48, height=36, **settings) -> ir.Scene:
    st = dc.replace(SETTINGS, width=width, height=height, **settings)
    return ir.Scene(settings=st, camera=cam or camera(), lights=tuple(lights),
                    objects=tuple(objects))


def classic(width=64, height=48, aa=None) -> ir.Scene:
    """The classic scene: a glass ball and a mirror ball over a checkered plane, one light."""
    checker = ir.Checker(ir.Solid(color(1, 1, 1)), ir.Solid(color(0.1, 0.1, 0.1)))
    floor = obj(ir.Plane((0.0, 1.0, 0.0), 0.0), material(pigment=checker))
    glass = obj(ir.Sphere((-1.1, 1.0, 0.0), 1.0),
                material((1, 1, 1), f=1.0, ior=1.5, ambient=(0, 0, 0), diffuse=0.0, phong=0.8,
                         phong_size=80.0, reflection=((0.04, 0.04, 0.04), (1, 1, 1), 5.0, False),
                         conserve_energy=True))
    mirror = obj(ir.Sphere((1.1, 1.0, 0.5), 1.0),
                 material((0.9, 0.9, 0.9), ambient=(0, 0, 0), diffuse=0.1, phong=0.9,
                          phong_size=120.0, reflection=((0.8, 0.8, 0.8), (0.8, 0.8, 0.8), 1.0,
                                                        False)))
    kw = {}
    if aa is not None:
        kw["antialias"] = aa
    return scene([floor, glass, mirror], [light((-5.0, 8.0, -6.0))],
                 camera((0.0, 2.0, -6.0), (0.0, 0.8, 0.0), 55.0), width, height,
                 background=color(0.2, 0.3, 0.5), **kw)
