"""Workspaces against `endless workspace` and the volumes of docs/reproduction.md."""
import csv
import re

import numpy as np
import pytest

from conftest import read_json

import endless

Z12 = "robots/z12.json"


def table(text, heading):
    """Rows (lists of cells) of the first markdown table after `heading`."""
    part = text.split(heading, 1)[1]
    rows = []
    for line in part.splitlines():
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip("|").split("|")])
        elif rows:
            break
    return rows[2:]  # header and rule


@pytest.fixture(scope="module")
def reproduction(root):
    return (root / "docs" / "reproduction.md").read_text()


def cli_workspace(cli, tmp_path, *args):
    out = tmp_path / "ws"
    cli("workspace", Z12, *args, "--quiet", "-o", out)
    return read_json(out / "report.json"), out


def hull_rows(reproduction):
    return [(r[0], float(r[1]), float(r[7])) for r in table(reproduction, "## Table 2")]


def test_hull_volumes_of_table_2(cli, tmp_path, root, reproduction):
    rows = hull_rows(reproduction)
    assert len(rows) == 8
    s = endless.OrientationSet("yaw:36")
    for method, fmax, doc_volume in rows:
        robot = endless.Robot.load(str(root / Z12)).with_force_limits(1, fmax)
        ws = endless.hull(robot, s, method, depth=3, tolerance=1e-4, center=(0, 0, 1.5))
        rep, out = cli_workspace(cli, tmp_path, "--orientation", "yaw:36", "--method", method,
                                 "--fmax", fmax, "--hull", "depth=3,tol=1e-4,center=0:0:1.5")
        assert ws.volume_m3 == rep["volume_m3"], method
        assert ws.evaluations == rep["evaluations"]
        assert round(ws.volume_m3, 3) == doc_volume, (method, fmax)
        assert ws.method_used == "hull" and ws.mesh.vertices.shape == (258, 3)
        assert ws.mesh.volume == pytest.approx(ws.volume_m3, rel=1e-12)
        ws.mesh.write_ply(str(tmp_path / "py.ply"))
        ws.mesh.write_stl(str(tmp_path / "py.stl"), f"endless-z12 hull {method}")
        assert (tmp_path / "py.ply").read_bytes() == (out / "mesh.ply").read_bytes()
        assert (tmp_path / "py.stl").read_bytes() == (out / "mesh.stl").read_bytes()
        ply = (out / "mesh.ply").read_text().splitlines()
        start = ply.index("end_header") + 1
        verts = np.array([[float(x) for x in line.split()] for line in ply[start:start + 258]])
        assert np.allclose(verts, ws.mesh.vertices, rtol=0, atol=5e-9)
        tris = np.array([[int(x) for x in line.split()[1:]] for line in ply[start + 258:]])
        assert np.array_equal(tris, ws.mesh.triangles)


def reference_grid_volume(root):
    """The exact Z12 grid volume of ../shared/reference/README.md (8.352 m^3 at f_max 10)."""
    ref = root.parent / "shared" / "reference" / "README.md"
    if not ref.is_file():
        return None
    m = re.search(r"^\| 10 \| 0\.2 \| 24 \| ([0-9.]+) \|", ref.read_text(), re.M)
    return float(m.group(1)) if m else None


def test_grid_volumes(cli, tmp_path, root, reproduction):
    rows = table(reproduction, "## Exact volumes on a grid")
    assert len(rows) == 6
    s = endless.OrientationSet("yaw:24")
    for fmax, method, reference, ours, cells, _ in rows:
        robot = endless.Robot.load(str(root / Z12)).with_force_limits(1, float(fmax))
        ws = endless.grid(robot, s, method, cell=0.2)
        rep, out = cli_workspace(cli, tmp_path, "--orientation", "yaw:24", "--method", method,
                                 "--fmax", fmax, "--grid", "0.2")
        assert ws.volume_m3 == rep["volume_m3"]
        assert ws.feasible_points == int(cells) == int(ws.grid.sum())
        assert round(ws.volume_m3, 3) == float(ours)
        if method == "exact":
            assert ws.volume_m3 == pytest.approx(float(reference), abs=5e-4)
        with open(out / "points.csv") as f:
            pts = [[float(x) for x in row] for row in csv.reader(f) if row and row[0][0] != "x"]
        assert np.allclose(np.array(pts), ws.points, rtol=0, atol=1e-9)
    ref = reference_grid_volume(root)
    if ref is not None:
        ws = endless.grid(endless.Robot.load(str(root / Z12)), s, "exact", cell=0.2)
        assert round(ws.volume_m3, 3) == ref == 8.352


def test_grid_layout_and_in_workspace(root):
    robot = endless.Robot.load(str(root / Z12))
    s = endless.OrientationSet("yaw:12")
    ws = endless.grid(robot, s, "icf", cell=0.25, threads=2)
    assert ws.grid.shape == (12, 16, 16) and ws.cell == 0.25
    k, j, i = np.nonzero(ws.grid)
    centres = ws.box[0] + (np.stack([i, j, k], axis=1) + 0.5) * ws.cell
    assert np.allclose(centres, ws.points)
    z, y, x = np.indices(ws.grid.shape)
    every = ws.box[0] + (np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1) + 0.5) * ws.cell
    inside = endless.in_workspace(robot, every, s, "icf", threads=2)
    assert np.array_equal(inside, ws.grid.ravel().astype(bool))
    assert ws.volume_m3 == pytest.approx(ws.grid.sum() * 0.25 ** 3, rel=1e-12)


def test_workspace_threads_do_not_change_the_result(root):
    robot = endless.Robot.load(str(root / Z12))
    s = endless.OrientationSet("yaw:12")
    a = endless.hull(robot, s, "icf", depth=2, threads=1)
    b = endless.hull(robot, s, "icf", depth=2, threads=2)
    assert a.volume_m3 == b.volume_m3 and np.array_equal(a.mesh.vertices, b.mesh.vertices)


def test_bad_workspace_input(root):
    robot = endless.Robot.load(str(root / Z12))
    s = endless.OrientationSet("yaw:4")
    with pytest.raises(endless.InputError, match="criterion: expected total or inclusion"):
        endless.grid(robot, s, criterion="most")
    with pytest.raises(endless.InputError, match="box"):
        endless.grid(robot, s, box=[[0, 0, 0], [1, -1, 1]])
    with pytest.raises(endless.InputError):
        endless.hull(robot, s, center=(5, 5, 5))
    with pytest.raises(endless.InputError):
        endless.hull(robot, s, method="dykstra", dykstra_tol=0)


def test_wrench_box_as_the_cli(cli, tmp_path, root):
    lo, hi = [-0.5, -0.5, -1.0, 0, 0, 0], [0.5, 0.5, 0, 0, 0, 0.05]
    rep, _ = cli_workspace(cli, tmp_path, "--orientation", "yaw:12", "--method", "icf",
                           "--grid", "0.25", "--wrench-box",
                           ",".join(map(str, lo)) + ":" + ",".join(map(str, hi)))
    robot = endless.Robot.load(str(root / Z12))
    ws = endless.grid(robot, endless.OrientationSet("yaw:12"), "icf", cell=0.25,
                      wrench=[lo, hi])
    assert ws.volume_m3 == rep["volume_m3"] and ws.evaluations == rep["evaluations"]
    single = endless.grid(robot, endless.OrientationSet("yaw:12"), "icf", cell=0.25)
    assert ws.feasible_points < single.feasible_points
    with pytest.raises(endless.InputError, match="LO <= HI"):
        endless.grid(robot, endless.OrientationSet("yaw:12"), wrench=[hi, lo])


@pytest.mark.parametrize("criterion", ["total", "inclusion"])
def test_criterion_as_the_cli(cli, tmp_path, root, criterion):
    s = endless.OrientationSet("range:roll=-0.3:0.3:3,yaw=-3:3:4")
    rep, _ = cli_workspace(cli, tmp_path, "--orientation", s.spec, "--method", "cf",
                           "--grid", "0.25", "--criterion", criterion, "--threads", "2")
    robot = endless.Robot.load(str(root / Z12))
    ws = endless.grid(robot, s, "cf", cell=0.25, criterion=criterion, threads=2)
    assert ws.volume_m3 == rep["volume_m3"] and ws.feasible_points == rep["feasible_points"]
    inside = endless.in_workspace(robot, ws.points, s, "cf", criterion)
    assert inside.all()
