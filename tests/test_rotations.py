import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion_core import rotations as rot

RNG = np.random.default_rng(7)


def random_expmaps(n, dtype=np.float64):
    return Rotation.random(n, random_state=3).as_rotvec().astype(dtype)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_expmap_rotmat_round_trip(dtype):
    r = random_expmaps(2000, dtype).reshape(40, 50, 3)
    m = rot.expmap_to_rotmat(r)
    assert m.dtype == dtype and m.shape == (40, 50, 3, 3)
    tol = 1e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(
        m, Rotation.from_rotvec(r.reshape(-1, 3)).as_matrix().reshape(m.shape), atol=tol
    )
    back = rot.rotmat_to_expmap(m)
    np.testing.assert_allclose(rot.expmap_to_rotmat(back), m, atol=tol * 10)
    np.testing.assert_allclose(back, r, atol=tol * 10)  # angles of random rotations are < pi


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_quaternion_round_trips_and_scipy(dtype):
    r = random_expmaps(1000, dtype)
    q = rot.expmap_to_quat(r)
    scipy_q = Rotation.from_rotvec(r).as_quat()[:, [3, 0, 1, 2]]
    scipy_q *= np.sign(scipy_q[:, :1])
    tol = 1e-6 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(q, scipy_q, atol=tol)
    np.testing.assert_allclose(rot.quat_to_expmap(q), r, atol=tol * 10)
    np.testing.assert_allclose(rot.rotmat_to_quat(rot.quat_to_rotmat(q)), q, atol=tol * 10)


def test_known_values():
    quarter_z = rot.expmap_to_rotmat(np.array([0.0, 0.0, np.pi / 2]))
    np.testing.assert_allclose(quarter_z @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(rot.expmap_to_quat([np.pi, 0, 0]), [0, 1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(rot.euler_to_rotmat([0, 0, np.pi / 2], "XYZ"), quarter_z, atol=1e-15)
    np.testing.assert_allclose(rot.axis_angle_to_expmap([2, 0, 3, 0]), [0, 2, 0])


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-8, 1e-5, 1e-3])
def test_exact_near_zero(angle):
    axis = np.array([0.267, -0.535, 0.802])
    r = angle * axis / np.linalg.norm(axis)
    expected = Rotation.from_rotvec(r).as_matrix()
    np.testing.assert_allclose(rot.expmap_to_rotmat(r), expected, atol=3e-16, rtol=0)
    np.testing.assert_allclose(rot.rotmat_to_expmap(expected), r, atol=1e-15, rtol=1e-9)
    np.testing.assert_allclose(rot.quat_to_expmap(rot.expmap_to_quat(r)), r, atol=1e-17, rtol=1e-12)


@pytest.mark.parametrize("delta", [0.0, 1e-9, 1e-6, 1e-3])
def test_exact_near_pi(delta):
    axis = np.array([0.6, -0.48, 0.64])
    axis /= np.linalg.norm(axis)
    r = (np.pi - delta) * axis
    m = rot.expmap_to_rotmat(r)
    np.testing.assert_allclose(m, Rotation.from_rotvec(r).as_matrix(), atol=1e-14)
    back = rot.rotmat_to_expmap(m)
    # At exactly pi, r and -r are the same rotation.
    assert min(np.abs(back - r).max(), np.abs(back + r).max()) < 1e-7
    np.testing.assert_allclose(rot.expmap_to_rotmat(back), m, atol=1e-14)


@pytest.mark.parametrize("order", rot.BLENDER_EULER_ORDERS)
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_blender_euler_orders_match_scipy_extrinsic(order, dtype):
    e = RNG.uniform(-np.pi, np.pi, (500, 3)).astype(dtype)
    m = rot.euler_to_rotmat(e, order)
    angles_in_order = e[:, ["XYZ".index(c) for c in order]]
    expected = Rotation.from_euler(order.lower(), angles_in_order).as_matrix()
    tol = 1e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(m, expected, atol=tol)
    back = rot.rotmat_to_euler(m, order)
    np.testing.assert_allclose(rot.euler_to_rotmat(back, order), m, atol=tol * 10)
    middle = "XYZ".index(order[1])
    assert np.all(np.abs(back[:, middle]) <= np.pi / 2 + 1e-6)


@pytest.mark.parametrize("order", rot.BLENDER_EULER_ORDERS)
def test_euler_at_gimbal_lock(order):
    e = np.zeros(3)
    e["XYZ".index(order[0])] = 0.4
    e["XYZ".index(order[1])] = np.pi / 2
    m = rot.euler_to_rotmat(e, order)
    np.testing.assert_allclose(
        rot.euler_to_rotmat(rot.rotmat_to_euler(m, order), order), m, atol=1e-12
    )


@pytest.mark.parametrize("order", rot.BLENDER_EULER_ORDERS)
def test_euler_continuity_removes_jumps_and_keeps_rotations(order):
    t = np.linspace(0, 4 * np.pi, 300)
    e = np.stack([2.5 * np.sin(t), 1.4 * np.sin(0.7 * t), 3 * t], -1)  # spins past +-pi
    m = rot.euler_to_rotmat(e, order)
    raw = rot.rotmat_to_euler(m, order)
    assert np.abs(np.diff(raw, axis=0)).max() > 3  # the naive conversion jumps
    smooth = rot.euler_make_continuous(raw, order)
    assert np.abs(np.diff(smooth, axis=0)).max() < 0.2
    np.testing.assert_allclose(rot.euler_to_rotmat(smooth, order), m, atol=1e-10)


def _continuous_frame_by_frame(euler, order):
    """The continuity rule as first written, one frame at a time: the reference."""
    i, j, k = ("XYZ".index(c) for c in order)
    out = euler.copy()
    for t in range(1, len(euler)):
        second = euler[t].copy()
        second[..., i] += np.pi
        second[..., j] = np.pi - second[..., j]
        second[..., k] += np.pi
        first = out[t - 1] + rot._wrap(euler[t] - out[t - 1])
        second = out[t - 1] + rot._wrap(second - out[t - 1])
        nearer = np.sum((second - out[t - 1]) ** 2, -1) < np.sum((first - out[t - 1]) ** 2, -1)
        out[t] = np.where(nearer[..., None], second, first)
    return out


@pytest.mark.parametrize("order", rot.BLENDER_EULER_ORDERS)
def test_euler_continuity_for_all_bones_at_once_matches_frame_by_frame(order):
    rng = np.random.default_rng(11)
    # Random walks of 40 bones, some slow, some fast enough to flip every few frames,
    # some through gimbal lock; then one bone's channels carried from keys with turns.
    walks = np.cumsum(rng.normal(scale=[[0.05], [0.4], [1.2], [0.3]] * np.ones((4, 3)),
                                 size=(500, 10, 4, 3)), 0).reshape(500, 40, 3)
    walks[:, 39, "XYZ".index(order[1])] = np.pi / 2
    raw = rot.rotmat_to_euler(rot.euler_to_rotmat(walks, order), order)
    got = rot.euler_make_continuous(raw, order)
    np.testing.assert_allclose(got, _continuous_frame_by_frame(raw, order), rtol=0, atol=1e-11)
    carried = np.concatenate([[[4 * np.pi, -2 * np.pi, 0.3]], raw[:50, 0]])
    np.testing.assert_allclose(rot.euler_make_continuous(carried, order),
                               _continuous_frame_by_frame(carried, order), rtol=0, atol=1e-11)
    assert rot.euler_make_continuous(raw[:1], order).tolist() == raw[:1].tolist()


def test_quaternion_continuity():
    q = rot.expmap_to_quat(np.linspace([0, 0, 0], [0, 0, 6], 100))  # past pi the sign flips
    q = np.where(np.arange(100)[:, None] % 7 == 0, -q, q)
    smooth = rot.quat_make_continuous(q)
    assert np.all(np.sum(smooth[1:] * smooth[:-1], -1) > 0)
    np.testing.assert_allclose(np.abs(smooth), np.abs(q))


def test_slerp_matches_scipy():
    from scipy.spatial.transform import Slerp

    key_rots = Rotation.random(2, random_state=5)
    t = np.linspace(0, 1, 11)
    expected = Slerp([0, 1], key_rots)(t).as_matrix()
    q = key_rots.as_quat()[:, [3, 0, 1, 2]]
    got = rot.quat_to_rotmat(rot.quat_slerp(q[0], q[1], t))
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_geodesic_angle():
    a = rot.expmap_to_rotmat([0.1, 0.2, 0.3])
    b = a @ rot.expmap_to_rotmat([0.0, 0.0, 0.25])
    np.testing.assert_allclose(rot.geodesic_angle(a, b), 0.25, atol=1e-12)


def _martinez_rotmat2euler(r):
    """The metric's reference, one matrix at a time, as Martinez et al. publish it."""
    if r[0, 2] == 1 or r[0, 2] == -1:
        e3 = 0
        dlta = np.arctan2(r[0, 1], r[0, 2])
        if r[0, 2] == -1:
            e2, e1 = np.pi / 2, e3 + dlta
        else:
            e2, e1 = -np.pi / 2, -e3 + dlta
    else:
        e2 = -np.arcsin(r[0, 2])
        e1 = np.arctan2(r[1, 2] / np.cos(e2), r[2, 2] / np.cos(e2))
        e3 = np.arctan2(r[0, 1] / np.cos(e2), r[0, 0] / np.cos(e2))
    return np.array([e1, e2, e3])


def test_martinez_euler_matches_the_reference_loop():
    mats = rot.expmap_to_rotmat(random_expmaps(300))
    special = np.array([[0, 0, 1.0], [0, 1, 0], [-1, 0, 0]])  # R[0, 2] == 1 exactly
    mats = np.concatenate([mats, special[None], special.T[None]])
    expected = np.stack([_martinez_rotmat2euler(m) for m in mats])
    np.testing.assert_allclose(rot.rotmat_to_euler_martinez(mats), expected, atol=1e-12)


def test_rotation_between_takes_a_to_b_by_the_shortest_arc():
    a = RNG.normal(size=(200, 3))
    b = RNG.normal(size=(200, 3))
    b[0] = -a[0]  # opposite
    b[1] = 2 * a[1]  # parallel
    r = rot.rotation_between(a, b)
    moved = np.einsum(
        "nij,nj->ni", rot.expmap_to_rotmat(r), a / np.linalg.norm(a, axis=-1, keepdims=True)
    )
    np.testing.assert_allclose(moved, b / np.linalg.norm(b, axis=-1, keepdims=True), atol=1e-12)
    cos = np.sum(a * b, -1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    np.testing.assert_allclose(
        np.linalg.norm(r, axis=-1), np.arccos(np.clip(cos, -1, 1)), atol=1e-7
    )
