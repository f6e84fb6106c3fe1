"""Every pixel's projected solid angle, computed before the pixels are known.

``F_p`` needs only the scene, the target and the image size.  A job that converts the whole
image starts it on a background thread (:class:`~specsource.parallel.background.Background`)
as soon as the image is decoded, so that it runs on the core that linearising and upsampling
leave idle; the allocate stage then multiplies it by each pixel's radiance and area
(:func:`~specsource.sampling.geometric.power_from_solid_angles`, the same bits as
:func:`~specsource.sampling.geometric.pixel_power`).  This module imports nothing heavy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from specsource.geometry import Scene, Target

__all__ = ["EarlySolidAngles"]


class EarlySolidAngles:
    """:func:`~specsource.sampling.geometric.pixel_solid_angles` on a background thread.

    Parameters
    ----------
    scene, target
        The geometry of the whole image.
    width, height
        The image size, pixels.
    """

    def __init__(self, scene: Scene, target: Target, width: int, height: int) -> None:
        from specsource.parallel.background import Background
        from specsource.sampling.geometric import pixel_solid_angles

        self.scene = scene
        self.shape = (int(height), int(width))
        w, h = int(width), int(height)
        self._job: Any = Background(
            lambda: pixel_solid_angles(scene, target, w, h, workers=1),
            name="specsource-solid-angles",
        )

    def result_for(self, scene: Scene, shape: tuple[int, ...]) -> np.ndarray | None:
        """The solid angles, if computed and for this scene and ``(H, W)`` (else None)."""
        values = self._job.result()
        if scene != self.scene or tuple(shape[:2]) != self.shape:
            return None
        return values
