"""Real optical systems for verification, traced with optiland (the ``verify`` extra).

=============  =============================================================================
``singlet``    N-BK7 plano-convex lens (Schott), curved side first at the target plane:
               ``R1 = f·(n_d − 1)``, centre thickness ``f/20``, aperture stop on the front
               surface of radius ``f/10`` (f/5), rear clear aperture ``1.5 × f/10``;
               ``f = 100 mm`` by default.
``prism``      60° Schott F2 prism set at minimum deviation for the focus wavelength (the
               d line by default), apex up (+y of the lens frame, dispersion in the y–z
               plane), sized for the source's target; followed by an ideal camera lens
               (focal length ``f``, default 100 mm) square to the deviated axis.
``triplet``    optiland's Cooke triplet (f = 50 mm, f/5; SK16 Hikari and F2 Schott), vertex
               of its first surface at the target plane; clear apertures from its paraxial
               marginal + chief rays.
``PATH.zmx``   any Zemax lens file (``optiland.fileio.load_zemax_file``); surfaces without a
               physical aperture get the file's paraxial semi-apertures.
=============  =============================================================================

Every system is focused on the source: the image plane is the best focus (least RMS spot)
of a bundle from the on-axis object point at the focus wavelength (the d line, 587.56 nm,
unless ``focus_wavelength_nm`` is given), through the whole target.  Rays are traced in
batches with one wavelength each (µm for optiland); rays that miss a surface or are totally
internally reflected come back as NaN and are counted as *missed*, rays stopped by an
aperture come back with zero intensity and are counted as *vignetted*, and bulk absorption
(from the glasses' extinction data) as *absorbed*.  Surfaces are uncoated (no Fresnel
loss) — optiland's default.

optiland is imported only inside these functions; without it a
:class:`MissingDependencyError` names ``pip install 'specsource[verify]'``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from os import PathLike, fspath
from pathlib import Path
from typing import Any

import numpy as np

from specsource.errors import OptionError, SpecsourceError
from specsource.preview.base import MISSED, OK, VIGNETTED, OpticalSystem, TraceOutput
from specsource.preview.geometry import RenderGeometry
from specsource.preview.glass import FRAUNHOFER_NM
from specsource.preview.ideal import IdealLens, ideal_lens_transfer

__all__ = [
    "OPTILAND_VERSION",
    "SYSTEM_NAMES",
    "MissingDependencyError",
    "OptilandSystem",
    "PrismSystem",
    "make_system",
    "optiland_available",
    "singlet_optic",
    "triplet_optic",
]

#: The optiland release these adapters are written and tested against.
OPTILAND_VERSION = "0.6.3"
#: Built-in system names (besides a ``.zmx`` path).
SYSTEM_NAMES = ("ideal", "singlet", "prism", "triplet")

_INSTALL_HINT = "pip install 'specsource[verify]'"


class MissingDependencyError(SpecsourceError):
    """An optional dependency (optiland, for real optical systems) is not installed."""


def optiland_available() -> bool:
    """Whether optiland can be imported."""
    import importlib.util

    return importlib.util.find_spec("optiland") is not None


def _require_optiland(what: str) -> None:
    try:
        import optiland  # noqa: F401
    except ImportError as exc:
        raise MissingDependencyError(
            f"--system {what}: needs optiland {OPTILAND_VERSION}, which is not installed; "
            f"install it with: {_INSTALL_HINT}"
        ) from exc


@contextmanager
def _quiet_jit() -> Iterator[None]:
    """Hide numba's internal "pedantic check" notices, raised while optiland JIT-compiles."""
    with warnings.catch_warnings():
        try:
            from numba.core.errors import NumbaIRAssumptionWarning
        except ImportError:  # pragma: no cover - numba is an optiland dependency
            pass
        else:
            warnings.filterwarnings("ignore", category=NumbaIRAssumptionWarning)
        yield


# --------------------------------------------------------------------------- optics


def _refractive_index(glass: tuple[str, str], wavelength_nm: float) -> float:
    """optiland's index of ``glass`` (name, catalogue) at one wavelength."""
    from optiland.materials import Material

    return float(np.ravel(Material(*glass).n(wavelength_nm * 1e-3))[0])


def _new_optic(name: str) -> Any:
    """An ``optiland.optic.Optic`` holding only its object surface, at infinity."""
    from optiland import optic

    lens = optic.Optic(name=name)
    lens.surfaces.add(index=0, radius=math.inf, thickness=math.inf)
    return lens


def _finish_optic(lens: Any, pupil_diameter_mm: float, wavelength_nm: float) -> None:
    """Entrance pupil diameter, one on-axis field and the primary wavelength of ``lens``."""
    lens.set_aperture(aperture_type="EPD", value=pupil_diameter_mm)
    lens.fields.set_type(field_type="angle")
    lens.fields.add(y=0)
    lens.wavelengths.add(value=wavelength_nm * 1e-3, is_primary=True)


def singlet_optic(focal_length_mm: float = 100.0) -> Any:
    """The N-BK7 plano-convex singlet as an ``optiland.optic.Optic`` (see the module table)."""
    _require_optiland("singlet")
    from optiland.physical_apertures import RadialAperture

    f = float(focal_length_mm)
    n_d = _refractive_index(("N-BK7", "schott"), FRAUNHOFER_NM["d"])
    r1, t, r_stop = f * (n_d - 1.0), f / 20.0, f / 10.0
    lens = _new_optic("N-BK7 singlet")
    lens.surfaces.add(
        index=1,
        radius=r1,
        thickness=t,
        material=("N-BK7", "schott"),
        is_stop=True,
        aperture=RadialAperture(r_max=r_stop),
    )
    lens.surfaces.add(
        index=2, radius=math.inf, thickness=f - t / n_d, aperture=RadialAperture(r_max=1.5 * r_stop)
    )
    lens.surfaces.add(index=3)
    _finish_optic(lens, 2 * r_stop, FRAUNHOFER_NM["d"])
    return lens


def _apply_clear_apertures(lens: Any) -> None:
    """Give every surface without a physical aperture its paraxial semi-aperture."""
    from optiland.physical_apertures import RadialAperture

    with _quiet_jit():
        lens.updater.update_paraxial()
    surfaces = list(lens.surfaces)
    for s in surfaces[1:-1]:
        r = s.semi_aperture
        if s.aperture is None and r is not None and math.isfinite(float(r)) and float(r) > 0:
            s.aperture = RadialAperture(r_max=float(r))


def triplet_optic() -> Any:
    """optiland's Cooke triplet with clear apertures set."""
    _require_optiland("triplet")
    from optiland.samples.objectives import CookeTriplet

    lens = CookeTriplet()
    _apply_clear_apertures(lens)
    return lens


def _zmx_optic(path: Path) -> Any:
    _require_optiland(str(path))
    if not path.is_file():
        raise SpecsourceError(f"{path}: lens file not found")
    from optiland.fileio import load_zemax_file

    try:
        with _quiet_jit():
            lens = load_zemax_file(str(path))
    except (OSError, ValueError, KeyError, IndexError, TypeError) as exc:
        raise SpecsourceError(f"{path}: cannot read the Zemax lens file ({exc})") from exc
    _apply_clear_apertures(lens)
    return lens


# --------------------------------------------------------------------------- adapters


class OptilandSystem(OpticalSystem):
    """Trace rays through an optiland sequential ``Optic``.

    The optic's global frame is the lens frame shifted by ``gap_mm``: its first surface
    vertex (at optiland's ``z = 0``) lies ``gap_mm`` after the target plane.

    Parameters
    ----------
    optic
        An ``optiland.optic.Optic``.
    name
        Short name for reports.
    gap_mm
        Distance from the target plane to the first vertex, mm.
    focus_wavelength_nm
        Wavelength the image plane is focused for (default: the d line).
    """

    def __init__(
        self,
        optic: Any,
        name: str,
        *,
        gap_mm: float = 0.0,
        focus_wavelength_nm: float | None = None,
        info: dict[str, Any] | None = None,
    ) -> None:
        self.optic = optic
        self.name = name
        self.gap_mm = float(gap_mm)
        self.focus_wavelength_nm = float(focus_wavelength_nm or FRAUNHOFER_NM["d"])
        self.info = dict(info or {})
        first = list(optic.surfaces)[1]
        r = first.aperture.extent if first.aperture is not None else None
        if r is not None:
            self.bundle_radius_mm = float(np.max(np.abs(np.asarray(r, float))))

    def _trace_optic(
        self, position_mm: np.ndarray, direction: np.ndarray, wavelength_nm: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        from optiland.rays import RealRays

        p = np.asarray(position_mm, np.float64)
        d = np.asarray(direction, np.float64)
        n = p.shape[0]
        rays = RealRays(
            p[:, 0].copy(),
            p[:, 1].copy(),
            p[:, 2] - self.gap_mm,
            d[:, 0].copy(),
            d[:, 1].copy(),
            d[:, 2].copy(),
            np.ones(n),
            np.asarray(wavelength_nm, np.float64) * 1e-3,
        )
        with _quiet_jit(), np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            out = self.optic.surfaces.trace(rays, record=False)
        pos = np.column_stack(
            [np.asarray(out.x), np.asarray(out.y), np.asarray(out.z) + self.gap_mm]
        )
        dirs = np.column_stack([np.asarray(out.L), np.asarray(out.M), np.asarray(out.N)])
        i = np.asarray(out.i, np.float64)
        finite = (
            np.all(np.isfinite(pos), axis=1) & np.all(np.isfinite(dirs), axis=1) & np.isfinite(i)
        )
        status = np.where(~finite, MISSED, np.where(i <= 0, VIGNETTED, OK)).astype(np.uint8)
        return pos, dirs, np.where(finite, i, 0.0), status

    def trace(
        self, position_mm: np.ndarray, direction: np.ndarray, wavelength_nm: np.ndarray
    ) -> TraceOutput:
        """Trace through the optic; the image frame is the lens frame."""
        if len(position_mm) == 0:
            z = np.zeros((0, 3))
            return TraceOutput(z, z, np.zeros(0), np.zeros(0, np.uint8))
        pos, dirs, t, status = self._trace_optic(position_mm, direction, wavelength_nm)
        return TraceOutput(pos, dirs, t, status)

    def describe(self) -> dict[str, Any]:
        """JSON-friendly description."""
        return {
            "name": self.name,
            **self.info,
            "focus_wavelength_nm": self.focus_wavelength_nm,
            "image_z_mm": self.image_z_mm,
            "tracer": f"optiland {OPTILAND_VERSION}",
        }


class PrismSystem(OptilandSystem):
    """A 60° Schott F2 prism at minimum deviation, then an ideal camera lens.

    Parameters
    ----------
    camera_focal_length_mm
        Focal length of the ideal camera lens behind the prism, mm.
    apex_angle_deg
        Prism apex angle, degrees.
    glass
        ``(name, catalogue)`` of the prism glass.
    focus_wavelength_nm
        Wavelength of minimum deviation and of the focus (default: the d line).

    Notes
    -----
    The prism is built when :meth:`prepare` knows the beam size (the source's target, or a
    10 mm radius): both faces pass through the apex line, which lies above the beam (+y);
    the entrance face is tilted by the minimum-deviation incidence angle ``θ₁`` with
    ``sin θ₁ = n sin(A/2)``.  Rays reaching a face plane beyond the apex are vignetted.
    The reported deviation of each band is the angle between the mean direction of its
    rays before and after the prism.
    """

    def __init__(
        self,
        camera_focal_length_mm: float = 100.0,
        *,
        apex_angle_deg: float = 60.0,
        glass: tuple[str, str] = ("F2", "schott"),
        focus_wavelength_nm: float | None = None,
    ) -> None:
        _require_optiland("prism")
        self.name = "prism"
        self.gap_mm = 0.0
        self.camera = IdealLens(camera_focal_length_mm)
        self.apex_angle_deg = float(apex_angle_deg)
        self.glass_name = glass
        self.focus_wavelength_nm = float(focus_wavelength_nm or FRAUNHOFER_NM["d"])
        self.bundle_radius_mm = 10.0
        self.optic: Any = None
        self.info: dict[str, Any] = {}
        self._camera_rotation = np.eye(3)
        self._camera_center = np.zeros(3)

    def _build(self, beam_radius_mm: float) -> None:
        from optiland.physical_apertures import RectangularAperture

        a = math.radians(self.apex_angle_deg)
        n = _refractive_index(self.glass_name, self.focus_wavelength_nm)
        s = n * math.sin(a / 2)
        if s >= 1:
            raise OptionError(
                "prism", f"no minimum deviation for n = {n:.5f} and A = {self.apex_angle_deg}°"
            )
        theta1 = math.asin(s)
        r = float(beam_radius_mm)
        h_apex = 3.0 * r + 1.0  # apex line above the beam
        below = 3.0 * r + 1.0  # face extends this far below the axis
        z_apex = 5.0 + math.tan(theta1) * (h_apex + below)
        face = 4.0 * (h_apex + below) / math.cos(theta1)
        half_width = 6.0 * r + 10.0
        p = _new_optic("F2 prism")
        p.surfaces.add(
            index=1,
            y=h_apex,
            z=z_apex,
            rx=theta1,
            material=self.glass_name,
            is_stop=True,
            aperture=RectangularAperture(-half_width, half_width, -face, 0.0),
        )
        p.surfaces.add(
            index=2,
            y=h_apex,
            z=z_apex,
            rx=theta1 - a,
            aperture=RectangularAperture(-half_width, half_width, -face, 0.0),
        )
        z_img = z_apex + 0.25 * (h_apex + below) + 10.0
        p.surfaces.add(index=3, z=z_img)
        _finish_optic(p, 2 * r, self.focus_wavelength_nm)
        self.optic = p
        # camera axis: the deviated axial ray at the focus wavelength
        pos, dirs, _, status = self._trace_optic(
            np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.array([self.focus_wavelength_nm])
        )
        if status[0] != OK:  # pragma: no cover - the geometry above always passes the axis
            raise SpecsourceError("prism: the axial ray does not get through")
        axis = dirs[0] / np.linalg.norm(dirs[0])
        up = np.array([0.0, axis[2], -axis[1]])
        x = np.cross(up, axis)
        # exit point of the axial ray on the rear face plane (through the apex)
        n2 = np.array([0.0, -math.sin(theta1 - a), math.cos(theta1 - a)])
        apex = np.array([0.0, h_apex, z_apex])
        t = float(np.dot(apex - pos[0], n2) / np.dot(axis, n2))
        exit_point = pos[0] + t * axis
        self._camera_center = exit_point + (3.0 * r + 10.0) * axis
        self._camera_rotation = np.stack([x, up, axis])
        deviation = math.degrees(math.acos(float(np.clip(axis[2], -1, 1))))
        self.info = {
            "glass": f"{self.glass_name[0]} ({self.glass_name[1]})",
            "apex_angle_deg": self.apex_angle_deg,
            "n_at_focus_wavelength": n,
            "incidence_angle_deg": math.degrees(theta1),
            "minimum_deviation_deg": deviation,
            "camera_focal_length_mm": self.camera.focal_length_mm,
            "beam_radius_mm": r,
        }

    def prepare(self, geometry: RenderGeometry) -> None:
        """Build the prism for the beam, then focus the camera on the source."""
        self._build(geometry.aperture_radius_mm or self.bundle_radius_mm)
        super().prepare(geometry)

    def trace(
        self, position_mm: np.ndarray, direction: np.ndarray, wavelength_nm: np.ndarray
    ) -> TraceOutput:
        """Prism (optiland), then the camera lens; the image frame is the camera's."""
        if self.optic is None:
            raise SpecsourceError("prism: call prepare() before trace()")
        if len(position_mm) == 0:
            z = np.zeros((0, 3))
            return TraceOutput(z, z, np.zeros(0), np.zeros(0, np.uint8), z)
        pos, dirs, t, status = self._trace_optic(position_mm, direction, wavelength_nm)
        rot = self._camera_rotation
        q = (pos - self._camera_center) @ rot.T
        e = dirs @ rot.T
        ok = status == OK
        q_out, d_out, forward = ideal_lens_transfer(
            np.where(ok[:, None], q, 0.0),
            np.where(ok[:, None], e, np.array([0.0, 0.0, 1.0])),
            self.camera.focal_length_mm,
        )
        status = np.where(ok & ~forward, MISSED, status).astype(np.uint8)
        return TraceOutput(q_out, d_out, t, status, exit_direction=dirs)


# --------------------------------------------------------------------------- registry


def make_system(
    name: str | PathLike[str],
    *,
    focal_length_mm: float | None = None,
    glass: str | None = None,
    focus_wavelength_nm: float | None = None,
) -> OpticalSystem:
    """Build a verification system by name.

    Parameters
    ----------
    name
        ``"ideal"``, ``"singlet"``, ``"prism"``, ``"triplet"`` or a path to a ``.zmx`` file.
    focal_length_mm
        Ideal lens (default 50 mm), singlet (default 100 mm) or the prism's camera lens
        (default 100 mm).  Not for the triplet or a lens file.
    glass
        Ideal lens only: a glass for a chromatic thin lens.
    focus_wavelength_nm
        Wavelength the image plane is focused for (default: the d line, 587.56 nm).

    Returns
    -------
    OpticalSystem

    Raises
    ------
    OptionError
        Unknown name or an option the system does not take.
    MissingDependencyError
        optiland is needed and not installed.
    """
    key = fspath(name)
    low = key.lower()
    if low not in SYSTEM_NAMES and not low.endswith(".zmx"):
        raise OptionError(
            "--system",
            f"expected one of {', '.join(SYSTEM_NAMES)} or a .zmx lens file, got {key!r}",
        )
    if glass is not None and low != "ideal":
        raise OptionError("--glass", f"applies to --system ideal only, not {key!r}")
    if focal_length_mm is not None and low not in ("ideal", "singlet", "prism"):
        raise OptionError(
            "--focal-length", f"applies to --system ideal, singlet or prism, not {key!r}"
        )
    if focus_wavelength_nm is not None:
        v = float(focus_wavelength_nm)
        if not (math.isfinite(v) and 200.0 <= v <= 2500.0):
            raise OptionError(
                "--focus-wavelength",
                f"expected a wavelength in nm (200–2500), got {focus_wavelength_nm!r}",
            )
    if low == "ideal":
        return IdealLens(
            50.0 if focal_length_mm is None else focal_length_mm,
            glass=glass,
            focus_wavelength_nm=focus_wavelength_nm,
        )
    if low == "prism":
        return PrismSystem(
            100.0 if focal_length_mm is None else _positive_f(focal_length_mm),
            focus_wavelength_nm=focus_wavelength_nm,
        )
    if low == "singlet":
        f = 100.0 if focal_length_mm is None else _positive_f(focal_length_mm)
        optic = singlet_optic(f)
        return OptilandSystem(
            optic,
            "singlet",
            focus_wavelength_nm=focus_wavelength_nm,
            info={
                "glass": "N-BK7 (schott)",
                "focal_length_d_mm": f,
                "f_number": 5.0,
                "stop_radius_mm": f / 10,
            },
        )
    if low == "triplet":
        return OptilandSystem(
            triplet_optic(),
            "triplet",
            focus_wavelength_nm=focus_wavelength_nm,
            info={"design": "optiland CookeTriplet", "focal_length_mm": 50.0, "f_number": 5.0},
        )
    path = Path(key)
    return OptilandSystem(
        _zmx_optic(path),
        path.name,
        focus_wavelength_nm=focus_wavelength_nm,
        info={"file": str(path)},
    )


def _positive_f(value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise OptionError("--focal-length", f"expected a positive number (mm), got {value!r}")
    return v
