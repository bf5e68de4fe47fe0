"""POV-Ray's camera rules where whitted used to differ (each also a validation scene against
POV-Ray in goldens/camera_*.scene): angle on an orthographic camera, a camera without
look_at, an orthographic camera sized from |look_at - location|."""

import numpy as np

import lang
from lang.fmt import format_scene
from lang.pov import to_pov
from renderer.pack import camera_basis

BODY = "\nlight point { location <0, 5, -5> }\nsphere { center 0 radius 1 }\n"


def cam(text):
    return lang.parse_text(text + BODY).camera


def test_a_camera_without_look_at_looks_along_direction():
    c = cam("camera { location <0, 1, -5> direction <0.2, -0.1, 1> }")
    assert c.look_at is None and c.up is None
    d, r, u = camera_basis(c, 160, 120)
    assert np.allclose(d, (0.2, -0.1, 1)) and np.allclose(r, (4 / 3, 0, 0))
    text = to_pov(lang.parse_text("camera { location <0, 1, -5> direction <0.2, -0.1, 1> }"
                                  + BODY), 160, 120)[0]
    assert "look_at" not in text
    again = lang.parse_text(format_scene(lang.parse_text(
        "camera { location <0, 1, -5> direction <0.2, -0.1, 1> }" + BODY)))
    assert again.camera.look_at is None


def test_angle_applies_to_an_orthographic_camera():
    c = cam("camera { orthographic location <0, 0, -6> look_at 0 angle 40 }")
    d, r, u = camera_basis(c, 160, 120)
    dl = (4 / 3) / np.tan(np.radians(20)) / 2
    assert np.isclose(np.linalg.norm(d), dl)
    assert np.isclose(np.linalg.norm(r), 4 / 3 * 6 / dl)  # scaled by |look_at - loc| / |d|
    assert np.isclose(np.linalg.norm(u), 6 / dl)


def test_an_orthographic_camera_without_up_or_right_is_sized_by_its_distance():
    c = cam("camera { orthographic location <0, 0, -6> look_at 0 }")
    d, r, u = camera_basis(c, 160, 120)
    assert np.isclose(np.linalg.norm(r), 8) and np.isclose(np.linalg.norm(u), 6)
    given = cam("camera { orthographic location <0, 0, -6> look_at 0 up <0, 2, 0> }")
    assert np.isclose(np.linalg.norm(camera_basis(given, 160, 120)[2]), 2)  # not scaled
    text = to_pov(lang.parse_text("camera { orthographic location <0, 0, -6> look_at 0 }"
                                  + BODY), 160, 120)[0]
    assert "right <8, 0, 0>" in text and "up <0, 6, 0>" in text  # written scaled


def test_orthographic_angle_of_180_is_refused():
    import pytest
    with pytest.raises(lang.SceneError, match="'angle' must be < 180"):
        lang.parse_text("camera { orthographic angle 180 }" + BODY)
