"""Interference maps, the interference-free workspace and clearance against
`endless interference`; robot images against `endless pack` / `endless inspect`."""
import numpy as np
import pytest

from conftest import read_json

import endless

ROBOT = "robots/z12-interference.json"


@pytest.fixture(scope="module")
def cli_out(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("intf")
    cli("interference", ROBOT, "--grid", "0.2", "--orientation", "yaw:24", "--quiet", "-o", out)
    return out


@pytest.fixture(scope="module")
def report(cli_out):
    return read_json(cli_out / "report.json")


@pytest.fixture(scope="module")
def robot(root):
    return endless.Robot.load(str(root / ROBOT))


@pytest.mark.parametrize("rule,key", [("geometric", "geometric"), ("centre", "numeric_centre"),
                                      ("cell", "numeric_cell")])
def test_maps_are_the_cli_maps(report, robot, rule, key):
    s = endless.OrientationSet("yaw:24")
    m = endless.interference_map(robot, s, cell=0.2, rule=rule)
    # the count of segment distances depends on how blocks split among threads, the map not
    assert np.array_equal(endless.interference_map(robot, s, cell=0.2, rule=rule, threads=2).grid,
                          m.grid)
    assert m.cells_set == report["maps"][key]["cells"] == int(m.grid.sum())
    assert m.volume_m3 == report["maps"][key]["volume_m3"]
    assert m.evaluations == report["maps"][key]["evaluations"]
    assert m.grid.shape == (15, 20, 20) and len(m.pairs) == 66 == len(m.pair_cells)
    listed = {tuple(p["cables"]): p[f"{key}_cells"] for p in report["pairs"]["interfering"]}
    for (i, j), n in zip(m.pairs, m.pair_cells):
        assert listed.get((i + 1, j + 1), 0) == n


def test_free_workspace_and_clearance(report, robot):
    s = endless.OrientationSet("yaw:24")
    ws = endless.grid(robot, s, "icf", cell=0.2)
    assert ws.volume_m3 == report["workspace"]["volume_m3"]
    m = endless.interference_map(robot, s, cell=0.2, rule="cell")
    fr = endless.interference_free(ws, m)
    want = report["interference_free"]
    for k in ["workspace_cells", "interference_cells", "overlap_cells", "free_cells",
              "workspace_m3", "interference_m3", "free_m3", "clearance_m"]:
        assert getattr(fr, k) == want[k], k
    assert list(fr.clearance_workspace) == want["clearance_workspace_cell_m"]
    assert list(fr.clearance_interference) == want["clearance_interference_cell_m"]
    cc = endless.cable_clearance(robot, ws.points, s, threads=2)
    want = report["cable_clearance_in_workspace"]
    assert cc.distance_m == want["distance_m"]
    assert [cc.i + 1, cc.j + 1] == want["cables"]
    assert list(cc.r) == want["position_m"] and cc.yaw == want["yaw_rad"]
    assert fr.free_mesh.triangles.shape[1] == 3


def test_region_mesh_is_the_cli_regions(robot, cli_out, tmp_path):
    # The CLI draws the triangles at --region-yaw 36 angles about z over the map's box, its
    # rotations made by Eigen's AngleAxis (whose R[2, 2] is (1 - cos) + cos, not 1).
    yaw = -np.pi + 2 * np.pi * np.arange(36) / 36
    c, s = np.cos(yaw), np.sin(yaw)
    rots = np.zeros((36, 3, 3))
    rots[:, 0, 0] = rots[:, 1, 1] = c
    rots[:, 0, 1], rots[:, 1, 0] = -s, s
    rots[:, 2, 2] = (1 - c) + c
    mesh = endless.region_mesh(robot, rots, box=robot.frame)
    mesh.write_ply(str(tmp_path / "regions.ply"))
    assert (tmp_path / "regions.ply").read_bytes() == (cli_out / "regions.ply").read_bytes()
    mesh = endless.region_mesh(robot, endless.OrientationSet("yaw:4"))
    assert mesh.triangles.shape[0] > 0
    lo, hi = robot.frame
    assert (mesh.vertices >= lo - 1e-9).all() and (mesh.vertices <= hi + 1e-9).all()


def test_bad_interference_input(robot):
    with pytest.raises(endless.InputError, match="rule: expected geometric, centre or cell"):
        endless.interference_map(robot, endless.OrientationSet("yaw:4"), rule="exact")


def test_pack_is_the_cli_image(cli, tmp_path, root):
    path = tmp_path / "z12.img"
    cli("pack", "robots/z12.json", "--grid", "0.2", "--orientation", "yaw:24", "-o", path)
    robot = endless.Robot.load(str(root / "robots" / "z12.json"))
    res = endless.pack(robot, endless.OrientationSet("yaw:24"), cell=0.2, threads=2)
    data = path.read_bytes()
    assert res.image == data
    # the map is the nearest forces' (exact): the reference's 1044 cells of
    # ../shared/reference/README.md (ICF keeps 998)
    ws = endless.grid(robot, endless.OrientationSet("yaw:24"), "nearest", cell=0.2)
    assert np.array_equal(res.workspace, ws.grid) and res.workspace_cells == 1044
    icf = endless.pack(robot, endless.OrientationSet("yaw:24"), cell=0.2, threads=2, method="icf")
    assert icf.workspace_cells == 998
    img = endless.inspect(data, str(path))
    assert img.robot.to_json() == robot.to_json()
    assert np.array_equal(img.workspace, res.workspace) and np.array_equal(img.free, res.free)
    assert np.array_equal(img.orientations, endless.OrientationSet("yaw:24").angles)
    text = cli("inspect", path).stdout
    assert f"CRC-32 0x{img.crc32:08x}" in text and f"format version {img.version}" in text


@pytest.mark.parametrize("cut", [lambda d: d[:100], lambda d: d[:-1] + bytes([d[-1] ^ 1]),
                                 lambda d: b"XNDLSIMG" + d[8:]])
def test_bad_image_has_the_cli_message(cli, cli_error, tmp_path, cut):
    path = tmp_path / "z12.img"
    cli("pack", "robots/z12.json", "--grid", "0.5", "--orientation", "yaw:4", "-o", path)
    bad = tmp_path / "bad.img"
    bad.write_bytes(cut(path.read_bytes()))
    expected = cli_error("inspect", bad)
    with pytest.raises(endless.InputError) as e:
        endless.inspect(bad.read_bytes(), str(bad))
    assert str(e.value) == expected
