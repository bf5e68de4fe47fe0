"""The IR as stable JSON: every node is an object with its "type" first, then its fields in
declaration order, then "pos" as "file:line:col"."""

from __future__ import annotations

import dataclasses
import json

from lang.ir import Objects


def to_data(node):
    if dataclasses.is_dataclass(node):
        out = {"type": type(node).__name__}
        for f in dataclasses.fields(node):
            if f.name == "pos":
                continue
            out[f.name] = to_data(getattr(node, f.name))
        pos = getattr(node, "pos", None)
        if pos is not None and type(node).__name__ not in ("Pos", "Color"):
            out["pos"] = str(pos)
        return out
    if isinstance(node, (tuple, list, Objects)):
        return [to_data(x) for x in node]
    if isinstance(node, frozenset):
        return sorted(node)
    return node


def to_json(scene) -> str:
    data = to_data(scene)
    data["features"] = sorted(scene.features)
    return json.dumps(data, indent=2, allow_nan=False) + "\n"
