"""Pure NumPy geometry of the grasp views: meshes of cones, arrows, rings and spheres, the
colours of contact forces, the force scale and the camera. No Meshcat here, so every shape
can be checked numerically.

Conventions (drawn as in docs/concepts.md, base frame of the hand or the grasp's frame):

- **Friction cone**: the cone of admissible finger forces ``f = x1 t1 + x2 t2 + x3 n``
  (``x3 >= 0``, ``|(x1, x2)| <= mu x3``) contains the inward normal ``n`` and so opens *into*
  the object, where the object hides it. It is drawn mirrored onto the finger's side: apex at
  the contact point, axis ``-n`` (the outward normal), half-angle ``atan(mu)``.
- **Contact force**: the force the finger applies to the object, drawn as an arrow that
  *ends* at the contact point: from ``p - s f`` to ``p`` (``s`` the force scale [m/N]). An
  admissible force's arrow therefore lies inside its drawn cone.
- **Torsion** (soft fingers): a ring of radius ``mu_t`` [m] (the torsional friction length,
  ``|x4| <= mu_t x3``) in the tangent plane around the contact, drawn to true size, and an arc
  along it covering the fraction ``|x4| / (mu_t x3)`` of the turn, in the sense of ``x4``
  (right hand about ``n``).
- **Colour of a force**: its cone usage ``u`` (:func:`cone_usage`): 0 along the normal, 1 on
  the cone's boundary; green (0) to yellow (0.5) to red (1), magenta outside the cone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Colours (0xRRGGBB) of the scene's parts.
CONE_COLOR = 0x00A8E8  # friction cones and torsion rings
OBJECT_COLOR = 0xB0B0B8  # the grasped object
WRENCH_COLOR = 0x3A0CA3  # the object wrench arrow
MOMENT_COLOR = 0x7209B7  # the object moment arrow
OUTSIDE_COLOR = 0xFF00FF  # a force outside its cone
MARKER_COLOR = 0x404040  # the reference point marker
COLLISION_COLOR = 0xE63946  # a hand link inside the object (or inside another link)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh: ``vertices (N, 3)`` [m], ``faces (M, 3)`` vertex indices."""

    vertices: np.ndarray
    faces: np.ndarray

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float).reshape(-1, 3)
        f = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)

    @staticmethod
    def concatenate(meshes: Sequence[Mesh]) -> Mesh:
        vertices, faces, offset = [], [], 0
        for m in meshes:
            vertices.append(m.vertices)
            faces.append(m.faces + offset)
            offset += len(m.vertices)
        if not vertices:
            return Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
        return Mesh(np.vstack(vertices), np.vstack(faces))

    def transformed(self, T: np.ndarray) -> Mesh:
        """The mesh moved by the homogeneous transform ``T (4 x 4)``."""
        T = np.asarray(T, dtype=float)
        return Mesh(self.vertices @ T[:3, :3].T + T[:3, 3], self.faces)


def _unit(v: Sequence[float] | np.ndarray, name: str = "vector") -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(3)
    n = float(np.linalg.norm(v))
    if not math.isfinite(n) or n < 1e-300:
        raise ValueError(f"{name} must be a non-zero finite 3-vector, got {v.tolist()}")
    return v / n


def frame_with_axis(axis: Sequence[float] | np.ndarray) -> np.ndarray:
    """A right-handed orthonormal frame ``[u v axis]`` (3 x 3) whose third column is ``axis``."""
    w = _unit(axis, "axis")
    k = int(np.argmin(np.abs(w)))
    e = np.zeros(3)
    e[k] = 1.0
    u = e - (e @ w) * w
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(w, u), w])


# ---------------------------------------------------------------------------------------------
# Meshes


def cone_mesh(
    apex: Sequence[float] | np.ndarray,
    axis: Sequence[float] | np.ndarray,
    half_angle: float,
    height: float,
    segments: int = 48,
) -> Mesh:
    """The lateral surface of a circular cone: apex at ``apex`` [m], opening along ``axis``,
    ``half_angle`` [rad] between axis and surface, ``height`` [m] along the axis (base radius
    ``height tan(half_angle)``). Vertex 0 is the apex; vertices 1.. the base rim."""
    if not 0.0 < half_angle < math.pi / 2:
        raise ValueError(f"half_angle must be in (0, pi/2), got {half_angle}")
    R = frame_with_axis(axis)
    apex = np.asarray(apex, dtype=float).reshape(3)
    t = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    r = height * math.tan(half_angle)
    rim = apex + height * R[:, 2] + r * (np.outer(np.cos(t), R[:, 0]) + np.outer(np.sin(t), R[:, 1]))
    i = np.arange(segments)
    faces = np.column_stack([np.zeros(segments, dtype=np.int64), 1 + i, 1 + (i + 1) % segments])
    return Mesh(np.vstack([apex, rim]), faces)


def tube_mesh(path: np.ndarray, radius: float, segments: int = 12, closed: bool = False) -> Mesh:
    """A tube of ``radius`` [m] along the polyline ``path (N, 3)`` (closed: a loop)."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    n = len(path)
    if n < 2:
        raise ValueError("a tube needs at least 2 points")
    if closed:
        tangents = np.roll(path, -1, axis=0) - np.roll(path, 1, axis=0)
    else:
        tangents = np.gradient(path, axis=0)
    rings = []
    u_prev = None
    for p, tan in zip(path, tangents):
        R = frame_with_axis(tan)
        u = R[:, 0]
        if u_prev is not None:  # parallel transport: keep the ring's seam from twisting
            u = u_prev - (u_prev @ R[:, 2]) * R[:, 2]
            u /= np.linalg.norm(u)
        v = np.cross(R[:, 2], u)
        u_prev = u
        a = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
        rings.append(p + radius * (np.outer(np.cos(a), u) + np.outer(np.sin(a), v)))
    vertices = np.vstack(rings)
    faces = []
    last = n if closed else n - 1
    for i in range(last):
        j = (i + 1) % n
        for s in range(segments):
            i0, i1 = i * segments + s, i * segments + (s + 1) % segments
            j1, j0 = j * segments + (s + 1) % segments, j * segments + s
            faces += [[i0, i1, j1], [i0, j1, j0]]
    return Mesh(vertices, np.array(faces))


def ring_mesh(
    center: Sequence[float] | np.ndarray,
    axis: Sequence[float] | np.ndarray,
    radius: float,
    tube_radius: float,
    start: float = 0.0,
    sweep: float = 2 * math.pi,
    segments: int = 64,
) -> Mesh:
    """A ring (torus) or an arc of it: centre line the circle of ``radius`` [m] about ``axis``
    through ``center``, from angle ``start`` over ``sweep`` [rad] (right hand about ``axis``,
    angle 0 along the first axis of :func:`frame_with_axis`)."""
    R = frame_with_axis(axis)
    closed = abs(abs(sweep) - 2 * math.pi) < 1e-12
    count = segments if closed else max(2, int(math.ceil(segments * abs(sweep) / (2 * math.pi))) + 1)
    t = start + np.linspace(0.0, sweep, count, endpoint=not closed)
    path = np.asarray(center, dtype=float) + radius * (np.outer(np.cos(t), R[:, 0]) + np.outer(np.sin(t), R[:, 1]))
    return tube_mesh(path, tube_radius, closed=closed)


def cylinder_mesh(start: np.ndarray, end: np.ndarray, radius: float, segments: int = 24, caps: bool = True) -> Mesh:
    """A solid cylinder of ``radius`` [m] from ``start`` to ``end`` [m]."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    R = frame_with_axis(end - start)
    a = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    circle = radius * (np.outer(np.cos(a), R[:, 0]) + np.outer(np.sin(a), R[:, 1]))
    vertices = [start + circle, end + circle]
    faces = []
    for s in range(segments):
        t = (s + 1) % segments
        faces += [[s, t, segments + t], [s, segments + t, segments + s]]
    if caps:
        vertices.append(np.vstack([start, end]))
        c0, c1 = 2 * segments, 2 * segments + 1
        for s in range(segments):
            t = (s + 1) % segments
            faces += [[c0, t, s], [c1, segments + s, segments + t]]
    return Mesh(np.vstack(vertices), np.array(faces))


def solid_cone_mesh(base: np.ndarray, tip: np.ndarray, radius: float, segments: int = 24) -> Mesh:
    """A solid cone from a disk of ``radius`` [m] at ``base`` to the point ``tip`` [m]."""
    base, tip = np.asarray(base, dtype=float), np.asarray(tip, dtype=float)
    R = frame_with_axis(tip - base)
    a = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    rim = base + radius * (np.outer(np.cos(a), R[:, 0]) + np.outer(np.sin(a), R[:, 1]))
    vertices = np.vstack([rim, tip, base])
    faces = []
    for s in range(segments):
        t = (s + 1) % segments
        faces += [[s, t, segments], [s, segments + 1, t]]
    return Mesh(vertices, np.array(faces))


@dataclass(frozen=True)
class ArrowStyle:
    """Sizes of an arrow [m]: shaft radius, head radius, head length."""

    shaft_radius: float
    head_radius: float
    head_length: float

    @classmethod
    def for_length_scale(cls, length: float) -> ArrowStyle:
        """Arrow sizes for a scene of characteristic ``length`` [m]."""
        return cls(0.035 * length, 0.085 * length, 0.22 * length)


def arrow_mesh(tail: Sequence[float] | np.ndarray, head: Sequence[float] | np.ndarray, style: ArrowStyle) -> Mesh:
    """An arrow from ``tail`` to its tip at ``head`` [m]: a shaft and a conical head. The head
    is shortened (and the shaft dropped) when the arrow is shorter than the head."""
    tail, head = np.asarray(tail, dtype=float), np.asarray(head, dtype=float)
    length = float(np.linalg.norm(head - tail))
    if length < 1e-12:
        return Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    d = (head - tail) / length
    head_length = min(style.head_length, 0.6 * length)
    head_radius = style.head_radius * head_length / style.head_length
    neck = head - head_length * d
    parts = [solid_cone_mesh(neck, head, head_radius)]
    if length > head_length:
        parts.append(cylinder_mesh(tail, neck, min(style.shaft_radius, 0.5 * head_radius)))
    return Mesh.concatenate(parts)


def sphere_mesh(center: Sequence[float] | np.ndarray, radius: float, rings: int = 16, segments: int = 32) -> Mesh:
    """A UV sphere of ``radius`` [m] about ``center``."""
    center = np.asarray(center, dtype=float)
    theta = np.linspace(0.0, math.pi, rings + 1)[1:-1]
    phi = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    ring_points = np.stack(
        [
            np.outer(np.sin(theta), np.cos(phi)),
            np.outer(np.sin(theta), np.sin(phi)),
            np.outer(np.cos(theta), np.ones_like(phi)),
        ],
        axis=-1,
    ).reshape(-1, 3)
    vertices = center + radius * np.vstack([[0, 0, 1], ring_points, [0, 0, -1]])
    faces = []
    top, bottom = 0, len(vertices) - 1
    for s in range(segments):
        faces.append([top, 1 + s, 1 + (s + 1) % segments])
    for r in range(rings - 2):
        for s in range(segments):
            a, b = 1 + r * segments + s, 1 + r * segments + (s + 1) % segments
            c, d = a + segments, b + segments
            faces += [[a, c, d], [a, d, b]]
    base = 1 + (rings - 2) * segments
    for s in range(segments):
        faces.append([bottom, base + (s + 1) % segments, base + s])
    return Mesh(vertices, np.array(faces))


# ---------------------------------------------------------------------------------------------
# Forces


def contact_force(frame: np.ndarray, x_i: Sequence[float] | np.ndarray) -> np.ndarray:
    """The force ``f = x1 t1 + x2 t2 + x3 n`` [N] of the contact wrench ``x_i`` (frame ``R_i``)."""
    return np.asarray(frame, dtype=float) @ np.asarray(x_i, dtype=float)[:3]


def cone_usage(model: str, mu: float, mu_t: float | None, x_i: Sequence[float] | np.ndarray) -> float:
    """How far the contact wrench ``x_i`` is out towards its cone's boundary:

    - pcwf: ``|(x1, x2)| / (mu x3)``
    - sfce: ``sqrt((x1^2 + x2^2)/mu^2 + x4^2/mu_t^2) / x3``
    - sfcl: ``(|(x1, x2)|/mu + |x4|/mu_t) / x3``

    0 along the normal, 1 on the boundary, above 1 outside (``inf`` for a pull, ``x3 <= 0``,
    unless ``x_i = 0``, which gives 0).
    """
    x = np.asarray(x_i, dtype=float)
    x1, x2, x3 = (float(v) for v in x[:3])
    tangential = math.hypot(x1, x2)
    if model == "pcwf":
        lhs = tangential / mu
    else:
        if mu_t is None or x.size < 4:
            raise ValueError(f"a {model} contact needs mu_t and 4 components")
        x4 = float(x[3])
        if model == "sfce":
            lhs = math.sqrt((tangential / mu) ** 2 + (x4 / mu_t) ** 2)
        elif model == "sfcl":
            lhs = tangential / mu + abs(x4) / mu_t
        else:
            raise ValueError(f"unknown contact model {model!r}")
    if x3 <= 0.0:
        return 0.0 if lhs == 0.0 and x3 == 0.0 else math.inf
    return lhs / x3


def usage_color(usage: float) -> int:
    """0xRRGGBB for a cone usage: green (0), yellow (0.5), red (1), magenta beyond 1."""
    if not math.isfinite(usage) or usage > 1.0 + 1e-9:
        return OUTSIDE_COLOR
    u = min(max(usage, 0.0), 1.0)
    if u <= 0.5:  # green (0x1a9850) -> yellow (0xf0c000)
        a, b, s = (0x1A, 0x98, 0x50), (0xF0, 0xC0, 0x00), u / 0.5
    else:  # yellow -> red (0xd7191c)
        a, b, s = (0xF0, 0xC0, 0x00), (0xD7, 0x19, 0x1C), (u - 0.5) / 0.5
    r, g, bl = (round(a[k] + s * (b[k] - a[k])) for k in range(3))
    return (r << 16) | (g << 8) | bl


def nice_scale(value: float) -> float:
    """The largest of 1, 2, 2.5, 5 times a power of ten not above ``value`` (> 0)."""
    if not value > 0 or not math.isfinite(value):
        raise ValueError(f"scale must be finite and > 0, got {value}")
    exponent = math.floor(math.log10(value))
    for m in (5.0, 2.5, 2.0, 1.0):
        s = m * 10.0**exponent
        if s <= value * (1 + 1e-12):
            return s
    return 10.0**exponent  # pragma: no cover


def default_force_scale(forces: np.ndarray, length: float, fraction: float = 0.7) -> float:
    """A force scale [m/N]: the largest force drawn about ``fraction`` of ``length`` [m] long,
    rounded down to 1, 2, 2.5 or 5 times a power of ten (so it reads well in the legend)."""
    f = np.asarray(forces, dtype=float).reshape(-1, 3)
    top = float(np.linalg.norm(f, axis=1).max(initial=0.0))
    if top <= 0.0 or not math.isfinite(top):
        return nice_scale(fraction * length)  # 1 N drawn as a fraction of the scene
    return nice_scale(fraction * length / top)


def format_length(meters: float) -> str:
    """A length for the legend: ``5 mm``, ``2 cm``, ``0.5 m``."""
    if meters >= 1.0:
        return f"{meters:.3g} m"
    if meters >= 0.01:
        return f"{meters * 100:.3g} cm"
    return f"{meters * 1000:.3g} mm"


def describe_force_scale(scale: float) -> str:
    """``1 N = 5 mm (200 N/m)`` for a scale [m/N]."""
    return f"1 N = {format_length(scale)} ({1.0 / scale:.4g} N/m)"


# ---------------------------------------------------------------------------------------------
# Fitting a sphere to contacts (plain grasps, which have no object)


def sphere_through_contacts(
    points: np.ndarray, normals: np.ndarray, rtol: float = 1e-6
) -> tuple[np.ndarray, float] | None:
    """``(centre, radius)`` when every contact lies on one sphere with its inward normal
    pointing at the centre (``p_i + r n_i = c``); None otherwise."""
    P, N = np.asarray(points, dtype=float).reshape(-1, 3), np.asarray(normals, dtype=float).reshape(-1, 3)
    k = len(P)
    if k < 2:
        return None
    # unknowns (c, r): c - r n_i = p_i
    A = np.zeros((3 * k, 4))
    for i in range(k):
        A[3 * i : 3 * i + 3, :3] = np.eye(3)
        A[3 * i : 3 * i + 3, 3] = -N[i]
    sol, *_ = np.linalg.lstsq(A, P.reshape(-1), rcond=None)
    c, r = sol[:3], float(sol[3])
    if r <= 0:
        return None
    residual = float(np.abs(A @ sol - P.reshape(-1)).max())
    if residual > rtol * max(r, 1e-300):
        return None
    return c, r


# ---------------------------------------------------------------------------------------------
# Camera


@dataclass(frozen=True, eq=False)
class Camera:
    """A perspective camera: ``eye`` and ``target`` [m], ``up`` vector, vertical field of view
    ``fov`` [deg]."""

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov: float

    def view_matrix(self) -> np.ndarray:
        """World-to-camera rotation rows ``(right, up, back)`` (OpenGL: the camera looks along -z)."""
        back = _unit(self.eye - self.target, "eye - target")
        right = np.cross(self.up, back)
        if np.linalg.norm(right) < 1e-9:  # looking along up: any right will do
            right = frame_with_axis(back)[:, 0]
        right = right / np.linalg.norm(right)
        return np.vstack([right, np.cross(back, right), back])

    def project(self, points: np.ndarray, width: int, height: int) -> np.ndarray:
        """Pixel coordinates ``(column, row)`` of ``points (N, 3)`` in a ``width x height``
        picture (row 0 at the top); NaN for points behind the camera."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        V = self.view_matrix()
        c = (P - self.eye) @ V.T  # camera coordinates
        f = 1.0 / math.tan(math.radians(self.fov) / 2)
        aspect = width / height
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc_x = f * c[:, 0] / (-c[:, 2]) / aspect
            ndc_y = f * c[:, 1] / (-c[:, 2])
        out = np.column_stack([(ndc_x + 1) / 2 * width, (1 - ndc_y) / 2 * height])
        out[c[:, 2] >= 0] = np.nan
        return out


def framing_camera(
    center: Sequence[float] | np.ndarray,
    radius: float,
    direction: Sequence[float] | np.ndarray,
    fov: float = 40.0,
    aspect: float = 1.5,
    up: Sequence[float] | np.ndarray = (0.0, 0.0, 1.0),
    margin: float = 1.1,
) -> Camera:
    """A camera looking at ``center`` from ``direction`` (towards the camera), far enough that
    the sphere of ``radius`` [m] about ``center`` fills the view (times ``margin``)."""
    d = _unit(direction, "direction")
    half = math.radians(fov) / 2
    half_min = min(half, math.atan(math.tan(half) * aspect))
    distance = margin * radius / math.sin(half_min)
    center = np.asarray(center, dtype=float).reshape(3)
    return Camera(center + distance * d, center, np.asarray(up, dtype=float), fov)


def fibonacci_directions(count: int) -> np.ndarray:
    """``count`` unit vectors spread evenly over the sphere (a Fibonacci lattice)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = math.pi * (1.0 + math.sqrt(5.0)) * i
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def visible_fraction(
    points: np.ndarray,
    occluders: np.ndarray,
    direction: np.ndarray,
    lateral_tolerance: float,
    depth_tolerance: float,
    max_depth: float = math.inf,
) -> float:
    """The fraction of ``points`` that no occluder point hides, looking along ``-direction``
    (orthographic): an occluder hides a point when it is nearer the camera by more than
    ``depth_tolerance`` (and less than ``max_depth``) and within ``lateral_tolerance`` of the
    line of sight [m]."""
    return float(
        _visible_fractions(points, occluders, np.atleast_2d(direction), lateral_tolerance, depth_tolerance, max_depth)[
            0
        ]
    )


def _visible_fractions(
    points: np.ndarray,
    occluders: np.ndarray,
    directions: np.ndarray,
    lateral_tolerance: float,
    depth_tolerance: float,
    max_depth: float,
) -> np.ndarray:
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    O = np.asarray(occluders, dtype=float).reshape(-1, 3)
    D = np.asarray(directions, dtype=float).reshape(-1, 3)
    D = D / np.linalg.norm(D, axis=1, keepdims=True)
    if not len(P) or not len(O):
        return np.ones(len(D))
    # squared distances point-occluder do not depend on the direction: once (float32: speed)
    dist2 = (np.sum(O * O, axis=1)[None, :] - 2 * P @ O.T + np.sum(P * P, axis=1)[:, None]).astype(np.float32)
    Od, Pd = (O @ D.T).astype(np.float32), (P @ D.T).astype(np.float32)
    out = np.empty(len(D))
    lat2 = lateral_tolerance**2
    for k in range(len(D)):
        depth = Od[:, k][None, :] - Pd[:, k][:, None]  # occluder nearer the camera than the point
        hides = (depth > depth_tolerance) & (depth < max_depth) & (dist2 - depth * depth < lat2)
        out[k] = 1.0 - np.mean(hides.any(axis=1))
    return out


def least_occluded_direction(
    points: np.ndarray,
    occluders: np.ndarray,
    lateral_tolerance: float,
    depth_tolerance: float,
    max_depth: float = math.inf,
    up: Sequence[float] | np.ndarray = (0.0, 0.0, 1.0),
    prefer: Sequence[float] | np.ndarray | None = None,
    axes: np.ndarray | None = None,
    candidates: int = 200,
) -> np.ndarray:
    """The direction (towards the camera) from which most ``points`` are seen past the
    ``occluders`` (:func:`visible_fraction`), the ``axes`` (unit vectors: cone axes) are seen
    side-on rather than end-on, and that is nearest ``prefer`` (default: above the horizon,
    from the side away from the occluders' centroid). Score: visible fraction
    ``+ 0.3 mean(1 - |d . a|) + 0.15 d . prefer``, over ``candidates`` directions at most
    ``asin(0.85)`` (58 degrees) above or below the horizontal plane."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    O = np.asarray(occluders, dtype=float).reshape(-1, 3)
    up = _unit(up, "up")
    if prefer is None:
        away = P.mean(axis=0) - O.mean(axis=0) if len(O) else np.zeros(3)
        away = away - (away @ up) * up
        away = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-12 else frame_with_axis(up)[:, 0]
        prefer = away + 0.6 * up
    prefer = _unit(prefer, "prefer")
    D = fibonacci_directions(candidates)
    D = D[np.abs(D @ up) <= 0.85]  # not from straight above or below: the orbit controls' poles
    score = _visible_fractions(P, O, D, lateral_tolerance, depth_tolerance, max_depth) + 0.15 * (D @ prefer)
    if axes is not None and len(np.asarray(axes).reshape(-1, 3)):
        A = np.asarray(axes, dtype=float).reshape(-1, 3)
        score += 0.3 * np.mean(1.0 - np.abs(D @ A.T), axis=1)
    return D[int(np.argmax(score))]
