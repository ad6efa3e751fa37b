"""Typed constructors: pinhole, orthographic, two-slit, pushbroom, pencil, oblique, from lines, from a GLC."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_float_array, as_positive_int, as_vector, describe
from .camera import LinearCamera
from .congruence import LinearCongruence, glc_congruence
from .errors import CameraError

__all__ = [
    "look_at_retina",
    "x_fov",
    "pinhole",
    "from_perspective",
    "orthographic",
    "two_slit",
    "pushbroom",
    "pencil",
    "oblique",
    "from_lines",
    "from_glc",
    "from_map",
    "look_at",
    "VIEW_KINDS",
]

def _frame(direction: np.ndarray, up: np.ndarray, name: str = "up") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, down, forward) unit vectors, Mitsuba's `look_at` convention (image left = up x dir)."""
    f = direction / np.linalg.norm(direction)
    r = np.cross(f, up)
    if np.linalg.norm(r) <= 1e-9 * np.linalg.norm(up):
        raise CameraError(f"`{name}`: expected a vector not parallel to the viewing direction {f.tolist()}, "
                          f"got {up.tolist()}")
    r /= np.linalg.norm(r)
    down = np.cross(f, r)
    return r, down, f


def look_at_retina(centre: ArrayLike, target: ArrayLike, up: ArrayLike, extent: float, width: int,
                   height: int, distance: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A retina frame ``(o, ex, ey)`` facing ``target``, ``extent`` world units wide, square pixels.

    Parameters
    ----------
    centre : (3,) array_like
        The point the retina's middle is placed at (moved ``distance`` towards ``target``).
    target, up : (3,) array_like
        Viewing direction ``target - centre`` and up vector (image top), as in Mitsuba's ``look_at``.
    extent : float
        Width of the retina in world units (> 0).
    width, height : int
        Pixels; ``ex`` and ``ey`` have length ``extent / width``.

    Returns
    -------
    origin, ex, ey : (3,) ndarray
    """
    c = as_vector("centre", centre)
    t = as_vector("target", target)
    u = as_vector("up", up, nonzero=True)
    if not np.isfinite(extent) or extent <= 0:
        raise CameraError(f"`extent`: expected a positive retina width in world units, got {extent!r}")
    width = as_positive_int("width", width)
    height = as_positive_int("height", height)
    if np.linalg.norm(t - c) == 0:
        raise CameraError(f"`target`: expected a point different from the centre {c.tolist()}, got {t.tolist()}")
    r, down, f = _frame(t - c, u)
    s = extent / width
    mid = c + distance * f
    ex, ey = r * s, down * s
    o = mid - 0.5 * width * ex - 0.5 * height * ey
    return o, ex, ey


def _retina(retina: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(retina, dict):
        try:
            retina = (retina["origin"], retina["ex"], retina["ey"])
        except KeyError as e:
            raise CameraError(f"`retina`: missing key {e.args[0]!r} (expected origin, ex, ey)") from None
    if not isinstance(retina, (tuple, list)) or len(retina) != 3:
        raise CameraError(f"`retina`: expected (origin, ex, ey) or a dict with those keys, got {describe(retina)}")
    return (as_vector("retina.origin", retina[0]), as_vector("retina.ex", retina[1], nonzero=True),
            as_vector("retina.ey", retina[2], nonzero=True))


def x_fov(fov: float, fov_axis: str, width: int, height: int) -> float:
    """Horizontal field of view in degrees, from Mitsuba's ``fov`` and ``fov_axis`` (``parse_fov``)."""
    aspect = width / height
    axes = ("x", "y", "diagonal", "smaller", "larger")
    if fov_axis not in axes:
        raise CameraError(f"`fov_axis`: expected one of {', '.join(axes)}, got {fov_axis!r}")
    if not np.isfinite(fov) or not 0 < fov < 180:
        raise CameraError(f"`fov`: expected a field of view in degrees in (0, 180), got {fov!r}")
    if fov_axis == "smaller":
        fov_axis = "y" if aspect > 1 else "x"
    elif fov_axis == "larger":
        fov_axis = "x" if aspect > 1 else "y"
    if fov_axis == "x":
        res = fov
    elif fov_axis == "y":
        res = np.degrees(2 * np.arctan(np.tan(0.5 * np.radians(fov)) * aspect))
    else:
        diag = 2 * np.tan(0.5 * np.radians(fov))
        w = diag / np.sqrt(1 + 1 / aspect**2)
        res = np.degrees(2 * np.arctan(w * 0.5))
    if not 0 < res < 180:
        raise CameraError(f"`fov`: the horizontal field of view must be in (0, 180), got {res!r}")
    return float(res)


def _pinhole_map(centre_h: np.ndarray) -> np.ndarray:
    """``C w^T`` with ``w`` the plane at infinity (finite C): rank 1, eigen-plane at infinity."""
    return np.outer(centre_h, [0.0, 0, 0, 1])


def pinhole(centre: ArrayLike, *, retina: Any = None, target: ArrayLike | None = None,
            up: ArrayLike = (0, 1, 0), fov: float | None = None, fov_axis: str = "x",
            width: int, height: int, distance: float = 1.0) -> LinearCamera:
    """A pinhole (central perspective) camera: every ray passes through ``centre``.

    Give either an explicit ``retina=(origin, ex, ey)``, or ``target``/``up``/``fov`` the way Mitsuba's
    ``perspective`` takes them (``fov`` in degrees along ``fov_axis``; the retina is placed
    ``distance`` in front of the centre). The image is an ordinary photograph.

    Parameters
    ----------
    centre : (3,) array_like
    retina : (origin, ex, ey), optional
    target, up : (3,) array_like, optional
    fov : float, optional
    fov_axis : {'x', 'y', 'diagonal', 'smaller', 'larger'}
    width, height : int
    distance : float
        Centre-to-retina distance for the look-at form (the image does not depend on it).

    Examples
    --------
    >>> cam = pinhole([0, 0, 0], target=[0, 0, 1], fov=90, width=64, height=48)
    >>> cam.type
    'pinhole'
    """
    C = as_vector("centre", centre)
    width = as_positive_int("width", width)
    height = as_positive_int("height", height)
    if retina is None:
        if target is None or fov is None:
            raise CameraError("`retina`: expected either retina=(origin, ex, ey) or both target= and fov=")
        if not np.isfinite(distance) or distance <= 0:
            raise CameraError(f"`distance`: expected a positive number, got {distance!r}")
        fx = x_fov(fov, fov_axis, width, height)
        extent = 2 * distance * np.tan(np.radians(fx) / 2)
        o, ex, ey = look_at_retina(C, target, up, extent, width, height, distance)
    else:
        o, ex, ey = _retina(retina)
    return LinearCamera(_pinhole_map(np.append(C, 1.0)), o, ex, ey, width, height)


def from_perspective(to_world: ArrayLike, fov: float, width: int, height: int, *, fov_axis: str = "x",
                     near_clip: float = 0.01) -> LinearCamera:
    """The pinhole equal to Mitsuba's ``perspective`` sensor with this ``to_world`` (4x4) and ``fov``.

    The camera looks along local +z, image left is local +x and image top local +y (Mitsuba's
    convention); the retina is put on the near-clip plane so ray origins coincide with Mitsuba's.
    """
    T = as_float_array("to_world", to_world, (4, 4))
    width = as_positive_int("width", width)
    height = as_positive_int("height", height)
    if not np.isfinite(near_clip) or near_clip <= 0:
        raise CameraError(f"`near_clip`: expected a positive number, got {near_clip!r}")
    tx = np.tan(np.radians(x_fov(fov, fov_axis, width, height)) / 2)
    ty = tx * height / width
    z = near_clip
    o_local = np.array([tx * z, ty * z, z, 1.0])
    ex_local = np.array([-2 * tx * z / width, 0, 0, 0])
    ey_local = np.array([0, -2 * ty * z / height, 0, 0])
    C = T @ np.array([0, 0, 0, 1.0])
    o, ex, ey = T @ o_local, T @ ex_local, T @ ey_local
    return LinearCamera(_pinhole_map(C / C[3]), o[:3] / o[3], ex[:3], ey[:3], width, height)


def orthographic(direction: ArrayLike, *, retina: Any, width: int, height: int) -> LinearCamera:
    """An orthographic camera: all rays parallel to ``direction`` (a pinhole with its centre at infinity).

    The image has no perspective: parallel lines stay parallel and sizes do not shrink with distance.
    The map is ``C w^T`` with ``C = (direction, 0)`` and ``w`` a plane parallel to the retina, one unit
    behind it (docs/camera-model.md, section 2, the pinhole caveat).

    Parameters
    ----------
    direction : (3,) array_like
        Ray direction; its sign does not matter (rays leave the retina on the side of ``ex x ey``).
    retina : (origin, ex, ey)
    width, height : int
    """
    d = as_vector("direction", direction, nonzero=True)
    o, ex, ey = _retina(retina)
    n = np.cross(ex, ey)
    nn = np.linalg.norm(n)
    if nn == 0:
        raise CameraError("`retina`: ex and ey are parallel")
    n /= nn
    if abs(n @ d) <= 1e-9 * np.linalg.norm(d):
        raise CameraError(f"`direction`: the retina is parallel to all rays (direction {d.tolist()} lies in "
                          "the retina plane)")
    w = np.append(n, -(n @ o) - 1.0)  # plane n.(x - o) = -1: one unit behind the retina
    return LinearCamera(np.outer(np.append(d, 0.0), w), o, ex, ey, width, height)


def _slit(name: str, slit: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(slit, dict):
        try:
            slit = (slit["point"], slit["direction"])
        except KeyError as e:
            raise CameraError(f"`{name}`: missing key {e.args[0]!r} (expected point, direction)") from None
    if not isinstance(slit, (tuple, list)) or len(slit) != 2:
        raise CameraError(f"`{name}`: expected (point, direction), got {describe(slit)}")
    return as_vector(f"{name}.point", slit[0]), as_vector(f"{name}.direction", slit[1], nonzero=True)


def _local_similarity(points: np.ndarray, size: float) -> np.ndarray:
    """Affine frame (4x4) at the first finite homogeneous column of ``points``, unit length ``size``."""
    F = np.eye(4)
    F[:3, :3] *= size
    finite = [p for p in points.T if abs(p[3]) > 0]
    if finite:
        F[:3, 3] = finite[0][:3] / finite[0][3]
    return F


def _conjugate(F: np.ndarray, A_local: np.ndarray) -> np.ndarray:
    """``F A F^-1`` for an affine ``F``: a map built in a local frame, expressed in the world."""
    Fi = np.eye(4)
    Fi[:3, :3] = np.linalg.inv(F[:3, :3])
    Fi[:3, 3] = -Fi[:3, :3] @ F[:3, 3]
    return F @ A_local @ Fi


def _two_slit_map(S1: np.ndarray, S2: np.ndarray, names: tuple[str, str], size: float | None = None) -> np.ndarray:
    """Projector with kernel span(S1) and fixed space span(S2) (columns: homogeneous points).

    Built in a frame at the first slit's point (unit length ``size``, default the distance between the
    slits' points), so that the skewness test and the inverse do not depend on where the slits are.
    """
    B = np.concatenate([S1, S2], axis=1)
    if size is None:
        fin = [p[:3] / p[3] for p in B.T if abs(p[3]) > 0]
        size = float(np.linalg.norm(fin[1] - fin[0])) if len(fin) == 2 else 1.0
        size = size if size > 0 else 1.0
    F = _local_similarity(B, size)
    Fi = np.eye(4)
    Fi[:3, :3] = np.eye(3) / size
    Fi[:3, 3] = -F[:3, 3] / size
    Bl = Fi @ B
    Bn = Bl / np.linalg.norm(Bl, axis=0)
    if abs(np.linalg.det(Bn)) <= 1e-10:
        raise CameraError(f"`{names[0]}`, `{names[1]}`: the two slits meet or are parallel (they must be skew)")
    return _conjugate(F, Bl @ np.diag([0.0, 0, 1, 1]) @ np.linalg.inv(Bl))


def two_slit(slit1: Any, slit2: Any, *, retina: Any, width: int, height: int) -> LinearCamera:
    """A two-slit (crossed-slits, XSlit) camera: every ray meets both slits.

    The image stretches differently along and across the slits: straight lines become conics (a
    line parallel to a slit stays straight). Zomet et al.'s crossed-slits projection.

    Parameters
    ----------
    slit1, slit2 : (point, direction)
        Two skew lines, each as an affine point and a direction (or a dict with those keys).
    retina : (origin, ex, ey)
    width, height : int

    Examples
    --------
    >>> cam = two_slit(([0, 0, 0], [0, 1, 0]), ([0, 0, 1], [1, 0, 0]),
    ...                retina=([-1, -0.75, 3], [1 / 32, 0, 0], [0, 1 / 32, 0]), width=64, height=48)
    >>> cam.kind
    'two-slit'
    """
    p1, d1 = _slit("slit1", slit1)
    p2, d2 = _slit("slit2", slit2)
    if np.linalg.norm(np.cross(d1, d2)) <= 1e-9 * np.linalg.norm(d1) * np.linalg.norm(d2):
        raise CameraError(f"`slit1`, `slit2`: the slits are parallel (directions {d1.tolist()} and "
                          f"{d2.tolist()}); they must be skew")
    o, ex, ey = _retina(retina)
    # skew: the distance between the slits, against the size of the set-up (not the Plücker moments, which
    # grow with the distance from the origin)
    n12 = np.cross(d1, d2)
    gap = abs((p2 - p1) @ n12) / np.linalg.norm(n12)
    size = max(np.linalg.norm(p2 - p1), np.linalg.norm(ex) * width, np.linalg.norm(ey) * height)
    if gap <= 1e-9 * size:
        raise CameraError(f"`slit1`, `slit2`: the slits meet (through {p1.tolist()} and {p2.tolist()}, {gap:.3g} "
                          "apart); they must be skew")
    S1 = np.stack([np.append(p1, 1.0), np.append(d1, 0.0)], axis=1)
    S2 = np.stack([np.append(p2, 1.0), np.append(d2, 0.0)], axis=1)
    return LinearCamera(_two_slit_map(S1, S2, ("slit1", "slit2")), o, ex, ey, width, height)


def pushbroom(slit: Any, *, plane_normal: ArrayLike | None = None, retina: Any, width: int,
              height: int) -> LinearCamera:
    """A pushbroom camera: rays meet the ``slit`` (the sensor's path) and are parallel to one plane.

    It is a two-slit camera whose second slit is the line at infinity of the planes normal to
    ``plane_normal`` (default: the slit direction, the classical orthogonal pushbroom). Along the slit
    the image is orthographic, across it perspective: a satellite or a slit-scan street panorama.

    Parameters
    ----------
    slit : (point, direction)
        The path of the moving 1D sensor.
    plane_normal : (3,) array_like, optional
        Normal of the planes the rays are parallel to; must not be orthogonal to the slit direction.
    retina : (origin, ex, ey)
    width, height : int
    """
    p, d = _slit("slit", slit)
    nrm = d if plane_normal is None else as_vector("plane_normal", plane_normal, nonzero=True)
    if abs(nrm @ d) <= 1e-9 * np.linalg.norm(nrm) * np.linalg.norm(d):
        raise CameraError(f"`plane_normal`: the slit direction {d.tolist()} lies in the ray planes normal to "
                          f"{nrm.tolist()}, so the slit meets the slit at infinity; choose a normal with a "
                          "component along the slit")
    a = np.cross(nrm, [1.0, 0, 0] if abs(nrm[0]) < 0.9 * np.linalg.norm(nrm) else [0, 1.0, 0])
    b = np.cross(nrm, a)
    S1 = np.stack([np.append(p, 1.0), np.append(d, 0.0)], axis=1)
    S2 = np.stack([np.append(a / np.linalg.norm(a), 0.0), np.append(b / np.linalg.norm(b), 0.0)], axis=1)
    o, ex, ey = _retina(retina)
    return LinearCamera(_two_slit_map(S1, S2, ("slit", "plane_normal")), o, ex, ey, width, height)


def pencil(axis: Any, *, plane_direction: ArrayLike, twist: float, retina: Any, width: int,
           height: int) -> LinearCamera:
    """A pencil (parabolic) camera: every ray meets the ``axis``, and the rays through the axis point
    ``p + t a`` lie in the plane containing the axis and the direction ``b + t k (a x b)`` (unit ``a``,
    ``b`` normalized orthogonal to ``a``, ``k = twist``).

    The plane of rays turns by ``atan(k t)`` along the axis: one end of the image sees the scene in one
    plane, the other end in a plane turned by up to 90 degrees. Reduced form ``diag(U, U)`` (Table 2).

    Parameters
    ----------
    axis : (point, direction)
    plane_direction : (3,) array_like
        ``b``: a direction (not along the axis) in the plane of rays through ``point``.
    twist : float
        ``k`` (1 / world unit), non-zero.
    retina : (origin, ex, ey)
    width, height : int
    """
    p, a = _slit("axis", axis)
    b = as_vector("plane_direction", plane_direction, nonzero=True)
    if not np.isfinite(twist) or twist == 0:
        raise CameraError(f"`twist`: expected a non-zero finite number (1 / world unit), got {twist!r}")
    a = a / np.linalg.norm(a)
    b = b - (b @ a) * a
    if np.linalg.norm(b) <= 1e-9:
        raise CameraError(f"`plane_direction`: expected a direction not along the axis {a.tolist()}, got "
                          f"{plane_direction!r}")
    b = b / np.linalg.norm(b)
    c = twist * np.cross(a, b)
    e0, e1, e2, e3 = np.append(b, 0.0), np.append(p, 1.0), np.append(c, 0.0), np.append(a, 0.0)
    B = np.stack([e0, e1, e2, e3], axis=1)
    N = np.zeros((4, 4))
    N[1, 0] = 1.0
    N[3, 2] = 1.0
    o, ex, ey = _retina(retina)
    return LinearCamera(B @ N @ np.linalg.inv(B), o, ex, ey, width, height)


def oblique(point: ArrayLike, axis: ArrayLike, *, twist: float, retina: Any, width: int,
            height: int) -> LinearCamera:
    """An oblique camera: no two rays meet (Pajdla's oblique camera, Yu-McMillan's bilinear camera).

    The rays are a linear twist about an axis: the ray through ``point + r`` (``r`` orthogonal to the
    unit ``axis`` ``a``) has direction ``a + twist * (a x r)``. The image of the axis' neighbourhood is
    nearly orthographic; off-axis the view direction swirls, so straight lines bend into S-curves.

    Parameters
    ----------
    point : (3,) array_like
        A point of the axis.
    axis : (3,) array_like
        Axis direction.
    twist : float
        Non-zero rate (radians per unit radius, to first order).
    retina : (origin, ex, ey)
    width, height : int
    """
    p = as_vector("point", point)
    a = as_vector("axis", axis, nonzero=True)
    if not np.isfinite(twist) or twist == 0:
        raise CameraError(f"`twist`: expected a non-zero finite number, got {twist!r}")
    a = a / np.linalg.norm(a)
    u = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = u, v, a, p
    k = float(twist)
    J = np.array([[0.0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1 / k], [0, 0, -k, 0]])
    o, ex, ey = _retina(retina)
    return LinearCamera(T @ J @ np.linalg.inv(T), o, ex, ey, width, height)


def from_map(map: ArrayLike, *, retina: Any, width: int, height: int) -> LinearCamera:
    """A camera from any admissible 4x4 map and a retina frame."""
    o, ex, ey = _retina(retina)
    return LinearCamera(map, o, ex, ey, width, height)


def from_lines(lines: ArrayLike, *, retina: Any, width: int, height: int) -> LinearCamera:
    """The camera of the linear congruence spanned by 4 lines (Plücker (d; m), shape (4, 6)).

    Three lines through one point give that pinhole. See :class:`cameras.LinearCongruence`.
    """
    cong = LinearCongruence.from_lines(lines)
    o, ex, ey = _retina(retina)
    return LinearCamera(cong.to_map(), o, ex, ey, width, height)


def from_glc(rays: ArrayLike, *, retina: Any, width: int, height: int,
             world_from_glc: ArrayLike | None = None) -> LinearCamera:
    """Yu and McMillan's General Linear Camera of three generator rays in two-plane form.

    Parameters
    ----------
    rays : (3, 4) array_like
        ``(s, t, u, v)`` per generator: the ray through ``(s, t, 0)`` and ``(u, v, 1)`` in the GLC's
        frame. The camera's rays are the affine combinations of the generators.
    world_from_glc : (4, 4) array_like, optional
        Affine transform from the GLC frame (planes z = 0 and z = 1) to the world.
    retina, width, height
        As for the other constructors (world coordinates).
    """
    o, ex, ey = _retina(retina)
    if world_from_glc is None:
        return LinearCamera(glc_congruence(rays).to_map(), o, ex, ey, width, height)
    # the map is solved in the GLC frame (unit-sized) and then moved: solving it from world Plücker
    # coordinates far from the origin loses the precision the classification needs
    T = as_float_array("world_from_glc", world_from_glc, (4, 4))
    Ti = np.linalg.inv(T)
    local = LinearCamera(glc_congruence(rays).to_map(), Ti[:3, :3] @ o + Ti[:3, 3], Ti[:3, :3] @ ex,
                         Ti[:3, :3] @ ey, width, height)
    return local.transformed(T)



#: Camera types :func:`look_at` builds.
VIEW_KINDS = ("pinhole", "orthographic", "two-slit", "pushbroom", "pencil", "oblique")


def look_at(kind: str, eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0, 1, 0), *, fov: float = 40.0,
            width: int, height: int, extent: float | None = None, slit_ratio: float = 2.5,
            twist: float | None = None) -> LinearCamera:
    """A camera of any kind placed like a photographer's: retina centred at ``eye``, facing ``target``.

    The local frame has x to the image right, y down the image and z towards ``target``; the retina is
    the plane through ``eye`` normal to z, with square pixels.

    * ``pinhole``: centre one unit behind the retina, horizontal field of view ``fov``.
    * ``orthographic``: rays along z; the retina is ``extent`` wide (default: what the pinhole sees of the
      plane through ``target``).
    * ``two-slit``: a vertical slit one unit behind the retina (horizontal field of view ``fov``) and a
      horizontal slit ``slit_ratio`` units behind it (a narrower vertical field): crossed slits.
    * ``pushbroom``: a horizontal slit behind the retina, rays in planes normal to it: orthographic
      across ``extent`` horizontally, perspective vertically (vertical field of view ``fov * H / W``).
    * ``pencil``: rays meet a horizontal axis behind the retina (horizontal field of view ``fov``); the ray
      planes turn along it (``twist``, default ``3 / extent``), which shears the image.
    * ``oblique``: a twist of rate ``twist`` (default ``0.5 / extent``) about the viewing axis.

    Parameters
    ----------
    kind : {'pinhole', 'orthographic', 'two-slit', 'pushbroom', 'pencil', 'oblique'}
    eye, target, up : (3,) array_like
    fov : float
        Degrees.
    width, height : int
    extent : float, optional
        Retina width in world units for the non-central kinds.

    Examples
    --------
    >>> cam = look_at("two-slit", [0, 0, 4], [0, 0, 0], width=64, height=48)
    >>> cam.type
    'two-slit'
    """
    if kind not in VIEW_KINDS:
        raise CameraError(f"`kind`: expected one of {', '.join(VIEW_KINDS)}, got {kind!r}")
    e = as_vector("eye", eye)
    t = as_vector("target", target)
    u = as_vector("up", up, nonzero=True)
    width = as_positive_int("width", width)
    height = as_positive_int("height", height)
    if np.linalg.norm(t - e) == 0:
        raise CameraError(f"`target`: expected a point different from `eye` {e.tolist()}, got {t.tolist()}")
    if not np.isfinite(fov) or not 0 < fov < 180:
        raise CameraError(f"`fov`: expected degrees in (0, 180), got {fov!r}")
    r, down, f = _frame(t - e, u)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = r, down, f, e
    tan = np.tan(np.radians(fov) / 2)
    if extent is None:
        extent = 2 * tan * np.linalg.norm(t - e)
    if not np.isfinite(extent) or extent <= 0:
        raise CameraError(f"`extent`: expected a positive width in world units, got {extent!r}")
    if kind in ("pinhole", "two-slit"):
        extent_local = 2 * tan  # one unit behind the retina gives the field of view
    else:
        extent_local = extent
    s = extent_local / width
    ex, ey = np.array([s, 0, 0.0]), np.array([0, s, 0.0])
    o = -0.5 * width * ex - 0.5 * height * ey
    ret = (o, ex, ey)
    kw = dict(retina=ret, width=width, height=height)
    if kind == "pinhole":
        cam = pinhole([0, 0, -1.0], **kw)
    elif kind == "orthographic":
        cam = orthographic([0, 0, 1.0], **kw)
    elif kind == "two-slit":
        if not np.isfinite(slit_ratio) or slit_ratio <= 0 or slit_ratio == 1:
            raise CameraError(f"`slit_ratio`: expected a positive number other than 1, got {slit_ratio!r}")
        cam = two_slit(([0, 0, -1.0], [0, 1.0, 0]), ([0, 0, -float(slit_ratio)], [1.0, 0, 0]), **kw)
    elif kind == "pushbroom":
        vtan = np.tan(np.radians(fov * height / width) / 2)
        depth = 0.5 * height * s / vtan
        cam = pushbroom(([0, 0, -depth], [1.0, 0, 0]), **kw)
    elif kind == "pencil":
        k = 3.0 / extent if twist is None else twist
        depth = 0.5 * extent / tan  # the axis sits where the pinhole of the same field of view would
        cam = pencil(([0, 0, -depth], [1.0, 0, 0]), plane_direction=[0, 0, 1.0], twist=k, **kw)
    else:
        k = 0.5 / extent if twist is None else twist
        cam = oblique([0, 0, 0.0], [0, 0, 1.0], twist=k, **kw)
    return cam.transformed(T)
