"""Orientation sets: the CLI's specs, arrays of angles, bad specs."""
import csv

import numpy as np
import pytest

import endless


def cli_angles(cli, tmp_path, spec):
    out = tmp_path / "o"
    cli("forces", "robots/z12.json", "--at", "0,0,1.5", "--orientation", spec, "--quiet",
        "-o", out, check=False)
    with open(out / "forces.csv") as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r["roll_rad"]), float(r["pitch_rad"]), float(r["yaw_rad"])]
                     for r in rows])


@pytest.mark.parametrize("spec", ["constant", "yaw:36", "rpy:0.1,-0.2,0.3",
                                  "range:roll=-0.1:0.1:3,yaw=0:1:4", "range:pitch=0.2:0.2:1"])
def test_spec_gives_the_cli_angles(cli, tmp_path, spec):
    s = endless.OrientationSet(spec)
    assert s.spec == spec
    assert np.array_equal(s.angles, cli_angles(cli, tmp_path, spec))  # %.17g round-trips
    assert len(s) == len(s.angles) and s.rotations.shape == (len(s), 3, 3)


def test_rotations_are_rz_ry_rx():
    s = endless.OrientationSet("rpy:0.1,-0.2,0.3")
    r, p, y = 0.1, -0.2, 0.3
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    assert np.allclose(s.rotations[0], Rz @ Ry @ Rx, atol=1e-15)


def test_from_angles():
    spec = endless.OrientationSet("yaw:12")
    arr = endless.OrientationSet.from_angles(spec.angles)
    assert np.array_equal(arr.angles, spec.angles) and arr.spec == "angles:12"
    with pytest.raises(endless.InputError, match="row 1"):
        endless.OrientationSet.from_angles(np.array([[0, 0, 0], [0, np.nan, 0]]))
    with pytest.raises(endless.InputError):
        endless.OrientationSet.from_angles(np.zeros((0, 3)))


@pytest.mark.parametrize("spec", ["yaw:0", "yaw:x", "rpy:1,2", "range:roll=0:1", "spin:3", ""])
def test_bad_spec_has_the_cli_message(cli_error, tmp_path, spec):
    expected = cli_error("forces", "robots/z12.json", "--at", "0,0,1.5", "--orientation", spec,
                         "-o", tmp_path / "o")
    with pytest.raises(endless.InputError) as e:
        endless.OrientationSet(spec)
    assert str(e.value) == expected
