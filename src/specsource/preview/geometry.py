"""Where the verification lens sits: the lens frame, the object distance and the source grid.

The lens (ideal or real) sits at the *target plane*, where the rays are recorded.  Its
frame (all lengths mm):

* origin ``C`` — the target centre;
* axis ``ẑ_L`` — the target normal, oriented the way the rays travel (from the scene
  towards and through the target);
* up ``ŷ_L`` — the target's up vector (orthogonal to the axis), and ``x̂_L = ŷ_L × ẑ_L``.

With the manual's defaults (target normal and up ``(0,0,1)``, ``(0,1,0)``) the lens frame is
the global frame.  The *object distance* is the distance from the scene centre to the target
plane along the target normal, ``|(C − O)·n̂_a|``.

Rendered pictures are shown **as seen from the lens side, with the lens frame's up pointing
up** (the manual's irradiance maps): picture right is ``ẑ_L × ŷ_L = −x̂_L``.  With the
manual's default scene (normal ``(0,0,1)``, up ``(0,1,0)``) an imaging lens therefore shows
the picture inverted and reversed; scene up ``(0,−1,0)`` shows it upright.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from specsource.errors import OptionError, RayFileError
from specsource.geometry import Scene, Target
from specsource.rays import RayBatch

__all__ = ["RenderGeometry", "aperture_points"]

Vector = tuple[float, float, float]

_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def aperture_points(
    n: int, *, radius_mm: float | None = None, target: Target | None = None
) -> np.ndarray:
    """Deterministic, evenly spread points on an aperture, ``(n, 2)`` in its own plane (mm).

    A disk uses a Vogel (sunflower) spiral, a rectangle a regular grid of about ``n`` points.

    Parameters
    ----------
    n
        Number of points (about ``n`` for a rectangle).
    radius_mm
        Disk radius when no ``target`` is given.
    target
        A circular or rectangular target; its own (horizontal, up) coordinates are returned.
    """
    if target is not None and target.shape == "rectangle":
        w, h = float(target.width_mm), float(target.height_mm)  # type: ignore[arg-type]
        nx = max(2, round(math.sqrt(n * w / h)))
        ny = max(2, round(n / nx))
        gx = ((np.arange(nx) + 0.5) / nx - 0.5) * w
        gy = ((np.arange(ny) + 0.5) / ny - 0.5) * h
        xx, yy = np.meshgrid(gx, gy)
        return np.stack([xx.ravel(), yy.ravel()], axis=1)
    r_max = float(target.radius_mm) if target is not None else float(radius_mm or 1.0)  # type: ignore[arg-type]
    k = np.arange(n, dtype=np.float64)
    r = r_max * np.sqrt((k + 0.5) / n)
    phi = k * _GOLDEN_ANGLE
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)


def _unit(v: Any, what: str) -> np.ndarray:
    a = np.asarray(v, np.float64).reshape(-1)
    norm = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
    if a.shape != (3,) or not math.isfinite(norm) or norm == 0.0:
        raise OptionError(what, f"expected a non-zero vector X,Y,Z, got {v!r}")
    return a / norm


@dataclass(frozen=True)
class RenderGeometry:
    """The lens frame, the object distance and (when known) the source's scene and image size.

    Parameters
    ----------
    lens_center_mm
        Lens (target) centre ``C``, mm.
    lens_axis
        Direction the rays travel through the lens (any length).
    lens_up
        Up direction of the lens frame (made orthogonal to the axis).
    object_distance_mm
        Scene-to-lens distance along the axis, mm; None for an object at infinity.
    scene, target
        The source's geometry (from its sidecar), when known.
    image_size_px
        The source image's ``(width, height)``, when known.
    """

    lens_center_mm: Vector = (0.0, 0.0, 0.0)
    lens_axis: Vector = (0.0, 0.0, 1.0)
    lens_up: Vector = (0.0, 1.0, 0.0)
    object_distance_mm: float | None = None
    scene: Scene | None = None
    target: Target | None = None
    image_size_px: tuple[int, int] | None = None
    _rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        z = _unit(self.lens_axis, "lens_axis")
        up = np.asarray(self.lens_up, np.float64).reshape(-1)
        y = up - np.dot(up, z) * z
        if up.shape != (3,) or float(np.linalg.norm(y)) < 1e-9:
            raise OptionError(
                "lens_up", f"expected a vector across the lens axis, got {self.lens_up!r}"
            )
        y /= np.linalg.norm(y)
        x = np.cross(y, z)
        object.__setattr__(self, "_rotation", np.stack([x, y, z]))
        object.__setattr__(
            self, "lens_center_mm", tuple(float(v) for v in np.asarray(self.lens_center_mm, float))
        )
        d = self.object_distance_mm
        if d is not None:
            d = float(d)
            if not (math.isfinite(d) and d > 0):
                if math.isinf(d) and d > 0:
                    d = None
                else:
                    raise OptionError(
                        "--object-distance",
                        f"expected a positive distance (mm), got {self.object_distance_mm!r}",
                    )
            object.__setattr__(self, "object_distance_mm", d)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_scene_target(
        cls, scene: Scene, target: Target, image_size_px: tuple[int, int] | None = None
    ) -> RenderGeometry:
        """The lens at ``target``, looking from ``scene`` (object distance along the target normal)."""
        n_a = target.n_hat
        offset = np.asarray(target.center_mm) - np.asarray(scene.origin_mm)
        along = float(np.dot(offset, n_a))
        if along == 0.0:
            raise OptionError("--target-center", "the target centre lies in the scene plane")
        axis = n_a if along > 0 else -n_a
        return cls(
            lens_center_mm=target.center_mm,
            lens_axis=tuple(axis.tolist()),
            lens_up=tuple(target.u_hat.tolist()),
            object_distance_mm=abs(along),
            scene=scene,
            target=target,
            image_size_px=image_size_px,
        )

    @classmethod
    def from_sidecar(cls, record: dict[str, Any], *, path: object = "sidecar") -> RenderGeometry:
        """From a ray file's provenance record (its ``scene``, ``target`` and ``image``)."""
        try:
            s, t = record["scene"], record["target"]
            scene = Scene(
                width_mm=s["scene-width"],
                height_mm=s["scene-height"],
                origin_mm=tuple(s["scene-origin"]),
                normal=tuple(s["scene-normal"]),
                up=tuple(s["scene-up"]),
            )
            target = Target(
                shape=t.get("target", "circle"),
                center_mm=tuple(t["target-center"]),
                normal=tuple(t["target-normal"]),
                up=tuple(t.get("target-up", (0.0, 1.0, 0.0))),
                radius_mm=t.get("target-radius"),
                width_mm=t.get("target-width"),
                height_mm=t.get("target-height"),
            )
            image = record.get("image") or {}
            size = (int(image["width"]), int(image["height"])) if "width" in image else None
        except (KeyError, TypeError, ValueError) as exc:
            raise RayFileError(path, f"sidecar lacks a usable scene/target record ({exc})") from exc
        return cls.from_scene_target(scene, target, size)

    @classmethod
    def for_rays(cls, first: RayBatch) -> RenderGeometry:
        """Fallback without a sidecar: axis +z, up +y, lens at ``(0, 0, z)`` of the first ray."""
        z0 = float(first.z_mm[0]) if len(first) else 0.0
        return cls(lens_center_mm=(0.0, 0.0, z0))

    def with_object_distance(self, object_distance_mm: float | None) -> RenderGeometry:
        """A copy with another object distance (None: infinity)."""
        return RenderGeometry(
            lens_center_mm=self.lens_center_mm,
            lens_axis=self.lens_axis,
            lens_up=self.lens_up,
            object_distance_mm=object_distance_mm,
            scene=self.scene,
            target=self.target,
            image_size_px=self.image_size_px,
        )

    # ------------------------------------------------------------------ frames

    @property
    def rotation(self) -> np.ndarray:
        """Rows ``x̂_L, ŷ_L, ẑ_L`` (global → lens frame)."""
        return self._rotation.copy()

    def to_lens(self, points_mm: np.ndarray) -> np.ndarray:
        """Global points ``(N, 3)`` → lens frame."""
        return (
            np.asarray(points_mm, np.float64) - np.asarray(self.lens_center_mm)
        ) @ self._rotation.T

    def directions_to_lens(self, directions: np.ndarray) -> np.ndarray:
        """Global directions ``(N, 3)`` → lens frame."""
        return np.asarray(directions, np.float64) @ self._rotation.T

    def batch_to_lens(self, batch: RayBatch) -> tuple[np.ndarray, np.ndarray]:
        """A batch's positions and directions in the lens frame (float64)."""
        return self.to_lens(batch.positions_mm()), self.directions_to_lens(batch.directions())

    def object_point_lens(self) -> np.ndarray | None:
        """The on-axis object point in the lens frame, or None at infinity."""
        if self.object_distance_mm is None:
            return None
        return np.array([0.0, 0.0, -self.object_distance_mm])

    def scene_points_lens(self, offsets_mm: np.ndarray) -> np.ndarray:
        """Scene points ``O + a·ĥ + b·û`` for offsets ``(a, b)`` (mm), in the lens frame."""
        if self.scene is None:
            raise OptionError("--grid", "needs the source's scene geometry (its JSON sidecar)")
        off = np.asarray(offsets_mm, np.float64).reshape(-1, 2)
        o = np.asarray(self.scene.origin_mm)
        pts = o + off[:, :1] * self.scene.h_hat + off[:, 1:] * self.scene.u_hat
        return self.to_lens(pts)

    def bundle_points_lens(self, n: int, fallback_radius_mm: float) -> np.ndarray:
        """About ``n`` points spread over the target (or a disk), in the lens frame (z = 0)."""
        if self.target is None:
            pts2 = aperture_points(n, radius_mm=fallback_radius_mm)
            return np.column_stack([pts2, np.zeros(len(pts2))])
        pts2 = aperture_points(n, target=self.target)
        c = np.asarray(self.target.center_mm)
        glob = c + pts2[:, :1] * self.target.h_hat + pts2[:, 1:] * self.target.u_hat
        return self.to_lens(glob)

    @property
    def aperture_radius_mm(self) -> float | None:
        """Largest distance of a target point from its centre, mm (None without a target)."""
        if self.target is None:
            return None
        if self.target.shape == "circle":
            return float(self.target.radius_mm)  # type: ignore[arg-type]
        return 0.5 * math.hypot(float(self.target.width_mm), float(self.target.height_mm))  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description."""
        return {
            "lens_center_mm": list(self.lens_center_mm),
            "lens_axis": self._rotation[2].tolist(),
            "lens_up": self._rotation[1].tolist(),
            "object_distance_mm": self.object_distance_mm,
            "image_size_px": list(self.image_size_px) if self.image_size_px else None,
        }
