"""``specsource.Job`` stages beyond what tests/test_golden.py pins byte for byte."""

from __future__ import annotations

import numpy as np

import specsource
from specsource.imaging.decode import read_image


def _layered_exr(path) -> None:
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    channels = {
        f"{layer}{c}": np.full((2, 3), v, np.float32)
        for layer, v in (("", 0.25), ("diffuse.", 0.5))
        for c in "RGB"
    }
    OpenEXR.File(header, channels).write(str(path))


def test_a_decoded_image_is_linearised_with_the_configs_layer(tmp_path):
    path = tmp_path / "layers.exr"
    _layered_exr(path)
    from_file = specsource.Job(path, layer="diffuse").linear
    image = read_image(path)
    job = specsource.Job(image, layer="diffuse")
    assert job.image is image  # the whole file stays the job's image
    assert job.linear.layer == from_file.layer == "diffuse"
    np.testing.assert_array_equal(job.linear.rgb, from_file.rgb)
    np.testing.assert_allclose(job.linear.rgb, 0.5)
    assert specsource.Job(image).linear.layer == ""
    np.testing.assert_allclose(specsource.Job(image).linear.rgb, 0.25)
