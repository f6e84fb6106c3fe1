"""Layers of multi-channel images (OpenEXR ``diffuse.R``, ``spec.G``...): pick one as RGB(A) or grey.

A layer is the part of the channel names before the last dot (``""`` for plain
``R``/``G``/``B``/``A``/``Y``).  Within a layer, colour channels are found by name
(``R``/``G``/``B``, or ``red``/``green``/``blue``, any case), alpha is ``A`` (or
``alpha``), and a layer with a ``Y`` channel but no R/G/B is grey.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from specsource.errors import OptionError
from specsource.imaging.image import Image, spectral_only_error

__all__ = ["list_layers", "select_layer", "stored_channel_names"]

_R = ("r", "red")
_G = ("g", "green")
_B = ("b", "blue")
_A = ("a", "alpha")
_Y = ("y", "luminance", "l")


def stored_channel_names(image: Image) -> tuple[str, ...]:
    """The channel names as the file stores them (before alpha/grey renaming)."""
    stored = image.metadata.get("specsource:stored_channel_names")
    if isinstance(stored, tuple) and len(stored) == image.channels:
        return tuple(str(s) for s in stored)
    return image.channel_names


def _split(name: str) -> tuple[str, str]:
    layer, dot, base = name.rpartition(".")
    return (layer, base) if dot else ("", name)


def _groups(image: Image) -> dict[str, dict[str, int]]:
    names = stored_channel_names(image)
    groups: dict[str, dict[str, int]] = {}
    for i, name in enumerate(names):
        layer, base = _split(name)
        groups.setdefault(layer, {}).setdefault(base.casefold(), i)
    # The renamed alpha channel ("A") belongs to whichever layer stored it.
    return groups


def _pick(members: dict[str, int]) -> tuple[list[int], bool, int | None] | None:
    """(colour channel indices, grey?, alpha index) of a layer, or None without colour."""

    def find(keys: tuple[str, ...]) -> int | None:
        for k in keys:
            if k in members:
                return members[k]
        return None

    r, g, b = find(_R), find(_G), find(_B)
    a = find(_A)
    if r is not None and g is not None and b is not None:
        return [r, g, b], False, a
    y = find(_Y)
    if y is not None:
        return [y], True, a
    return None


def _chosen(image: Image) -> str | None:
    """The layer (or part) ``image`` was reduced to, or None when none was chosen."""
    chosen = image.metadata.get("specsource:layer")
    return str(chosen) if chosen is not None else None


def _part_name(image: Image) -> str:
    """The name of the sub-image (OpenEXR part) ``image`` was decoded from, ``""`` if none."""
    return str(image.metadata.get("oiio:subimagename") or "")


def list_layers(image: Image) -> list[str]:
    """Layers that hold a colour (R, G, B) or grey (Y) image, ``""`` for the unnamed one."""
    return [name for name, members in _groups(image).items() if _pick(members) is not None]


def select_layer(image: Image, layer: str | None = None) -> Image:
    """The image reduced to one layer's R, G, B (or Y) and A channels, named plainly.

    Parameters
    ----------
    image
        A decoded image.
    layer
        The layer's name (``"diffuse"`` for ``diffuse.R``...; ``""`` for the
        unnamed layer), or ``None``: the unnamed layer when it has colour, else
        the only layer that has, else the image as it is when it has no named
        layers (channels taken in order).  A spectral layer of a spectral OpenEXR
        (``"S0"``, ``"T"``: :attr:`Image.spectral
        <specsource.imaging.image.Image.spectral>`) chooses the spectra; the colour
        channels (the RGB preview) stay as they are.

    Returns
    -------
    Image
        Channels ``("R", "G", "B")`` or ``("Y",)``, plus ``"A"`` when the layer
        has alpha; ``metadata["specsource:layer"]`` names the layer.  ``image``
        itself when nothing needs to change: the image holds just that layer's
        channels already, was reduced to ``layer`` before (``layer`` is ``None``
        or the one chosen), or is the OpenEXR part named ``layer``.

    Raises
    ------
    OptionError
        ``layer`` is not in the image, or the image has several layers and none
        is unnamed (``--layer`` must choose); the message lists the layers.
        An image reduced to one layer holds no other, and another part of a
        multi-part file is not in the image: choose those when decoding
        (:func:`~specsource.imaging.decode.read_image` ``layer=``).
    ImageError
        A spectral image without colour channels (RGB stages need them; spectral mode
        converts the spectra instead), unless ``layer`` chooses its spectral layer.
    """
    cube = image.spectral
    if cube is not None and layer is not None and str(layer) in cube.components:
        return replace(image, spectral=cube.with_component(str(layer)))
    if (
        cube is not None
        and layer is None
        and not any(i != image.alpha_index for i in range(image.channels))
    ):
        raise spectral_only_error(image)
    chosen_before = _chosen(image)
    if chosen_before is not None:
        if layer is None or str(layer) == chosen_before:
            return image
        raise OptionError(
            "--layer",
            f"no layer {str(layer)!r} in {image.path} as decoded (reduced to layer "
            f"{chosen_before!r}); decode it again with that layer",
        )
    groups = _groups(image)
    available = list_layers(image)
    part = _part_name(image)
    if layer is not None and part and str(layer) == part and part not in available:
        layer = None  # the part itself: its default layer
    if layer is None:
        if "" in available:
            chosen = ""
        elif len(available) == 1:
            chosen = available[0]
        elif not available or all(not name for name in groups):
            return image
        else:
            listed = ", ".join(repr(n) for n in available)
            raise OptionError(
                "--layer",
                f"{image.path} has several layers ({listed}) and no unnamed R, G, B; choose one",
            )
    else:
        chosen = str(layer)
        if chosen not in available:
            listed = ", ".join(repr(n) for n in available) or "none with R, G, B or Y channels"
            if cube is not None:
                spectral = ", ".join(repr(c) for c in cube.components)
                listed = f"{listed} or the spectral layers {spectral}" if available else spectral
            raise OptionError(
                "--layer", f"no layer {chosen!r} in {image.path}; expected one of {listed}"
            )
    picked = _pick(groups[chosen])
    assert picked is not None
    colour, grey, alpha = picked
    if alpha is None and chosen:
        # EXR convention allows a layer to share the unnamed alpha.
        alpha = groups.get("", {}).get("a")
    order = [*colour, *([alpha] if alpha is not None else [])]
    names: tuple[str, ...] = ("Y",) if grey else ("R", "G", "B")
    names = (*names, "A") if alpha is not None else names
    if order == list(range(image.channels)) and names == image.channel_names:
        return image
    metadata = dict(image.metadata)
    metadata["specsource:layer"] = chosen
    stored = stored_channel_names(image)
    metadata["specsource:kept_channels"] = tuple(stored[i] for i in order)
    metadata.pop("specsource:stored_channel_names", None)
    pixels = np.ascontiguousarray(image.pixels[..., order])
    return replace(image, pixels=pixels, channel_names=names, metadata=metadata)
