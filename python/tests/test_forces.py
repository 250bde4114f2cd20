"""Per pose and vectorised: the numbers of `endless forces`, vectorised == scalar."""
import csv

import numpy as np
import pytest

import endless

Z12 = "robots/z12.json"
AT = [(0.0, 0.0, 1.5), (0.6, -0.4, 1.2), (1.2, 0.9, 2.0)]


def g(v, digits):
    return "%.*g" % (digits, v)


def cli_forces(cli, tmp_path, at, spec, method, extra=()):
    out = tmp_path / f"f-{method}"
    cli("forces", Z12, "--at", ",".join(map(repr, at)), "--orientation", spec, "--method",
        method, "--quiet", "-o", out, *extra, check=False)
    with open(out / "forces.csv") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def z12(root):
    return endless.Robot.load(str(root / Z12))


@pytest.mark.parametrize("method", endless.METHODS)
@pytest.mark.parametrize("at", AT)
def test_forces_are_the_cli_numbers(cli, tmp_path, z12, method, at):
    spec = "yaw:24"
    rows = cli_forces(cli, tmp_path, at, spec, method)
    s = endless.OrientationSet(spec)
    assert len(rows) == len(s)
    for row, rpy in zip(rows, s.angles):
        res = endless.forces(z12, at, rpy, method)
        assert (row["feasible"] == "1") == res.feasible
        if res.forces is None:
            assert row["f1_N"] == ""
            continue
        assert [row[f"f{i + 1}_N"] for i in range(12)] == [g(f, 12) for f in res.forces]
        chk = endless.verify(z12, at, rpy, res.forces, tol=1e300)
        assert row["residual_N"] == g(chk.residual, 4)


def test_force_limits_and_wrench_as_the_cli(cli, tmp_path, z12):
    w = (0.5, -0.3, -2.0, 0.01, 0.0, 0.02)
    rows = cli_forces(cli, tmp_path, AT[1], "yaw:12", "icf",
                      ["--fmin", "2", "--fmax", "30", "--wrench", ",".join(map(repr, w))])
    r = z12.with_force_limits(2, 30)
    for row, rpy in zip(rows, endless.OrientationSet("yaw:12").angles):
        res = endless.forces(r, AT[1], rpy, "icf", wrench=w)
        assert (row["feasible"] == "1") == res.feasible
        if res.forces is not None:
            assert [row[f"f{i + 1}_N"] for i in range(12)] == [g(f, 12) for f in res.forces]


def test_kinematics(z12):
    r, rpy = np.array([0.3, -0.2, 1.4]), (0.05, -0.1, 0.7)
    k = endless.kinematics(z12, r, rpy)
    R = endless.OrientationSet("rpy:0.05,-0.1,0.7").rotations[0]
    l = z12.base - r - z12.platform @ R.T
    assert np.allclose(k.lengths, np.linalg.norm(l, axis=1), rtol=0, atol=1e-14)
    assert np.allclose(k.unit, l / k.lengths[:, None], atol=1e-14)
    rb = z12.platform @ R.T
    assert np.allclose(k.structure_matrix, np.vstack([k.unit.T, np.cross(rb, k.unit).T]),
                       atol=1e-14)
    assert np.array_equal(endless.structure_matrix(z12, r, rpy), k.structure_matrix)
    with pytest.raises(endless.InputError, match="pose"):
        endless.kinematics(z12, z12.base[0] - z12.platform[0])


def test_verify_and_margin(z12):
    res = endless.forces(z12, AT[0], (0, 0, 0.2), "icf")
    assert res.feasible
    ok = endless.verify(z12, AT[0], (0, 0, 0.2), res.forces)
    assert ok.ok and ok.residual <= 1e-6 and ok.worst_cable == -1
    bad = res.forces.copy()
    bad[4] = 10.5
    chk = endless.verify(z12, AT[0], (0, 0, 0.2), bad)
    assert not chk.ok and chk.worst_cable == 4 and chk.worst_excess == pytest.approx(0.5)
    with pytest.raises(endless.InputError, match="expected 12 forces"):
        endless.verify(z12, AT[0], (0, 0, 0), [1.0] * 11)
    # the margin decides exact feasibility: > 0 inside, < 0 outside
    for at in AT + [(1.9, 1.9, 0.2)]:
        for rpy in endless.OrientationSet("yaw:12").angles:
            mg = endless.capacity_margin(z12, at, rpy)
            ex = endless.forces(z12, at, rpy, "exact", margin_always=True)
            assert ex.margin == mg
            assert ex.feasible == (mg >= 0)


def test_bad_method_has_the_cli_message(cli_error, tmp_path, z12):
    expected = cli_error("forces", Z12, "--at", "0,0,1.5", "--method", "simplex", "-o",
                         tmp_path / "o")
    with pytest.raises(endless.InputError) as e:
        endless.forces(z12, AT[0], method="simplex")
    assert str(e.value) == expected
    with pytest.raises(endless.InputError) as e:
        endless.evaluate_many(z12, np.zeros((1, 3)), method="simplex")
    assert str(e.value) == expected


def test_bad_threads_has_the_cli_message(cli_error, tmp_path, z12):
    expected = cli_error("workspace", Z12, "--grid", "0.5", "--threads", "0", "-o",
                         tmp_path / "o")
    with pytest.raises(endless.InputError) as e:
        endless.evaluate_many(z12, np.zeros((1, 3)), threads=0)
    assert "--" + str(e.value) == expected


def grid_positions(n):
    rng = np.random.default_rng(7)
    return rng.uniform([-1.6, -1.6, 0.3], [1.6, 1.6, 2.7], size=(n, 3))


@pytest.mark.parametrize("method", endless.METHODS)
@pytest.mark.parametrize("threads", [1, 3])
def test_vectorised_equals_scalar(z12, method, threads):
    pos = grid_positions(25)
    s = endless.OrientationSet("range:roll=-0.1:0.1:2,yaw=-3:3:5")
    b = endless.evaluate_many(z12, pos, s, method, threads=threads, margin_always=True)
    assert b.feasible.shape == (25, 10) and b.forces.shape == (25, 10, 12)
    for i, r in enumerate(pos):
        for k, rpy in enumerate(s.angles):
            res = endless.forces(z12, r, rpy, method, margin_always=True)
            assert b.feasible[i, k] == res.feasible
            if res.forces is None:
                assert np.isnan(b.forces[i, k]).all()
            else:
                assert np.array_equal(b.forces[i, k], res.forces)
            assert (np.isnan(b.margin[i, k]) if res.margin is None
                    else b.margin[i, k] == res.margin)
            assert b.iterations[i, k] == res.iterations
            assert b.converged[i, k] == res.converged
    assert 0 < b.feasible.sum() < b.feasible.size


@pytest.mark.parametrize("threads", [1, 2])
def test_margins_and_lengths_vectorised(z12, threads):
    pos = grid_positions(20)
    s = endless.OrientationSet("yaw:6")
    mg = endless.margin_many(z12, pos, s, threads=threads)
    ln = endless.lengths_many(z12, pos, s, threads=threads)
    for i, r in enumerate(pos):
        for k, rpy in enumerate(s.angles):
            assert mg[i, k] == endless.capacity_margin(z12, r, rpy)
            assert np.array_equal(ln[i, k], endless.kinematics(z12, r, rpy).lengths)


def test_positions_checked_first(z12):
    with pytest.raises(endless.InputError, match="positions: row 2"):
        endless.evaluate_many(z12, np.array([[0, 0, 1], [0, 0, 1], [0, np.inf, 1]]))
    b = endless.evaluate_many(z12, np.zeros((0, 3)))
    assert b.forces.shape == (0, 1, 12)
    # any numpy dtype or layout is converted
    a = np.zeros((4, 5))
    a[:, 2] = 1.5
    assert endless.evaluate_many(z12, a[:, :3]).feasible.all()
    assert endless.evaluate_many(z12, np.array([[0, 0, 2]])).feasible.all()


def test_lists_are_taken(z12):
    s = endless.OrientationSet("yaw:4")
    a = endless.evaluate_many(z12, [[0, 0, 1.5], [0.5, 0.2, 1.0]], s, "icf")
    b = endless.evaluate_many(z12, np.array([[0, 0, 1.5], [0.5, 0.2, 1.0]]), s, "icf")
    assert np.array_equal(a.forces, b.forces, equal_nan=True)
    c = endless.margin_many(z12, positions=[[0, 0, 1.5]], orientations=s)
    assert c.shape == (1, 4)
    with pytest.raises(endless.InputError, match=r"positions: expected an \(N, 3\) array"):
        endless.lengths_many(z12, [[0, 0]])
    with pytest.raises(endless.InputError, match="points"):
        endless.cable_clearance(z12, np.zeros(3), s)
