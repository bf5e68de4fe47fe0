"""The size of the image to render: the scene's, or what the caller asked for. Given one
dimension alone, the other follows the scene's aspect ratio (as a user of `--width 100`
expects: a 640x360 scene at --width 100 is 100x56, not 100x360)."""

from __future__ import annotations


def image_size(settings, width: int | None = None, height: int | None = None
               ) -> tuple[int, int]:
    """(width, height) in pixels; a missing dimension keeps the scene's aspect ratio."""
    if width and not height:
        height = max(1, round(width * settings.height / settings.width))
    elif height and not width:
        width = max(1, round(height * settings.width / settings.height))
    return int(width or settings.width), int(height or settings.height)
