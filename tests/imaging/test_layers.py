"""OpenEXR layers and parts: --layer picks R/G/B(/A) by name; a lone Y channel is grey."""

from __future__ import annotations

import numpy as np
import pytest

from specsource.colourspace.linearisation import linearise
from specsource.errors import OptionError
from specsource.imaging.decode import read_image
from specsource.imaging.layers import list_layers

H, W = 4, 5


def _write(path, channels: dict[str, np.ndarray]) -> None:
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {k: np.ascontiguousarray(v) for k, v in channels.items()}).write(str(path))


def _plane(v: float, dtype=np.float32) -> np.ndarray:
    return np.full((H, W), v, dtype)


@pytest.fixture
def layered(tmp_path):
    path = tmp_path / "layers.exr"
    names = ["R", "G", "B", "A", "diffuse.R", "diffuse.G", "diffuse.B", "diffuse.A",
             "spec.R", "spec.G", "spec.B", "Z"]  # fmt: skip
    _write(path, {n: _plane(0.1 * (i + 1)) for i, n in enumerate(names)})
    return path


def test_layers_listed_and_default_is_unnamed(layered):
    im = read_image(layered)
    assert list_layers(im) == ["", "diffuse", "spec"]
    lin = linearise(im)
    np.testing.assert_allclose(lin.rgb[0, 0], np.array([0.1, 0.2, 0.3]) * 1, atol=1e-6)
    assert lin.alpha_mode == "premultiplied" and "channels " in " ".join(lin.warnings)


@pytest.mark.parametrize(
    ("layer", "rgb", "alpha"),
    [("diffuse", [0.5, 0.6, 0.7], 0.8), ("spec", [0.9, 1.0, 1.1], 0.4)],
)
def test_layer_picked_by_channel_names(layered, layer, rgb, alpha):
    im = read_image(layered, layer=layer)
    assert im.metadata["specsource:layer"] == layer
    assert im.channel_names == ("R", "G", "B", "A")
    np.testing.assert_allclose(im.pixels[0, 0], [*rgb, alpha], atol=1e-6)
    lin = linearise(read_image(layered), layer=layer)
    assert lin.layer == layer
    np.testing.assert_allclose(lin.rgb[0, 0], rgb, atol=1e-6)  # premultiplied: kept
    # Chosen at decode: the same colours; the layer's name is accepted again, no other.
    for chosen in (linearise(im), linearise(im, layer=layer)):
        assert chosen.layer == layer
        np.testing.assert_array_equal(chosen.rgb, lin.rgb)
    with pytest.raises(OptionError, match=r"^--layer: no layer '' in .* as decoded"):
        linearise(im, layer="")


def test_unknown_layer_lists_the_layers(layered):
    with pytest.raises(OptionError) as info:
        read_image(layered, layer="normals")
    assert str(info.value) == (
        f"--layer: no layer 'normals' in {layered}; expected one of '', 'diffuse', 'spec'"
    )


def test_only_named_layers_needs_a_choice(tmp_path):
    path = tmp_path / "two.exr"
    _write(path, {f"{layer}.{c}": _plane(v) for layer, v in (("a", 1.0), ("b", 2.0))
                  for c in "RGB"})  # fmt: skip
    with pytest.raises(OptionError, match=r"^--layer: .* has several layers \('a', 'b'\)"):
        linearise(read_image(path))
    assert linearise(read_image(path), layer="b").rgb[0, 0].tolist() == [2, 2, 2]


def test_single_layer_is_used_without_asking(tmp_path):
    path = tmp_path / "one.exr"
    _write(
        path, {f"beauty.{c}": _plane(v) for c, v in zip("RGBA", (0.2, 0.4, 0.6, 1.0), strict=True)}
    )
    lin = linearise(read_image(path))
    assert lin.layer == "beauty" and lin.alpha_mode == "premultiplied"
    np.testing.assert_allclose(lin.rgb[0, 0], [0.2, 0.4, 0.6], atol=1e-6)


def test_single_y_channel_is_grey(tmp_path):
    path = tmp_path / "y.exr"
    _write(path, {"Y": _plane(0.75, np.float16)})
    im = read_image(path)
    assert im.channel_names == ("Y",) and im.bit_depth == 16
    lin = linearise(im)
    np.testing.assert_allclose(lin.rgb, 0.75, atol=1e-7)


def test_multipart_parts_by_name(tmp_path):
    import OpenEXR

    path = tmp_path / "multi.exr"
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    parts = [
        OpenEXR.Part(header, {"RGB": np.full((H, W, 3), 1.0, np.float32)}, "beauty"),
        OpenEXR.Part(dict(header), {"RGB": np.full((H, W, 3), 2.0, np.float32)}, "albedo"),
    ]
    OpenEXR.File(parts).write(str(path))
    assert read_image(path).frames == 2
    albedo = read_image(path, layer="albedo")
    assert albedo.pixels[0, 0].tolist() == [2, 2, 2]
    # The part is chosen when decoding; linearise accepts the part's name again.
    assert linearise(albedo).rgb[0, 0].tolist() == [2, 2, 2]
    assert linearise(albedo, layer="albedo").rgb[0, 0].tolist() == [2, 2, 2]
    assert linearise(read_image(path), layer="beauty").rgb[0, 0].tolist() == [1, 1, 1]


def test_linearise_never_reads_files(tmp_path):
    import OpenEXR

    path = tmp_path / "multi.exr"
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    parts = [
        OpenEXR.Part(header, {"RGB": np.full((H, W, 3), 1.0, np.float32)}, "beauty"),
        OpenEXR.Part(dict(header), {"RGB": np.full((H, W, 3), 2.0, np.float32)}, "albedo"),
    ]
    OpenEXR.File(parts).write(str(path))
    # Another part is not in the decoded image: the decode stage chooses parts.
    with pytest.raises(
        OptionError, match=r"^--layer: no layer 'albedo' in .*; expected one of ''$"
    ):
        linearise(read_image(path), layer="albedo")
    with pytest.raises(TypeError, match="expected a decoded Image, got PosixPath"):
        linearise(path)
