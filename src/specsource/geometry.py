"""Scene and target geometry (``DESIGN.md`` §3): frozen, validated, units in mm.

A scene of ``nx × ny`` pixels with centre ``O``, normal ``n̂`` and up ``û`` (made
orthogonal to ``n̂``), horizontal ``ĥ = n̂ × û``.  Pixel (row ``i`` from the top,
column ``j`` from the left) covers::

    P(i, j, a, b) = O + ((j + a)/nx − ½)·W·ĥ + (½ − (i + b)/ny)·H·û ,  a, b ∈ [0, 1)

The target (the aperture rays are aimed at and recorded on) is a circle of
radius ``R`` or a ``w × h`` rectangle with centre ``C``, normal ``n̂_a`` and up
``û_a``.  It must lie wholly on one side of the scene plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from specsource.errors import OptionError

__all__ = ["Scene", "Target", "orthonormal_frame"]

Vector = tuple[float, float, float]

_PARALLEL_TOL = 1e-9


def _vector(value: object, option: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise OptionError(option, f"expected three numbers X,Y,Z, got {value!r}") from None
    if v.shape != (3,):
        raise OptionError(option, f"expected three numbers X,Y,Z, got {value!r}")
    if not np.all(np.isfinite(v)):
        raise OptionError(option, f"expected finite numbers, got {value!r}")
    return v


def _unit(value: object, option: str) -> np.ndarray:
    v = _vector(value, option)
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise OptionError(option, "expected a non-zero direction vector, got (0, 0, 0)")
    return v / norm


def orthonormal_frame(
    normal: object, up: object, *, normal_option: str, up_option: str, strict: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit normal, up (Gram–Schmidt against the normal) and horizontal ``n̂ × û``.

    Parameters
    ----------
    normal, up
        Three numbers each; need not be unit length.
    normal_option, up_option
        Option names used in error messages.
    strict
        When True an up vector parallel to the normal is an error; when False
        (a circular target, whose up is irrelevant) another perpendicular is chosen.

    Returns
    -------
    n, u, h : (3,) ndarray
        Right-handed orthonormal frame with ``h = n × u``.
    """
    n = _unit(normal, normal_option)
    u_raw = _vector(up, up_option)
    if not np.any(u_raw) and strict:
        raise OptionError(up_option, "expected a non-zero direction vector, got (0, 0, 0)")
    u = u_raw - np.dot(u_raw, n) * n
    norm = float(np.linalg.norm(u))
    if norm <= _PARALLEL_TOL * max(float(np.linalg.norm(u_raw)), 1e-300):
        if strict:
            raise OptionError(
                up_option,
                f"up vector {tuple(u_raw.tolist())} is parallel to {normal_option} "
                f"{tuple(n.tolist())}; expected a vector with a component across the normal",
            )
        trial = np.array([0.0, 1.0, 0.0]) if abs(n[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = trial - np.dot(trial, n) * n
        norm = float(np.linalg.norm(u))
    u = u / norm
    h = np.cross(n, u)
    return n, u, h


def _positive(value: float, option: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OptionError(option, f"expected a positive number (mm), got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise OptionError(option, f"expected a positive number (mm), got {value!r}")
    return v


@dataclass(frozen=True)
class Scene:
    """The planar scene the image depicts.

    Parameters
    ----------
    width_mm, height_mm
        Full width and height of the scene, mm.
    origin_mm
        Centre of the scene, mm.
    normal
        Scene normal ``n̂`` (any length).
    up
        Up direction ``û`` in the scene (made orthogonal to the normal).
    """

    width_mm: float = 3000.0
    height_mm: float = 2000.0
    origin_mm: Vector = (0.0, 0.0, -10000.0)
    normal: Vector = (0.0, 0.0, 1.0)
    up: Vector = (0.0, 1.0, 0.0)
    _frame: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "width_mm", _positive(self.width_mm, "--scene-width"))
        object.__setattr__(self, "height_mm", _positive(self.height_mm, "--scene-height"))
        origin = _vector(self.origin_mm, "--scene-origin")
        object.__setattr__(self, "origin_mm", tuple(origin.tolist()))
        frame = orthonormal_frame(
            self.normal, self.up, normal_option="--scene-normal", up_option="--scene-up"
        )
        object.__setattr__(self, "normal", tuple(_vector(self.normal, "--scene-normal").tolist()))
        object.__setattr__(self, "up", tuple(_vector(self.up, "--scene-up").tolist()))
        object.__setattr__(self, "_frame", frame)

    @property
    def n_hat(self) -> np.ndarray:
        """Unit normal ``n̂``."""
        return self._frame[0].copy()

    @property
    def u_hat(self) -> np.ndarray:
        """Unit up ``û`` (orthogonal to the normal)."""
        return self._frame[1].copy()

    @property
    def h_hat(self) -> np.ndarray:
        """Unit horizontal ``ĥ = n̂ × û`` (image columns increase along it)."""
        return self._frame[2].copy()

    def pixel_points_mm(
        self, nx: int, ny: int, row: np.ndarray, col: np.ndarray, a: np.ndarray, b: np.ndarray
    ) -> np.ndarray:
        """Points ``P(i, j, a, b)`` in the pixels of an ``nx × ny`` image, ``(N, 3)`` mm
        (a transposed view of a C-contiguous ``(3, N)`` array).

        Parameters
        ----------
        nx, ny
            Image width and height in pixels.
        row, col : (N,) array_like of int
            Pixel row (from the top) and column (from the left).
        a, b : (N,) array_like of float
            Position inside the pixel, each in [0, 1): ``a`` along the row, ``b`` down.
        """
        s = ((np.asarray(col, np.float64) + a) / nx - 0.5) * self.width_mm
        t = (0.5 - (np.asarray(row, np.float64) + b) / ny) * self.height_mm
        o = np.asarray(self.origin_mm)
        _, u, h = self._frame
        # Component by component into a (3, N) array: much faster than (N, 1) × (3,) broadcasts.
        out = np.empty((3, s.shape[0]))
        for k in range(3):
            np.multiply(s, h[k], out=out[k])
            out[k] += t * u[k]
            out[k] += o[k]
        return out.T

    def pixel_area_mm2(self, nx: int, ny: int) -> float:
        """Area of one pixel, mm²."""
        return self.width_mm * self.height_mm / (nx * ny)

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly description (option names as keys)."""
        return {
            "scene-width": self.width_mm,
            "scene-height": self.height_mm,
            "scene-origin": list(self.origin_mm),
            "scene-normal": list(self.normal),
            "scene-up": list(self.up),
        }


@dataclass(frozen=True)
class Target:
    """The aperture rays are aimed at and recorded on.

    Parameters
    ----------
    shape
        ``"circle"`` or ``"rectangle"``.
    center_mm
        Centre ``C``, mm.
    normal
        Aperture normal ``n̂_a``.
    up
        Up direction of a rectangle (ignored by a circle unless usable).
    radius_mm
        Circle radius, mm (circle only).
    width_mm, height_mm
        Rectangle size, mm (rectangle only).
    """

    shape: Literal["circle", "rectangle"] = "circle"
    center_mm: Vector = (0.0, 0.0, 8.0)
    normal: Vector = (0.0, 0.0, 1.0)
    up: Vector = (0.0, 1.0, 0.0)
    radius_mm: float | None = None
    width_mm: float | None = None
    height_mm: float | None = None
    _frame: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.shape not in ("circle", "rectangle"):
            raise OptionError("--target", f"expected circle or rectangle, got {self.shape!r}")
        if self.shape == "circle":
            for name, value in (
                ("--target-width", self.width_mm),
                ("--target-height", self.height_mm),
            ):
                if value is not None:
                    raise OptionError(
                        name, "applies to --target rectangle only; a circle takes --target-radius"
                    )
            radius = 50.0 if self.radius_mm is None else self.radius_mm
            object.__setattr__(self, "radius_mm", _positive(radius, "--target-radius"))
        else:
            if self.radius_mm is not None:
                raise OptionError(
                    "--target-radius",
                    "applies to --target circle only; a rectangle takes --target-width and --target-height",
                )
            for name, attr in (("--target-width", "width_mm"), ("--target-height", "height_mm")):
                value = getattr(self, attr)
                if value is None:
                    raise OptionError(name, "required with --target rectangle (mm)")
                object.__setattr__(self, attr, _positive(value, name))
        center = _vector(self.center_mm, "--target-center")
        object.__setattr__(self, "center_mm", tuple(center.tolist()))
        frame = orthonormal_frame(
            self.normal,
            self.up,
            normal_option="--target-normal",
            up_option="--target-up",
            strict=self.shape == "rectangle",
        )
        object.__setattr__(self, "normal", tuple(_vector(self.normal, "--target-normal").tolist()))
        object.__setattr__(self, "up", tuple(_vector(self.up, "--target-up").tolist()))
        object.__setattr__(self, "_frame", frame)

    @property
    def n_hat(self) -> np.ndarray:
        """Unit aperture normal."""
        return self._frame[0].copy()

    @property
    def u_hat(self) -> np.ndarray:
        """Unit up of the aperture."""
        return self._frame[1].copy()

    @property
    def h_hat(self) -> np.ndarray:
        """Unit horizontal of the aperture, ``n̂_a × û_a``."""
        return self._frame[2].copy()

    @property
    def area_mm2(self) -> float:
        """Aperture area ``A_a``, mm²."""
        if self.shape == "circle":
            return math.pi * float(self.radius_mm) ** 2  # type: ignore[arg-type]
        return float(self.width_mm) * float(self.height_mm)  # type: ignore[arg-type]

    def extent_along(self, direction: np.ndarray) -> float:
        """Largest ``|(y − C)·d̂|`` over the aperture for a unit vector ``d̂``."""
        _, u, h = self._frame
        du, dh = float(np.dot(direction, u)), float(np.dot(direction, h))
        if self.shape == "circle":
            return float(self.radius_mm) * math.hypot(du, dh)  # type: ignore[arg-type]
        return 0.5 * (abs(dh) * float(self.width_mm) + abs(du) * float(self.height_mm))  # type: ignore[arg-type]

    def sample_points_mm(self, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
        """Map uniform ``(u1, u2) ∈ [0, 1)²`` to uniform points on the aperture, ``(N, 3)`` mm
        (a transposed view of a C-contiguous ``(3, N)`` array).

        A circle uses ``r = R·√u1``, ``φ = 2π·u2``; a rectangle
        ``C + (u1 − ½)·w·ĥ_a + (u2 − ½)·h·û_a``.
        """
        _, u, h = self._frame
        c = np.asarray(self.center_mm)
        if self.shape == "circle":
            r = float(self.radius_mm) * np.sqrt(u1)  # type: ignore[arg-type]
            phi = 2.0 * np.pi * u2
            x, y = r * np.cos(phi), r * np.sin(phi)
        else:
            x = (u1 - 0.5) * float(self.width_mm)  # type: ignore[arg-type]
            y = (u2 - 0.5) * float(self.height_mm)  # type: ignore[arg-type]
        out = np.empty((3, x.shape[0]))
        for k in range(3):
            np.multiply(x, h[k], out=out[k])
            out[k] += y * u[k]
            out[k] += c[k]
        return out.T

    def check_one_side_of(self, scene: Scene) -> float:
        """Signed distance of the target centre from the scene plane; error if it straddles it.

        Returns
        -------
        float
            ``(C − O)·n̂`` in mm; its sign tells the side rays are emitted towards.
        """
        n = scene.n_hat
        d = float(np.dot(np.asarray(self.center_mm) - np.asarray(scene.origin_mm), n))
        reach = self.extent_along(n)
        if abs(d) <= reach * (1 + 1e-12):
            raise OptionError(
                "--target-center",
                f"the target straddles or touches the scene plane (centre {d:g} mm from it, "
                f"aperture reaches {reach:g} mm across it); expected it wholly on one side",
            )
        return d

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly description (option names as keys)."""
        out: dict[str, object] = {
            "target": self.shape,
            "target-center": list(self.center_mm),
            "target-normal": list(self.normal),
            "target-up": list(self.up),
        }
        if self.shape == "circle":
            out["target-radius"] = self.radius_mm
        else:
            out["target-width"] = self.width_mm
            out["target-height"] = self.height_mm
        return out
