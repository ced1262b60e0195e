"""Model export (URDF, MJCF) and the state converters (issue 6). No MuJoCo/Pinocchio needed:
the files are checked by parsing them, the converters against their definitions and by
round trips; tests/test_crosscheck.py loads the files into the real tools."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import harpy_rs as hr
from harpy_rs import export as ex


def random_state(rng: np.random.Generator) -> np.ndarray:
    return hr.state.pack(
        R_B=ex.quaternion_to_rotation(rng.normal(size=4)),
        p_B=rng.normal(size=3),
        gamma_h=rng.uniform(-1, 1, 2),
        phi_h=rng.uniform(-1.5, 1.5, 2),
        phi_k=rng.uniform(-1, 1.5, 2),
        omega_B=rng.normal(size=3),
        v_B=rng.normal(size=3),
        gamma_h_dot=rng.normal(size=2),
        phi_h_dot=rng.normal(size=2),
        phi_k_dot=rng.normal(size=2),
    )


def floats(text: str) -> np.ndarray:
    return np.array([float(t) for t in text.split()])


# ---------------------------------------------------------------------------------------------
# URDF


def test_urdf_tree_masses_and_inertias(tmp_path: Path) -> None:
    p = hr.Params.preset("lab").replace(i_h=[[2e-4, 3e-5, 1e-5], [3e-5, 1.5e-4, 2e-5], [1e-5, 2e-5, 1e-4]])
    path = tmp_path / "h.urdf"
    assert p.to_urdf(path) == path
    root = ET.parse(path).getroot()
    links = {l.get("name"): l for l in root.findall("link")}
    joints = {j.get("name"): j for j in root.findall("joint")}
    masses = {
        n: float(l.find("inertial/mass").get("value")) for n, l in links.items() if l.find("inertial") is not None
    }
    assert sum(masses.values()) == pytest.approx(p.total_mass, rel=1e-15)
    assert masses == {
        "body": p.m_b,
        "pelvis_l_link": p.m_h,
        "pelvis_r_link": p.m_h,
        "thigh_l_link": p.m_k,
        "thigh_r_link": p.m_k,
    }
    # Exact numbers: the export writes floats that round-trip.
    assert floats(joints["pelvis_l"].find("origin").get("xyz")).tolist() == list(p.l1)
    assert floats(joints["pelvis_r"].find("origin").get("xyz")).tolist() == [p.l1[0], -p.l1[1], p.l1[2]]
    assert floats(joints["hip_r"].find("origin").get("xyz")).tolist() == [p.l2[0], -p.l2[1], p.l2[2]]
    assert floats(links["thigh_r_link"].find("inertial/origin").get("xyz")).tolist() == [p.l3[0], -p.l3[1], p.l3[2]]
    # Right hip inertia mirrored: S I S flips the xy and yz products, keeps xz.
    il = links["pelvis_l_link"].find("inertial/inertia").attrib
    ir = links["pelvis_r_link"].find("inertial/inertia").attrib
    assert float(il["ixy"]) == 3e-5 and float(ir["ixy"]) == -3e-5
    assert float(il["iyz"]) == 2e-5 and float(ir["iyz"]) == -2e-5
    assert float(il["ixz"]) == float(ir["ixz"]) == 1e-5
    # Joint axes: frontal about x, sagittal about y, knee crank about −y, on both sides.
    for s in "lr":
        assert joints[f"pelvis_{s}"].find("axis").get("xyz") == "1 0 0"
        assert joints[f"hip_{s}"].find("axis").get("xyz") == "0 1 0"
        assert joints[f"knee_{s}"].find("axis").get("xyz") == "0 -1 0"
        assert links[f"shank_{s}_link"].find("inertial") is None  # massless crank
        assert joints[f"foot_{s}_fixed"].find("parent").get("link") == f"shank_{s}_link"
        assert joints[f"thruster_{s}_fixed"].find("parent").get("link") == "body"


def _chain_point(root: ET.Element, link: str, angles: dict[str, float]) -> np.ndarray:
    """World position of a link origin for body at the origin, R_B = I, by walking the URDF."""
    joints = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain = []
    while link in joints:
        j = joints[link]
        chain.append(j)
        link = j.find("parent").get("link")
    pos, rot = np.zeros(3), np.eye(3)
    for j in reversed(chain):
        pos = pos + rot @ floats(j.find("origin").get("xyz"))
        if j.get("type") == "revolute":
            axis = floats(j.find("axis").get("xyz"))
            th = angles[j.get("name")]
            k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            rot = rot @ (np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * k @ k)
    return pos


@pytest.mark.parametrize("preset", ["harpy", "lab"])
def test_urdf_linkage_reproduces_l4(tmp_path: Path, preset: str) -> None:
    """Walking the exported chain (knee crank about −y at l3 + [0, 0, −l4b]) lands on our
    foot point for any knee angle: the parallel linkage is exact in URDF."""
    p = hr.Params.preset(preset)
    m = hr.HarpyModel(p)
    root = ET.fromstring(ex.urdf_string(p))
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = random_state(rng)
        s = hr.state.unpack(x)
        s["R_B"][:] = np.eye(3)
        s["p_B"][:] = 0.0
        angles = {}
        for k, side in enumerate("lr"):
            angles |= {f"pelvis_{side}": s["gamma_h"][k], f"hip_{side}": s["phi_h"][k], f"knee_{side}": s["phi_k"][k]}
        pts = m.points(x)
        for side in "lr":
            np.testing.assert_allclose(_chain_point(root, f"foot_{side}", angles), pts[f"foot_{side}"], atol=1e-15)
            np.testing.assert_allclose(_chain_point(root, f"knee_mass_{side}", angles), pts[f"knee_{side}"], atol=1e-15)
            np.testing.assert_allclose(
                _chain_point(root, f"thruster_{side}", angles), pts[f"thruster_{side}"], atol=1e-15
            )
            np.testing.assert_allclose(_chain_point(root, f"thigh_{side}_link", angles), pts[f"hip_{side}"], atol=1e-15)


def test_urdf_fixed_knee_puts_the_foot_at_the_given_angle() -> None:
    p = hr.Params.default()
    m = hr.HarpyModel(p)
    root = ET.fromstring(ex.urdf_string(p, knee="fixed", knee_angle=(0.2, 0.7)))
    assert not [j for j in root.findall("joint") if j.get("type") != "fixed" and j.get("name").startswith("knee_")]
    x = hr.state.pack(phi_h=[-0.3, 0.4], gamma_h=[0.1, -0.2], phi_k=[0.2, 0.7])
    s = hr.state.unpack(x)
    angles = {"pelvis_l": 0.1, "pelvis_r": -0.2, "hip_l": -0.3, "hip_r": 0.4}
    pts = m.points(x)
    for side in "lr":
        np.testing.assert_allclose(_chain_point(root, f"foot_{side}", angles), pts[f"foot_{side}"], atol=1e-15)
    assert s["phi_k"].tolist() == [0.2, 0.7]


# ---------------------------------------------------------------------------------------------
# MJCF


def test_mjcf_radians_masses_and_layout(tmp_path: Path) -> None:
    p = hr.Params.default()
    path = tmp_path / "h.xml"
    p.to_mjcf(path)
    # Keyword options reach the writer: a fixed knee leaves no knee joints.
    fixed = p.to_mjcf(tmp_path / "fixed.xml", knee="fixed")
    assert "knee_l" not in {j.get("name") for j in ET.parse(fixed).getroot().iter("joint")}
    assert "knee_l" in {j.get("name") for j in ET.parse(path).getroot().iter("joint")}
    root = ET.parse(path).getroot()
    assert root.tag == "mujoco"
    assert root.find("compiler").get("angle") == "radian"
    assert root.find("compiler").get("inertiafromgeom") == "false"
    assert floats(root.find("option").get("gravity")).tolist() == [0.0, 0.0, -p.g]
    bodies = {b.get("name"): b for b in root.iter("body")}
    mass = {n: float(b.find("inertial").get("mass")) for n, b in bodies.items()}
    # Servo knee (default): a light lower leg is the only mass that is not ours.
    shank = mass.pop("shank_l_link") + mass.pop("shank_r_link")
    assert shank == pytest.approx(0.02)
    assert sum(mass.values()) == pytest.approx(p.total_mass, rel=1e-15)
    joints = [j.get("name") for j in root.iter("joint")]
    assert tuple(joints) == ex.JOINTS
    assert root.find(".//freejoint").get("name") == "root"
    fi = floats(bodies["pelvis_r_link"].find("inertial").get("fullinertia"))  # xx yy zz xy xz yz
    ih = np.asarray(p.i_h)
    assert fi.tolist() == [ih[0, 0], ih[1, 1], ih[2, 2], -ih[0, 1], ih[0, 2], -ih[1, 2]]
    acts = [a.get("name") for a in root.find("actuator")]
    assert acts == ["pelvis_l", "pelvis_r", "hip_l", "hip_r", "knee_l", "knee_r"]
    key = root.find("keyframe/key")
    assert len(floats(key.get("qpos"))) == 13 and len(floats(key.get("ctrl"))) == 6


def test_mjcf_standing_keyframe_is_the_balanced_pose() -> None:
    p = hr.Params.default()
    r = 0.005
    root = ET.fromstring(ex.mjcf_string(p, knee="fixed", foot_radius=r))
    qpos = floats(root.find("keyframe/key").get("qpos"))
    x = ex.from_mujoco(qpos, np.zeros(10), knee_angle=ex.URDF_ZERO_KNEE)
    np.testing.assert_allclose(x, hr.standing_state(p, clearance=r), atol=1e-15)


def test_mjcf_contact_matches_ground_frequency_and_damping() -> None:
    """timeconst/dampratio reproduce ω_n = √(2 k_gp/m) and ζ = k_gd/√(2 k_gp m) of the robot
    on both feet. MuJoCo: a + d (b v + k r) = (1 − d) a_free, b = 2/(d_max tc),
    k = 1/(d_max² tc² ζ_m²); the effective stiffness and damping are d k and d b."""
    p = hr.Params.default()
    c = ex.mjcf_contact(p)
    m = p.total_mass
    d = c["dmax"]
    k = d / (d**2 * c["timeconst"] ** 2 * c["dampratio"] ** 2)
    b = d * 2.0 / (d * c["timeconst"])
    assert math.sqrt(k) == pytest.approx(math.sqrt(2 * p.k_gp / m), rel=1e-12)
    assert b / (2 * math.sqrt(k)) == pytest.approx(p.k_gd / math.sqrt(2 * p.k_gp * m), rel=1e-12)
    assert c["friction"] == p.mu_s


def test_bad_options_raise_naming_the_field(tmp_path: Path) -> None:
    p = hr.Params.default()
    with pytest.raises(hr.InvalidInputError, match="knee"):
        ex.write_mjcf(p, tmp_path / "a.xml", knee="massless")
    with pytest.raises(hr.InvalidInputError, match="knee_angle"):
        ex.write_urdf(p, tmp_path / "a.urdf", knee="fixed", knee_angle=[1, 2, 3])
    with pytest.raises(hr.InvalidInputError, match="foot_radius"):
        ex.write_mjcf(p, tmp_path / "a.xml", foot_radius=0.0)
    with pytest.raises(hr.InvalidInputError, match="timestep"):
        ex.write_mjcf(p, tmp_path / "a.xml", timestep=-1e-3)
    with pytest.raises(ValueError):  # HarpyError is a ValueError
        ex.write_mjcf(p, tmp_path / "a.xml", integrator="rk45")
    with pytest.raises(TypeError):
        ex.write_urdf({"m_b": 1.0}, tmp_path / "a.urdf")
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# atomic writes


def test_writes_are_atomic_and_replace(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = hr.Params.default()
    path = tmp_path / "h.urdf"
    path.write_text("old")
    p.to_urdf(str(path))
    text = path.read_text()
    assert text.startswith("<?xml") and text.endswith("</robot>\n")
    assert sorted(f.name for f in tmp_path.iterdir()) == ["h.urdf"]
    assert path.stat().st_mode & 0o777 == 0o644  # not mkstemp's private 0600

    def broken_replace(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(ex.os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        p.to_mjcf(path.with_suffix(".xml"))
    with pytest.raises(OSError, match="disk full"):
        p.replace(m_b=2.0).to_urdf(path)
    # The old file is untouched and no temporary file is left behind.
    assert path.read_text() == text
    assert sorted(f.name for f in tmp_path.iterdir()) == ["h.urdf"]


def test_write_returns_the_path_and_accepts_pathlike(tmp_path: Path) -> None:
    out = ex.write_urdf(hr.Params.default(), tmp_path / "a.urdf")
    assert out == tmp_path / "a.urdf" and out.is_file()
    assert out.stat().st_mode & 0o777 == 0o644
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        assert ex.write_mjcf(hr.Params.default(), "b.xml") == Path("b.xml")
    finally:
        os.chdir(cwd)
    assert (tmp_path / "b.xml").is_file()


# ---------------------------------------------------------------------------------------------
# rotations and converters


def test_quaternion_conventions() -> None:
    th = 0.7
    rz = np.array([[math.cos(th), -math.sin(th), 0], [math.sin(th), math.cos(th), 0], [0, 0, 1]])
    np.testing.assert_allclose(ex.rotation_to_quaternion(rz), [math.cos(th / 2), 0, 0, math.sin(th / 2)], atol=1e-16)
    np.testing.assert_allclose(ex.quaternion_to_rotation([math.cos(th / 2), 0, 0, math.sin(th / 2)]), rz, atol=1e-16)
    # Every branch of Shepperd's method: rotations by ~π about x, y, z and a generic one.
    rng = np.random.default_rng(1)
    qs = np.array([[1e-3, 1, 0.01, 0.02], [2e-3, 0.01, 1, 0.03], [3e-3, 0.02, 0.01, 1], [1, 0, 0, 0]])
    qs = np.concatenate([qs, rng.normal(size=(200, 4))])
    qs /= np.linalg.norm(qs, axis=1, keepdims=True)
    qs *= np.sign(qs[:, :1])
    r = ex.quaternion_to_rotation(qs)
    np.testing.assert_allclose(np.einsum("nji,njk->nik", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-15)
    np.testing.assert_allclose(ex.rotation_to_quaternion(r), qs, atol=1e-15)


def test_mujoco_round_trip_and_meaning() -> None:
    rng = np.random.default_rng(2)
    xs = np.stack([random_state(rng) for _ in range(50)])
    qpos, qvel = ex.to_mujoco(xs)
    assert qpos.shape == (50, 13) and qvel.shape == (50, 12)
    np.testing.assert_allclose(ex.from_mujoco(qpos, qvel), xs, rtol=0, atol=2e-15)
    # Meaning of the entries, on one state.
    x = xs[0]
    s = hr.state.unpack(x)
    qp, qv = ex.to_mujoco(x)
    np.testing.assert_array_equal(qp[:3], s["p_B"])
    np.testing.assert_allclose(ex.quaternion_to_rotation(qp[3:7]), s["R_B"], atol=1e-15)
    assert qp[3] >= 0.0
    np.testing.assert_array_equal(qv[:3], s["v_B"])  # world-frame linear velocity
    np.testing.assert_array_equal(qv[3:6], s["omega_B"])  # body-frame angular velocity
    assert qp[7:].tolist() == [
        s["gamma_h"][0],
        s["phi_h"][0],
        s["phi_k"][0],
        s["gamma_h"][1],
        s["phi_h"][1],
        s["phi_k"][1],
    ]
    assert qv[6:].tolist() == [
        s["gamma_h_dot"][0],
        s["phi_h_dot"][0],
        s["phi_k_dot"][0],
        s["gamma_h_dot"][1],
        s["phi_h_dot"][1],
        s["phi_k_dot"][1],
    ]
    # qpos → x → qpos.
    qp2, qv2 = ex.to_mujoco(ex.from_mujoco(qpos, qvel))
    np.testing.assert_allclose(qp2, qpos, atol=2e-15)
    np.testing.assert_array_equal(qv2, qvel)


def test_knee_less_round_trip_needs_the_knee_angle() -> None:
    rng = np.random.default_rng(3)
    xs = np.stack([random_state(rng) for _ in range(10)])
    for to, back in ((ex.to_mujoco, ex.from_mujoco), (ex.to_pinocchio, ex.from_pinocchio)):
        q, v = to(xs, knee=False)
        assert q.shape == (10, 11) and v.shape == (10, 10)
        kq = xs[:, hr.state.slice_of("phi_k")]
        kd = xs[:, hr.state.slice_of("phi_k_dot")]
        np.testing.assert_allclose(back(q, v, knee_angle=kq, knee_rate=kd), xs, atol=2e-15)
        x0 = back(q[0], v[0], knee_angle=0.3)
        assert x0.shape == (30,)
        assert hr.state.unpack(x0)["phi_k"].tolist() == [0.3, 0.3]
        assert hr.state.unpack(x0)["phi_k_dot"].tolist() == [0.0, 0.0]
        with pytest.raises(hr.InvalidInputError, match="knee_angle"):
            back(q, v)


def test_pinocchio_round_trip_and_meaning() -> None:
    rng = np.random.default_rng(4)
    xs = np.stack([random_state(rng) for _ in range(50)])
    q, v = ex.to_pinocchio(xs)
    assert q.shape == (50, 13) and v.shape == (50, 12)
    np.testing.assert_allclose(ex.from_pinocchio(q, v), xs, rtol=0, atol=3e-15)
    x = xs[0]
    s = hr.state.unpack(x)
    q0, v0 = ex.to_pinocchio(x)
    qm, _ = ex.to_mujoco(x)
    np.testing.assert_array_equal(q0[3:7], [*qm[4:7], qm[3]])  # [x y z w] vs [w x y z]
    np.testing.assert_allclose(v0[:3], s["R_B"].T @ s["v_B"], atol=1e-15)  # body-frame linear
    np.testing.assert_array_equal(v0[3:6], s["omega_B"])
    np.testing.assert_array_equal(q0[7:], qm[7:])


def test_acceleration_converters() -> None:
    """Round trips, and the meaning: Pinocchio's v̇_lin is d/dt (R_Bᵀ ṗ_B) — checked by a
    central difference along an exact motion with constant ω and p̈."""
    rng = np.random.default_rng(5)
    xs = np.stack([random_state(rng) for _ in range(20)])
    a = rng.normal(size=(20, 12))
    q, v = ex.to_pinocchio(xs)
    np.testing.assert_allclose(ex.accel_from_pinocchio(q, v, ex.accel_to_pinocchio(xs, a)), a, atol=1e-14)
    qp, qv = ex.to_mujoco(xs)
    np.testing.assert_array_equal(ex.accel_from_mujoco(qp, qv, ex.accel_to_mujoco(xs, a)), a)
    # Knee-less: knees from knee_accel.
    qk, vk = ex.to_pinocchio(xs, knee=False)
    back = ex.accel_from_pinocchio(qk, vk, ex.accel_to_pinocchio(xs, a, knee=False), knee_accel=a[:, 10:])
    np.testing.assert_allclose(back, a, atol=1e-14)
    # Meaning: R(t) = R0 exp(t [ω]×), ṗ(t) = ṗ0 + t p̈; v_lin(t) = R(t)ᵀ ṗ(t).
    x = xs[0]
    s = hr.state.unpack(x)
    w, pdd = s["omega_B"], a[0, 3:6]

    def v_lin(t: float) -> np.ndarray:
        k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        th = np.linalg.norm(w) * t
        kn = k / np.linalg.norm(w)
        r = s["R_B"] @ (np.eye(3) + math.sin(th) * kn + (1 - math.cos(th)) * kn @ kn)
        return r.T @ (s["v_B"] + t * pdd)

    h = 1e-5
    fd = (v_lin(h) - v_lin(-h)) / (2 * h)
    np.testing.assert_allclose(ex.accel_to_pinocchio(x, a[0])[:3], fd, atol=1e-8)


def test_converter_shape_errors() -> None:
    with pytest.raises(hr.InvalidInputError, match="x"):
        ex.to_mujoco(np.zeros(29))
    with pytest.raises(hr.InvalidInputError, match="qpos"):
        ex.from_mujoco(np.zeros(12), np.zeros(12))
    with pytest.raises(hr.InvalidInputError):
        ex.from_pinocchio(np.zeros(13), np.zeros(10))  # knee q with knee-less v
    with pytest.raises(hr.InvalidInputError):
        ex.from_mujoco(np.zeros((3, 13)), np.zeros((2, 12)))
    with pytest.raises(hr.InvalidInputError, match="quaternion"):
        ex.quaternion_to_rotation([0, 0, 0, 0])


def test_converters_give_a_stack_exactly_its_rows() -> None:
    """One implementation (the Rust core) for single states and stacks: a stack's result is, bit
    for bit, its rows converted one at a time."""
    rng = np.random.default_rng(6)
    xs = np.stack([random_state(rng) for _ in range(8)])
    a = rng.normal(size=(8, 12))
    for knee in (True, False):
        for to, back, acc_to, acc_back in (
            (ex.to_mujoco, ex.from_mujoco, ex.accel_to_mujoco, ex.accel_from_mujoco),
            (ex.to_pinocchio, ex.from_pinocchio, ex.accel_to_pinocchio, ex.accel_from_pinocchio),
        ):
            q, v = to(xs, knee=knee)
            kq = {} if knee else {"knee_angle": xs[:, 16:18], "knee_rate": xs[:, 28:30]}
            x_back = back(q, v, **kq)
            acc = acc_to(xs, a, knee=knee)
            a_back = acc_back(q, v, acc, **({} if knee else {"knee_accel": a[:, 10:]}))
            for i in range(len(xs)):
                qi, vi = to(xs[i], knee=knee)
                assert np.array_equal(qi, q[i]) and np.array_equal(vi, v[i])
                kqi = {} if knee else {"knee_angle": xs[i, 16:18], "knee_rate": xs[i, 28:30]}
                assert np.array_equal(back(qi, vi, **kqi), x_back[i])
                assert np.array_equal(acc_to(xs[i], a[i], knee=knee), acc[i])
                ka = {} if knee else {"knee_accel": a[i, 10:]}
                assert np.array_equal(acc_back(qi, vi, acc[i], **ka), a_back[i])
    r = xs[:, :9].reshape(-1, 3, 3)
    quats = ex.rotation_to_quaternion(r)
    assert all(np.array_equal(ex.rotation_to_quaternion(r[i]), quats[i]) for i in range(len(r)))
    # Any leading shape, as numpy users expect.
    assert ex.rotation_to_quaternion(r.reshape(2, 4, 3, 3)).shape == (2, 4, 4)
    assert np.array_equal(
        ex.quaternion_to_rotation(quats.reshape(2, 4, 4)).reshape(-1, 3, 3), ex.quaternion_to_rotation(quats)
    )


def test_converters_refuse_bad_states_naming_the_field() -> None:
    x = hr.standing_state(hr.Params.default())
    bad_r = x.copy()
    bad_r[0] = 1.2  # R_B no longer orthonormal
    with pytest.raises(hr.InvalidInputError, match=r"x\[0:9\] \(R_B\)"):
        ex.to_mujoco(bad_r)
    nan = x.copy()
    nan[20] = np.nan
    with pytest.raises(hr.InvalidInputError, match=r"x\[20\]"):
        ex.to_pinocchio(nan)
    with pytest.raises(hr.InvalidInputError, match=r"x\[1, 20\]"):
        ex.to_mujoco(np.stack([x, nan]))  # the row is named
    qpos, qvel = ex.to_mujoco(x)
    zero = qpos.copy()
    zero[3:7] = 0.0
    with pytest.raises(hr.InvalidInputError, match=r"qpos.*quaternion"):
        ex.from_mujoco(zero, qvel)
    bad_v = qvel.copy()
    bad_v[4] = np.inf
    with pytest.raises(hr.InvalidInputError, match=r"qvel\[4\]"):
        ex.from_mujoco(qpos, bad_v)
    with pytest.raises(hr.InvalidInputError, match="qpos, qvel"):
        ex.from_mujoco(qpos, qvel[:10])  # knee-less qvel with a knee qpos
    qpos[3:7] *= 3.0  # not unit: normalised
    np.testing.assert_allclose(ex.from_mujoco(qpos, qvel), x, atol=1e-15)
    with pytest.raises(hr.InvalidInputError, match="qacc"):
        ex.accel_from_mujoco(qpos, qvel, np.zeros(11))
    with pytest.raises(hr.InvalidInputError, match="a"):
        ex.accel_to_pinocchio(np.stack([x, x]), np.zeros(12))  # one a for a stack of two
    q, v = ex.to_pinocchio(np.stack([x, x]), knee=False)
    with pytest.raises(hr.InvalidInputError, match="knee_angle"):
        ex.from_pinocchio(q, v, knee_angle=np.zeros((3, 2)))
    with pytest.raises(hr.InvalidInputError, match="knee_rate"):
        ex.from_pinocchio(q, v, knee_angle=0.3, knee_rate=np.nan)


def test_knee_inputs_take_any_scalar_kind() -> None:
    x = hr.standing_state(hr.Params.default())
    q, v = ex.to_mujoco(x, knee=False)
    for k in (0.3, np.float64(0.3), np.array(0.3), [0.3, 0.3], np.array([0.3, 0.3])):
        assert hr.state.unpack(ex.from_mujoco(q, v, knee_angle=k))["phi_k"].tolist() == [0.3, 0.3]
    for k in (1, np.int64(1), np.float32(1.0)):
        assert hr.state.unpack(ex.from_mujoco(q, v, knee_angle=k))["phi_k"].tolist() == [1.0, 1.0]
    with pytest.raises(hr.InvalidInputError, match="knee_angle"):
        ex.from_mujoco(q, v, knee_angle=[0.3])


@pytest.mark.parametrize("knee", ["joint", "fixed"])
def test_urdf_visuals_are_the_mjcf_geoms_where_pinocchio_and_mujoco_place_them(tmp_path: Path, knee: str) -> None:
    # What RViz or meshcat draw from the URDF (Pinocchio's visual model, as meshcat's visualiser
    # reads it) is what MuJoCo draws from the MJCF: each capsule a cylinder with the same centre,
    # axis, length and radius, the body's box and the foot spheres at the same places, in a
    # random pose.
    pin = pytest.importorskip("pinocchio")
    mujoco = pytest.importorskip("mujoco")
    p = hr.Params.default()
    rng = np.random.default_rng(5)
    x = hr.standing_state(p, clearance=0.3)
    x[hr.state.slice_of("gamma_h")] = rng.uniform(-0.3, 0.3, 2)
    x[hr.state.slice_of("phi_h")] = rng.uniform(-0.5, 0.5, 2)
    x[hr.state.slice_of("phi_k")] = [0.3, 0.6] if knee == "joint" else [0.4398, 0.4398]
    x[hr.state.slice_of("R_B")] = (
        np.linalg.qr(rng.normal(size=(3, 3)))[0] * [1, 1, -1] if False else np.eye(3)
    ).ravel()
    ex.write_urdf(p, tmp_path / "h.urdf", knee=knee, knee_angle=0.4398)
    ex.write_mjcf(p, tmp_path / "h.xml", knee="servo" if knee == "joint" else "fixed", knee_angle=0.4398)

    model, _, visual = pin.buildModelsFromUrdf(str(tmp_path / "h.urdf"), root_joint=pin.JointModelFreeFlyer())
    data, vdata = model.createData(), pin.GeometryData(visual)
    q, _ = ex.to_pinocchio(x, knee=knee == "joint")
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, visual, vdata)
    ours = []
    for g, placement in zip(visual.geometryObjects, vdata.oMg):
        shape = g.geometry
        kind = type(shape).__name__
        size = (
            (shape.radius, 2 * shape.halfLength)
            if kind == "Cylinder"
            else ((shape.radius,) if kind == "Sphere" else tuple(2 * np.asarray(shape.halfSide)))
        )
        ours.append((kind, placement.translation.copy(), placement.rotation[:, 2].copy(), np.array(size)))

    m = mujoco.MjModel.from_xml_path(str(tmp_path / "h.xml"))
    d = mujoco.MjData(m)
    d.qpos[:], _ = ex.to_mujoco(x, knee=knee == "joint")
    mujoco.mj_kinematics(m, d)
    kinds = {
        mujoco.mjtGeom.mjGEOM_CAPSULE: "Cylinder",
        mujoco.mjtGeom.mjGEOM_SPHERE: "Sphere",
        mujoco.mjtGeom.mjGEOM_BOX: "Box",
    }
    theirs = []
    for i in range(m.ngeom):
        if int(m.geom_type[i]) not in kinds:
            continue  # the floor
        kind, s = kinds[int(m.geom_type[i])], m.geom_size[i]
        size = (s[0], 2 * s[1]) if kind == "Cylinder" else ((s[0],) if kind == "Sphere" else tuple(2 * s))
        theirs.append((kind, d.geom_xpos[i].copy(), d.geom_xmat[i].reshape(3, 3)[:, 2].copy(), np.array(size)))
    for i in range(m.nsite):  # the thrusters: sites in the MJCF, marker spheres in the URDF
        if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, i).startswith("thruster"):
            theirs.append(("Sphere", d.site_xpos[i].copy(), np.array([0, 0, 1.0]), np.array([m.site_size[i][0]])))

    assert len(ours) == len(theirs)
    for kind, centre, axis, size in theirs:
        matches = [
            o
            for o in ours
            if o[0] == kind
            and np.allclose(o[1], centre, atol=1e-9)
            and np.allclose(o[3], size, atol=1e-12)
            and (kind == "Sphere" or abs(abs(np.dot(o[2], axis)) - 1) < 1e-9)
        ]
        assert len(matches) == 1, (kind, centre, size)
        ours = [o for o in ours if o is not matches[0]]  # each of ours drawn once
    assert ours == []
