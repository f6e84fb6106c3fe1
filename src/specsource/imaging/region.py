"""The part of the picture that becomes the source: crop (``--crop``) and downsample (``--downsample``).

Both act on pixel arrays and the :class:`~specsource.geometry.Scene` they depict, and keep
every pixel where it was in the scene: a crop is the scene's matching part, and a
downsampled pixel covers exactly the ``f × f`` pixels it averages.

=======================  ===============================================================
:func:`crop_scene`       the part of a scene that a pixel rectangle of the image covers
:func:`crop_region`      pixels, their per-pixel companion (alpha, mask) and scene, cropped
:func:`downsample`       ``f × f`` block means in linear light; incomplete edge blocks dropped
=======================  ===============================================================
"""

from __future__ import annotations

from typing import Any, overload

import numpy as np
import numpy.typing as npt

from specsource.errors import OptionError
from specsource.geometry import Scene

__all__ = ["Crop", "crop_region", "crop_scene", "downsample"]

#: A pixel rectangle ``(x, y, w, h)``: columns ``x`` to ``x + w - 1``, rows ``y`` to ``y + h - 1``.
Crop = tuple[int, int, int, int]


def crop_scene(scene: Scene, nx: int, ny: int, crop: Crop) -> Scene:
    """The part of ``scene`` that pixels ``x..x+w, y..y+h`` of an ``nx × ny`` image cover.

    Parameters
    ----------
    scene
        The scene the whole image depicts.
    nx, ny
        The image's width and height in pixels.
    crop
        ``(x, y, w, h)``: left column, top row, width and height in pixels.

    Returns
    -------
    Scene
        Width and height scaled by ``w / nx`` and ``h / ny``, centred on the centre of the
        rectangle, same normal and up: pixel ``(i, j)`` of the crop covers what pixel
        ``(y + i, x + j)`` covered.

    Raises
    ------
    OptionError
        ``--crop``: the rectangle reaches outside the image.
    """
    x, y, w, h = crop
    if x + w > nx or y + h > ny:
        raise OptionError("--crop", f"{x},{y},{w},{h} reaches outside the {nx} x {ny} image")
    centre = scene.pixel_points_mm(
        nx, ny, np.array([y]), np.array([x]), np.array([w / 2]), np.array([h / 2])
    )[0]
    return Scene(
        width_mm=scene.width_mm * w / nx,
        height_mm=scene.height_mm * h / ny,
        origin_mm=tuple(centre.tolist()),
        normal=scene.normal,
        up=scene.up,
    )


@overload
def crop_region(
    pixels: npt.ArrayLike, mask: None, scene: Scene, crop: Crop
) -> tuple[npt.NDArray[Any], None, Scene]: ...


@overload
def crop_region(
    pixels: npt.ArrayLike, mask: npt.ArrayLike, scene: Scene, crop: Crop
) -> tuple[npt.NDArray[Any], npt.NDArray[Any], Scene]: ...


def crop_region(
    pixels: npt.ArrayLike, mask: npt.ArrayLike | None, scene: Scene, crop: Crop
) -> tuple[npt.NDArray[Any], npt.NDArray[Any] | None, Scene]:
    """Crop pixels, their per-pixel companion and the scene to one rectangle (``--crop``).

    Parameters
    ----------
    pixels : (H, W) or (H, W, C) array_like
        Any per-pixel values (8-bit code values, linear RGB...); the image is
        ``W × H`` pixels.
    mask : (H, W) array_like or None
        A per-pixel companion cropped alike (alpha, the emitting-pixel mask), or None.
    scene
        The scene the whole image depicts.
    crop
        ``(x, y, w, h)`` in pixels (see :func:`crop_scene`).

    Returns
    -------
    pixels : (h, w) or (h, w, C) ndarray
        A view of the rectangle.
    mask : (h, w) ndarray or None
        A view of the rectangle, or None.
    scene : Scene
        The part of the scene the rectangle covers (:func:`crop_scene`).

    Raises
    ------
    OptionError
        ``--crop``: the rectangle reaches outside the image.
    """
    values = np.asarray(pixels)
    ny, nx = values.shape[:2]
    cropped = crop_scene(scene, nx, ny, crop)
    x, y, w, h = crop
    part = None if mask is None else np.asarray(mask)[y : y + h, x : x + w]
    return values[y : y + h, x : x + w], part, cropped


def downsample(
    rgb: npt.ArrayLike, mask: npt.ArrayLike, scene: Scene, factor: int
) -> tuple[npt.NDArray[np.floating[Any]], npt.NDArray[np.bool_], Scene]:
    """Average ``factor × factor`` blocks of linear RGB (``--downsample``).

    Parameters
    ----------
    rgb : (H, W, 3) array_like of float
        Linear RGB (light adds linearly, so block means keep the power).
    mask : (H, W) array_like of bool
        Pixels that emit; the others count as black in the means.
    scene
        The scene the image depicts.
    factor
        Block side in pixels (1 or more).

    Returns
    -------
    rgb : (H // factor, W // factor, 3) ndarray of float
        Block means, same floating dtype as ``rgb``.  The incomplete blocks at the right
        and bottom edges are dropped.
    mask : (H // factor, W // factor) ndarray of bool
        Blocks with an emitting pixel and a mean above zero.
    scene : Scene
        The scene shrunk with the dropped edges, so that block ``(I, J)`` covers exactly
        the pixels it averages.

    Raises
    ------
    OptionError
        ``--downsample``: ``factor`` is larger than the image.
    """
    f = factor
    values, emitting = np.asarray(rgb), np.asarray(mask, dtype=bool)
    hh, ww = values.shape[0] // f, values.shape[1] // f
    if hh == 0 or ww == 0:
        raise OptionError(
            "--downsample", f"{f} is larger than the {values.shape[1]} x {values.shape[0]} image"
        )
    scene = crop_scene(scene, values.shape[1], values.shape[0], (0, 0, ww * f, hh * f))
    lit = emitting[: hh * f, : ww * f]
    block = np.where(lit[..., None], values[: hh * f, : ww * f], 0.0)
    out = block.reshape(hh, f, ww, f, 3).mean(axis=(1, 3))
    return out, lit.reshape(hh, f, ww, f).any(axis=(1, 3)) & (out.max(axis=2) > 0), scene
