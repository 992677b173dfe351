"""NCF body, torque mapping, joint angles, springs and cable loop, and the latch potential
against closed forms (the scalar laws themselves: test_laws.py)."""
import math

import numpy as np
import pytest

from spacecraft_sim.model import ncf
from spacecraft_sim.model.angles import AngleMap, direction_hessian
from spacecraft_sim.model.latch import Latches
from spacecraft_sim.model.laws import angle_gradient
from spacecraft_sim.model.springs import SpringsAndCable


def test_centred_body_mass_matrix_gives_rigid_body_kinetic_energy():
    m, inertia, arm = 1500.0, 250.0, math.sqrt(0.5)
    M = ncf.centred_body_mass(m, inertia, arm)
    rng = np.random.default_rng(1)
    psi, w, vc = 0.3, 0.7, rng.normal(size=2)
    d = arm * np.array([math.cos(psi), math.sin(psi)])
    v = np.concatenate([vc, vc + w * np.array([-d[1], d[0]])])
    assert 0.5 * v @ M @ v == pytest.approx(0.5 * m * vc @ vc + 0.5 * inertia * w * w, rel=1e-12)


def test_slender_rod_mass_matrix_is_m_over_6():
    M = ncf.slender_rod_mass(6.0)
    # rotation about the root: T = 1/2 (m L^2 / 3) w^2
    L, w = 1.5, 0.4
    v = np.array([0.0, 0.0, 0.0, L * w])
    assert 0.5 * v @ M @ v == pytest.approx(0.5 * 6.0 * L * L / 3 * w * w, rel=1e-12)
    assert M[0, 0] == pytest.approx(2.0) and M[0, 2] == pytest.approx(1.0)


def test_point_matrix_places_points_in_the_body_frame():
    q = np.array([1.0, 2.0, 1.0, 3.0])          # r_i, r_j: axis along +Y, length 1
    assert ncf.point_matrix(0.5, 0.0) @ q == pytest.approx([1.0, 2.5])
    assert ncf.point_matrix(0.0, 1.0) @ q == pytest.approx([0.0, 2.0])   # perp(+Y) = -X


def test_torque_generalized_force_equals_the_force_pair_of_eqs_13_15():
    """Eqs. 13-15: u_f = (r_j - r_i) x M / |..|, f = u_f x M, f at point i, -f at i + u_f."""
    ri, rj, T = np.array([0.2, -0.1]), np.array([1.0, 0.5]), 2.5
    d = rj - ri
    Mz = np.array([0.0, 0.0, T])
    u = np.cross(np.append(d, 0.0), Mz)
    u = u / np.linalg.norm(u)
    f = np.cross(u, Mz)[:2]
    L = np.linalg.norm(d)
    c1, c2 = (u[:2] @ d) / L**2, (u[:2] @ np.array([-d[1], d[0]])) / L**2
    pair = ncf.point_matrix(0.0, 0.0).T @ f - ncf.point_matrix(c1, c2).T @ f
    D = np.hstack([-np.eye(2), np.eye(2)])
    ours = T * np.array(angle_gradient(*d)) @ D
    assert ours == pytest.approx(pair, rel=1e-12, abs=1e-12)


def test_direction_hessian_is_the_second_derivative_of_the_angle():
    """d^2 alpha / dq^2 of d = r_j - r_i against central differences of atan2."""
    D = np.hstack([-np.eye(2), np.eye(2)])
    q = np.array([0.2, -0.1, 1.0, 0.5])
    h = 1e-4

    def alpha(x):
        d = D @ x
        return math.atan2(d[1], d[0])

    E = np.eye(4) * h
    fd = np.array([[(alpha(q + a + b) - alpha(q + a - b) - alpha(q - a + b) + alpha(q - a - b))
                    / (4 * h * h) for b in E] for a in E])
    assert direction_hessian(D, q) == pytest.approx(fd, abs=1e-6)


def test_angles_unwrap_through_pi():
    D = np.eye(4)
    amap = AngleMap(D, np.array([1]), np.array([0]), np.array([1.0]), np.array([0.0]))
    ref = np.array([0.0])
    for a in np.linspace(0.0, 3 * math.pi, 200):
        q = np.array([1.0, 0.0, math.cos(a), math.sin(a)])
        ref = amap.angles(q, ref)
    assert ref[0] == pytest.approx(3 * math.pi)


def test_springs_and_cable_loop_are_the_spec_torques():
    sc = SpringsAndCable(np.array([0.1, 0.075]), np.array([0.75 * math.pi, 1.25 * math.pi]), 10.0)
    th = np.array([0.4, 0.5])
    k = 2 * th[0] - th[1]
    assert sc.torque(th) == pytest.approx([0.1 * (0.75 * math.pi - 0.4) - 20 * k,
                                           0.075 * (1.25 * math.pi - 0.5) + 10 * k])
    # torque = -dV/dtheta
    h = 1e-6
    fd = [-(sc.potential(th + h * e) - sc.potential(th - h * e)) / (2 * h) for e in np.eye(2)]
    assert sc.torque(th) == pytest.approx(fd, rel=1e-7)


@pytest.mark.parametrize('offset', [-0.03, -0.02, -0.017, -0.013, -0.01, -0.005, -0.0011,
                                    0.0, 0.0015, 0.004])
def test_latch_potential_is_the_work_of_the_weighted_stop(offset):
    """-dV/dtheta equals the STEP-weighted BISTOP torque without damping (spec: K_bs 5e5,
    e 1.5, gap 1e-3, ramp theta_L - 0.02 .. - 0.01), also on the ramp below the stop where
    the weight is between 0 and 1; V is continuous and zero in the free band."""
    lat = Latches([math.pi / 2], 5e5, 1.5, 0.0, 1e-3, 1e-3)
    lat.engaged[:] = True
    th = math.pi / 2 + offset
    h = 1e-7
    fd = -(lat.potential([th + h]) - lat.potential([th - h])) / (2 * h)
    tau = lat.torque(np.array([th]), np.array([0.0]))[0][0]
    assert fd == pytest.approx(tau, rel=1e-6, abs=1e-6)
    if abs(offset) < 1e-3:
        assert lat.potential([th]) == 0.0
    # the ramp's share: V at theta_L - 0.02 exceeds the unweighted stop integral up to
    # theta_L - 0.01 and falls short of the unweighted one up to theta_L - 0.02
    if offset == -0.02:
        v = lat.potential([th])
        unweighted = lambda depth: 5e5 * depth ** 2.5 / 2.5             # noqa: E731
        assert unweighted(0.009) < v < unweighted(0.019)
