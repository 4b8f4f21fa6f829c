"""Contact sheets: a grid of images with optional labels under each, as one uint8 array (Pillow draws text).

Used by ``facerender sheet`` and by the figures for the paper. Labels use the OpenSans font bundled with
pyrender (it has the algebra's "Ω"), so output depends only on the inputs and the Pillow/pyrender versions.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .errors import FacerenderError


class SheetError(FacerenderError, ValueError):
    """Bad input to a contact sheet: no images, wrong dtype/shape, labels not matching the images."""


def font_path() -> str | None:
    """pyrender's bundled OpenSans Regular (has Greek, so "Ω" prints), found without importing pyrender."""
    import importlib.util
    import os

    spec = importlib.util.find_spec("pyrender")
    if spec is None or not spec.origin:
        return None
    path = os.path.join(os.path.dirname(spec.origin), "fonts", "OpenSans-Regular.ttf")
    return path if os.path.exists(path) else None


def _font(size: int):
    from PIL import ImageFont

    path = font_path()
    if path is not None:
        return ImageFont.truetype(path, size)
    try:  # pragma: no cover - pyrender always ships its fonts
        return ImageFont.load_default(size=size)
    except TypeError:  # pragma: no cover - older Pillow
        return ImageFont.load_default()


def _fit_label(draw, text: str, font, width: int) -> str:
    """``text`` shortened with an ellipsis until it fits ``width`` pixels."""
    if draw.textlength(text, font=font) <= width:
        return text
    lo, hi = 0, len(text)
    while lo < hi:  # longest prefix that fits with "…"
        mid = (lo + hi + 1) // 2
        if draw.textlength(text[:mid] + "…", font=font) <= width:
            lo = mid
        else:
            hi = mid - 1
    return text[:lo] + "…"


def make_sheet(images: Sequence[np.ndarray], labels: Sequence[str] | None = None, cols: int | None = None,
               pad: int = 8, background: tuple[int, int, int] = (255, 255, 255),
               label_color: tuple[int, int, int] = (20, 20, 20), font_size: int | None = None,
               title: str | None = None) -> np.ndarray:
    """Arrange ``images`` (uint8 (H, W, 3) or (H, W, 4)) in a grid and return the sheet as (H, W, 3) uint8.

    ``cols`` defaults to a near-square grid; cells are as large as the largest image, each image centred
    in its cell (RGBA composited over ``background``). ``labels`` (one per image) go under the images,
    shortened with "…" when too wide; ``title`` goes on top.
    """
    from PIL import Image, ImageDraw

    if len(images) == 0:
        raise SheetError("a contact sheet needs at least one image")
    arrays = []
    for i, im in enumerate(images):
        a = np.asarray(im)
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
            raise SheetError(f"image {i} must be uint8 (H, W, 3) or (H, W, 4), not {a.dtype} {a.shape}")
        arrays.append(a)
    if labels is not None:
        labels = [str(x) for x in labels]
        if len(labels) != len(arrays):
            raise SheetError(f"{len(labels)} labels for {len(arrays)} images")
    n = len(arrays)
    if cols is None:
        cols = math.ceil(math.sqrt(n))
    if not isinstance(cols, int) or cols < 1:
        raise SheetError(f"cols must be a positive integer, not {cols!r}")
    cols = min(cols, n)
    rows = math.ceil(n / cols)
    if pad < 0:
        raise SheetError(f"pad must not be negative, not {pad}")
    cell_w = max(a.shape[1] for a in arrays)
    cell_h = max(a.shape[0] for a in arrays)
    fsize = font_size or max(10, min(32, cell_w // 14))
    font = _font(fsize)
    label_h = int(round(fsize * 1.5)) if labels is not None else 0
    title_h = int(round(fsize * 1.9)) if title else 0
    width = cols * cell_w + (cols + 1) * pad
    height = title_h + rows * (cell_h + label_h) + (rows + 1) * pad
    sheet = Image.new("RGB", (width, height), tuple(int(c) for c in background))
    draw = ImageDraw.Draw(sheet)
    if title:
        text = _fit_label(draw, title, font, width - 2 * pad)
        draw.text((width / 2, pad + title_h / 2), text, fill=tuple(label_color), font=font, anchor="mm")
    for i, a in enumerate(arrays):
        r, c = divmod(i, cols)
        x0 = pad + c * (cell_w + pad)
        y0 = title_h + pad + r * (cell_h + label_h + pad)
        img = Image.fromarray(a)
        ox, oy = x0 + (cell_w - a.shape[1]) // 2, y0 + (cell_h - a.shape[0]) // 2
        if a.shape[2] == 4:
            sheet.paste(img.convert("RGB"), (ox, oy), mask=img.getchannel("A"))
        else:
            sheet.paste(img, (ox, oy))
        if labels is not None:
            text = _fit_label(draw, labels[i], font, cell_w)
            draw.text((x0 + cell_w / 2, y0 + cell_h + label_h / 2), text, fill=tuple(label_color), font=font,
                      anchor="mm")
    return np.asarray(sheet, dtype=np.uint8).copy()
