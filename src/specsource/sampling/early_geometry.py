"""Every pixel's projected solid angle, computed before the pixels are known.

``F_p`` needs only the scene, the target and the image size.  A job that converts the whole
image starts it on a background thread as soon as the image is decoded, so that it runs on
the core that linearising and upsampling leave idle; the allocate stage then multiplies it
by each pixel's radiance and area (:func:`~specsource.sampling.geometric.power_from_solid_angles`,
the same bits as :func:`~specsource.sampling.geometric.pixel_power`).  The work is split in
blocks: the allocate stage takes the blocks still left beside the thread, so it never waits
longer than the two cores take for the rest.  This module imports nothing heavy.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from specsource.geometry import Scene, Target

__all__ = ["EarlySolidAngles"]


class EarlySolidAngles:
    """:func:`~specsource.sampling.geometric.pixel_solid_angles`, started on a daemon thread.

    Parameters
    ----------
    scene, target
        The geometry of the whole image.
    width, height
        The image size, pixels.
    """

    def __init__(self, scene: Scene, target: Target, width: int, height: int) -> None:
        import numpy as np

        from specsource.sampling.geometric import SOLID_ANGLE_BLOCK

        self.scene, self.target = scene, target
        self.shape = (int(height), int(width))
        self._out = np.empty(int(width) * int(height))
        self._blocks = -(-self._out.size // SOLID_ANGLE_BLOCK)
        self._next = 0
        self._failed = False
        self._lock = threading.Lock()
        self._thread = threading.Thread(
            target=self._work, name="specsource-solid-angles", daemon=True
        )
        self._thread.start()

    def _work(self) -> None:
        """Compute blocks until none is left (on the thread, and on the caller's at the end)."""
        from specsource.sampling.geometric import SOLID_ANGLE_BLOCK, fill_pixel_solid_angles

        h, w = self.shape
        while True:
            with self._lock:
                i = self._next
                self._next += 1
            if i >= self._blocks or self._failed:
                return
            a = i * SOLID_ANGLE_BLOCK
            try:
                fill_pixel_solid_angles(
                    self.scene,
                    self.target,
                    w,
                    h,
                    self._out,
                    a,
                    min(a + SOLID_ANGLE_BLOCK, self._out.size),
                )
            except Exception:  # the allocate stage computes them itself
                self._failed = True
                return

    def result_for(self, scene: Scene, shape: tuple[int, ...]) -> np.ndarray | None:
        """The solid angles, if they are this scene's and ``(H, W)``'s (else None): the
        blocks still left are computed on this thread beside the background one."""
        if scene != self.scene or tuple(shape[:2]) != self.shape:
            with self._lock:
                self._next = self._blocks  # stop: they are not needed
            self._thread.join()
            return None
        self._work()
        self._thread.join()
        return None if self._failed else self._out
