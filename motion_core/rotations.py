"""Rotation conversions, batched over leading dimensions.

Conventions:

* Rotation matrices act on column vectors (``v' = R @ v``).
* ``expmap_to_rotmat`` is Rodrigues' formula, the same matrix Martinez et al.'s
  ``expmap2rotmat`` gives; how the data sets' forward kinematics applies it is
  documented in :mod:`motion_core.kinematics`.
* Quaternions are ``(w, x, y, z)`` as in Blender, returned with ``w >= 0``.
* Euler angles are stored ``(x, y, z)`` whatever the order. An order string
  names the axes in the order they are applied, as Blender's rotation modes do:
  ``"XYZ"`` means ``R = Rz(z) @ Ry(y) @ Rx(x)`` (scipy's extrinsic ``"xyz"``).
* :func:`rotmat_to_euler_martinez` is the metric's conversion (Martinez et al.'s
  ``rotmat2euler``) and is used for nothing else.

Everything is computed in float64 and returned in the input's floating type, so
float32 inputs are exact to float32 precision near 0 and near pi (small-angle
series below ``_SMALL``; the matrix -> quaternion step picks the best-conditioned
of Shepperd's four branches).
"""

from __future__ import annotations

import numpy as np

_SMALL = 1e-4  # below this angle (rad) the series forms are exact to float64
_AXES = {"X": 0, "Y": 1, "Z": 2}
BLENDER_EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


def _as_float(x) -> tuple[np.ndarray, np.dtype]:
    x = np.asarray(x)
    out_dtype = x.dtype if np.issubdtype(x.dtype, np.floating) else np.dtype(np.float64)
    return x.astype(np.float64, copy=False), out_dtype


def skew(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3), the cross-product matrix ``[v]x``."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    zero = np.zeros_like(x)
    return np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)],
        -2,
    )


def _angle(r: np.ndarray):
    """(..., 3) -> squared angle, angle, where the series forms apply, a safe divisor."""
    theta2 = np.sum(r * r, axis=-1)
    theta = np.sqrt(theta2)
    small = theta < _SMALL
    return theta2, theta, small, np.where(small, 1.0, theta)


def expmap_to_rotmat(expmap) -> np.ndarray:
    """Exponential map (axis * angle) -> rotation matrix. (..., 3) -> (..., 3, 3).

    Rodrigues' ``I + a [r]x + b [r]x^2`` written out entry by entry, with
    ``[r]x^2 = r r^T - |r|^2 I``: no skew matrices are stacked or multiplied."""
    r, dtype = _as_float(expmap)
    theta2, _, small, safe = _angle(r)
    a = np.where(small, 1.0 - theta2 / 6.0 + theta2**2 / 120.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0 + theta2**2 / 720.0, (1.0 - np.cos(safe)) / safe**2)
    rot = (b[..., None, None] * r[..., :, None]) * r[..., None, :]  # b r r^T
    diagonal = 1.0 - b * theta2
    for axis in range(3):
        rot[..., axis, axis] += diagonal
    ax, ay, az = (a * r[..., axis] for axis in range(3))  # a [r]x, above and below the diagonal
    rot[..., 0, 1] -= az
    rot[..., 1, 0] += az
    rot[..., 0, 2] += ay
    rot[..., 2, 0] -= ay
    rot[..., 1, 2] -= ax
    rot[..., 2, 1] += ax
    return rot.astype(dtype, copy=False)


def rotmat_to_quat(rotmat) -> np.ndarray:
    """Rotation matrix -> unit quaternion (w, x, y, z), w >= 0. (..., 3, 3) -> (..., 4)."""
    m, dtype = _as_float(rotmat)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    # Shepperd: build the quaternion from whichever of w, x, y, z is largest. The four
    # candidates (4 w, 4 x, 4 y, 4 z times that component) form a symmetric matrix.
    diff = (m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1])
    total = (m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1])
    diagonal = (1 + trace, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22)
    pivot = np.argmax(np.stack([trace, m00, m11, m22], -1), axis=-1)
    q = np.stack([
        np.choose(pivot, [diagonal[0], *diff]),
        np.choose(pivot, [diff[0], diagonal[1], total[0], total[1]]),
        np.choose(pivot, [diff[1], total[0], diagonal[2], total[2]]),
        np.choose(pivot, [diff[2], total[1], total[2], diagonal[3]]),
    ], -1)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    return q.astype(dtype, copy=False)


def quat_to_rotmat(quat) -> np.ndarray:
    """Quaternion (w, x, y, z), any norm > 0 -> rotation matrix. (..., 4) -> (..., 3, 3)."""
    q, dtype = _as_float(quat)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rot = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
    return rot.astype(dtype, copy=False)


def expmap_to_quat(expmap) -> np.ndarray:
    """(..., 3) -> (..., 4), w >= 0 for angles up to pi."""
    r, dtype = _as_float(expmap)
    theta2, theta, small, safe = _angle(r)
    half_sinc = np.where(small, 0.5 - theta2 / 48.0, np.sin(safe / 2) / safe)
    q = np.concatenate([np.cos(theta / 2)[..., None], half_sinc[..., None] * r], -1)
    return q.astype(dtype, copy=False)


def quat_to_expmap(quat) -> np.ndarray:
    """(..., 4) -> (..., 3), the rotation angle in [0, pi]."""
    q, dtype = _as_float(quat)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    w, v = q[..., 0], q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    small = s < _SMALL
    safe = np.where(small, 1.0, s)
    # angle / sin(angle / 2) with angle = 2 atan2(s, w); series in s where w ~ 1.
    scale = np.where(small, 2.0 / w * (1.0 - s * s / (3.0 * w * w)), 2.0 * np.arctan2(s, w) / safe)
    return (scale[..., None] * v).astype(dtype, copy=False)


def rotmat_to_expmap(rotmat) -> np.ndarray:
    """(..., 3, 3) -> (..., 3), through the quaternion (exact near pi)."""
    return quat_to_expmap(rotmat_to_quat(rotmat))


def axis_angle_to_expmap(axis_angle) -> np.ndarray:
    """(..., 4) (angle, x, y, z) with any axis norm > 0 -> (..., 3)."""
    aa, dtype = _as_float(axis_angle)
    axis = aa[..., 1:] / np.linalg.norm(aa[..., 1:], axis=-1, keepdims=True)
    return (aa[..., :1] * axis).astype(dtype, copy=False)


def _elementary(axis: int, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    rows = {
        0: [[one, zero, zero], [zero, c, -s], [zero, s, c]],
        1: [[c, zero, s], [zero, one, zero], [-s, zero, c]],
        2: [[c, -s, zero], [s, c, zero], [zero, zero, one]],
    }[axis]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def _order_axes(order: str) -> tuple[int, int, int, float]:
    if order not in BLENDER_EULER_ORDERS:
        raise ValueError(f"unknown Euler order {order!r}; use one of {BLENDER_EULER_ORDERS}")
    i, j, k = (_AXES[c] for c in order)
    parity = 1.0 if (j - i) % 3 == 1 else -1.0  # +1 for the cyclic orders XYZ, YZX, ZXY
    return i, j, k, parity


def euler_to_rotmat(euler, order: str = "XYZ") -> np.ndarray:
    """Euler angles (x, y, z) applied in ``order`` -> rotation matrix. (..., 3) -> (..., 3, 3)."""
    e, dtype = _as_float(euler)
    i, j, k, _ = _order_axes(order)
    rot = _elementary(k, e[..., k]) @ _elementary(j, e[..., j]) @ _elementary(i, e[..., i])
    return rot.astype(dtype, copy=False)


def rotmat_to_euler(rotmat, order: str = "XYZ") -> np.ndarray:
    """Rotation matrix -> Euler angles (x, y, z) in ``order``, the middle angle in
    [-pi/2, pi/2]; at gimbal lock the last applied angle is set to 0."""
    m, dtype = _as_float(rotmat)
    i, j, k, s = _order_axes(order)
    cos_b = np.hypot(m[..., i, i], m[..., j, i])
    locked = cos_b < 1e-9
    b = np.arctan2(-s * m[..., k, i], cos_b)
    a = np.where(locked, np.arctan2(-s * m[..., j, k], m[..., j, j]),
                 np.arctan2(s * m[..., k, j], m[..., k, k]))
    c = np.where(locked, 0.0, np.arctan2(s * m[..., j, i], m[..., i, i]))
    out = np.empty(m.shape[:-2] + (3,))
    out[..., i], out[..., j], out[..., k] = a, b, c
    return out.astype(dtype, copy=False)


def euler_make_continuous(euler, order: str = "XYZ") -> np.ndarray:
    """Make a sequence of Euler angles free of jumps, frame by frame along axis 0.

    Each frame takes, of its two equivalent triples (a, b, c) and
    (a + pi, pi - b, c + pi), each shifted by whole turns, the one nearest the
    previous frame. (T, ..., 3) -> (T, ..., 3), the same rotations.

    Which triple a frame takes depends only on which one the frame before took
    (whole turns do not change a wrapped step), so each frame's choice is one of
    four maps of the previous choice (keep, swap, or either constant): the
    choices are found for every frame and bone at once from where the constants
    reset them and how many swaps follow, and the turns from the summed wrapped
    steps.
    """
    e, dtype = _as_float(euler)
    i, j, k, _ = _order_axes(order)
    if len(e) < 2:
        return e.copy().astype(dtype, copy=False)
    flipped = e.copy()
    flipped[..., i] += np.pi
    flipped[..., j] = np.pi - flipped[..., j]
    flipped[..., k] += np.pi
    triples = np.stack([e, flipped])  # (2, T, ..., 3): triple 0 or 1 of every frame
    # cost[p, q]: squared wrapped step from triple p of frame t - 1 to triple q of frame t.
    cost = np.sum(_wrap(triples[None, :, 1:] - triples[:, None, :-1]) ** 2, -1)
    takes_flipped = cost[:, 1] < cost[:, 0]  # (2, T - 1, ...): frame t's pick after pick p
    first = np.zeros_like(takes_flipped[:1, 0])  # frame 0 keeps its triple: a reset to 0
    resets = np.concatenate([~first, takes_flipped[0] == takes_flipped[1]])
    reset_pick = np.concatenate([first, takes_flipped[0]])
    swaps = np.cumsum(np.concatenate([first, ~resets[1:] & takes_flipped[0]]), 0)
    frames = np.arange(len(e)).reshape((-1,) + (1,) * (resets.ndim - 1))
    last_reset = np.maximum.accumulate(np.where(resets, frames, 0), 0)
    swaps_since = swaps - np.take_along_axis(swaps, last_reset, 0)
    picks = np.take_along_axis(reset_pick, last_reset, 0) ^ (swaps_since % 2 == 1)
    chosen = np.where(picks[..., None], flipped, e)
    steps = _wrap(np.diff(chosen, axis=0))
    out = np.concatenate([e[:1], e[:1] + np.cumsum(steps, 0)])
    return out.astype(dtype, copy=False)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles -> the same angles in [-pi, pi)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def quat_make_continuous(quat) -> np.ndarray:
    """Flip quaternion signs along axis 0 so neighbours share a hemisphere. (T, ..., 4)."""
    q = np.asarray(quat)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.concatenate([np.ones_like(q[:1, ..., 0]), np.where(dots < 0, -1.0, 1.0)])
    return q * np.cumprod(flips, axis=0)[..., None]


def expmap_make_continuous(expmap) -> np.ndarray:
    """Choose, frame by frame along axis 0, the exponential map of each rotation that
    continues its neighbour (angles may pass pi), so an axis flip near pi is no jump.
    The first frame is kept. (T, ..., 3) -> (T, ..., 3)."""
    q = quat_make_continuous(expmap_to_quat(expmap))
    w, v = q[..., 0], q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, w)  # in [0, 2 pi]: w < 0 past pi
    axis = v / np.where(s < _SMALL, 1.0, s)[..., None]
    continuous = np.where((s < _SMALL)[..., None], quat_to_expmap(q), axis * angle[..., None])
    continuous[:1] = np.asarray(expmap)[:1]
    return continuous


def quat_slerp(q0, q1, t) -> np.ndarray:
    """Spherical interpolation on the shorter arc. (..., 4), (..., 4), (...) -> (..., 4)."""
    q0, dtype = _as_float(q0)
    q1, _ = _as_float(q1)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, -1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    omega = np.arccos(np.clip(dot, -1.0, 1.0))
    near = omega < 1e-6
    sin_omega = np.where(near, 1.0, np.sin(omega))
    w0 = np.where(near, 1.0 - t, np.sin((1.0 - t) * omega) / sin_omega)
    w1 = np.where(near, t, np.sin(t * omega) / sin_omega)
    q = w0 * q0 + w1 * q1
    return (q / np.linalg.norm(q, axis=-1, keepdims=True)).astype(dtype, copy=False)


def geodesic_angle(rot_a, rot_b) -> np.ndarray:
    """Angle (rad) of the rotation between two rotation matrices. (..., 3, 3) x2 -> (...)."""
    a, _ = _as_float(rot_a)
    b, _ = _as_float(rot_b)
    relative = np.swapaxes(a, -1, -2) @ b
    return np.linalg.norm(rotmat_to_expmap(relative), axis=-1)


def rotmat_to_euler_martinez(rotmat) -> np.ndarray:
    """Martinez et al.'s ``rotmat2euler``, batched: the Euler-angle metric's conversion.
    (..., 3, 3) -> (..., 3)."""
    m, dtype = _as_float(rotmat)
    r02 = m[..., 0, 2]
    plus, minus = r02 == 1, r02 == -1
    generic = ~(plus | minus)
    e2 = np.where(minus, np.pi / 2, np.where(plus, -np.pi / 2, -np.arcsin(np.clip(r02, -1, 1))))
    cos_e2 = np.where(generic, np.cos(e2), 1.0)
    delta = np.arctan2(m[..., 0, 1], m[..., 0, 2])
    e1 = np.where(generic, np.arctan2(m[..., 1, 2] / cos_e2, m[..., 2, 2] / cos_e2), delta)
    e3 = np.where(generic, np.arctan2(m[..., 0, 1] / cos_e2, m[..., 0, 0] / cos_e2), 0.0)
    return np.stack([e1, e2, e3], -1).astype(dtype, copy=False)


def rotation_between(a, b) -> np.ndarray:
    """Shortest-arc rotation taking direction ``a`` to direction ``b``, as an
    exponential map. (..., 3), (..., 3) -> (..., 3); opposite directions turn by
    pi about an axis perpendicular to ``a``."""
    a, dtype = _as_float(a)
    b, _ = _as_float(b)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    cross = np.cross(a, b)
    sin = np.linalg.norm(cross, axis=-1)
    angle = np.arctan2(sin, np.sum(a * b, -1))
    # Where a and b are (anti)parallel, any axis perpendicular to a will do.
    helper = np.where(np.abs(a[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    fallback = np.cross(a, helper)
    axis = np.where(sin[..., None] > 1e-12, cross, fallback)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    return (axis * angle[..., None]).astype(dtype, copy=False)
