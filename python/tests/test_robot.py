"""Robots: generators, load/save, arrays and bad input against `endless robot`."""
import json

import numpy as np
import pytest

import endless


@pytest.mark.parametrize("family,args,kwargs", [
    ("z12", [], {}),
    ("z9", ["--rP", "0.25", "--hB", "1.5", "--fmax", "50"], {"rP": 0.25, "hB": 1.5, "f_max": 50}),
    ("z12", ["--rB", "1.8", "--HP", "0.6", "--fmin", "2", "--name", "t"],
     {"rB": 1.8, "HP": 0.6, "f_min": 2, "name": "t"}),
    ("cube8", ["--fmax", "20"], {"f_max": 20}),
])
def test_generators_match_cli(cli, family, args, kwargs):
    text = cli("robot", family, *args).stdout
    robot = getattr(endless.Robot, family)(**kwargs)
    assert robot.to_json() == text


def test_arrays_are_the_file(root):
    robot = endless.Robot.load(str(root / "robots" / "z12.json"))
    doc = json.loads((root / "robots" / "z12.json").read_text())
    assert robot.m == len(doc["cables"]) == 12
    assert np.array_equal(robot.base, [c["base"] for c in doc["cables"]])
    assert np.array_equal(robot.platform, [c["platform"] for c in doc["cables"]])
    assert np.array_equal(robot.f_min, [c["f_min"] for c in doc["cables"]])
    assert np.array_equal(robot.f_max, [c["f_max"] for c in doc["cables"]])
    assert np.array_equal(robot.frame, [doc["frame"]["min"], doc["frame"]["max"]])
    assert robot.base.shape == (12, 3) and robot.wrench.shape == (6,)


def test_save_load_round_trip(tmp_path, cli):
    robot = endless.Robot.z9(rP=0.27, f_max=30).with_force_limits(0.5, 40)
    robot.wrench = [0, 0, -9.81, 0, 0, 0]
    path = tmp_path / "r.json"
    robot.save(str(path))
    again = endless.Robot.load(str(path))
    assert again.to_json() == robot.to_json()
    assert np.array_equal(again.f_max, np.full(9, 40.0))
    assert np.array_equal(again.wrench, [0, 0, -9.81, 0, 0, 0])
    assert cli("robot", "check", path).returncode == 0


@pytest.mark.parametrize("edit", [
    lambda d: d["cables"][3].update(f_min=-1),
    lambda d: d["cables"][0].update(base=[0, 0]),
    lambda d: d.update(extra=1),
    lambda d: d.update(cables=d["cables"][:6]),
    lambda d: d["cables"][5]["winch"].update(node=200),
])
def test_bad_robot_file_has_the_cli_message(tmp_path, root, cli_error, edit):
    doc = json.loads((root / "robots" / "z12.json").read_text())
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    expected = cli_error("robot", "check", path)
    with pytest.raises(endless.InputError) as e:
        endless.Robot.load(str(path))
    assert str(e.value) == expected
    with pytest.raises(endless.InputError) as e:
        endless.Robot.from_json(path.read_text(), str(path))
    assert str(e.value) == expected


# The generators name an option by its keyword: --rB is rB, --fmin is f_min.
@pytest.mark.parametrize("args,kwargs", [
    (["--rB", "-1"], {"rB": -1}),
    (["--hB", "3"], {"hB": 3}),
    (["--hP", "0.7"], {"hP": 0.7}),
    (["--fmin", "-2"], {"f_min": -2}),
    (["--fmin", "5", "--fmax", "5"], {"f_min": 5, "f_max": 5}),
    (["--HB", "2000"], {"HB": 2000}),
])
def test_bad_generator_option_has_the_cli_message(cli_error, args, kwargs):
    expected = cli_error("robot", "z12", *args)
    expected = expected.replace("--fmin:", "f_min:").replace("--fmax:", "f_max:").lstrip("-")
    with pytest.raises(endless.InputError) as e:
        endless.Robot.z12(**kwargs)
    assert str(e.value) == expected


def test_bad_force_limits_have_the_cli_message(root, tmp_path, cli_error):
    expected = cli_error("forces", "robots/z12.json", "--at", "0,0,1.5", "--fmin", "5",
                         "--fmax", "4", "-o", tmp_path / "o")
    with pytest.raises(endless.InputError) as e:
        endless.Robot.load(str(root / "robots" / "z12.json")).with_force_limits(5, 4)
    assert "--fmin/--fmax: " + str(e.value) == expected
    assert not (tmp_path / "o").exists()


def test_missing_file(cli_error, tmp_path):
    expected = cli_error("robot", "check", tmp_path / "none.json")
    with pytest.raises(endless.InputError, match="cannot open") as e:
        endless.Robot.load(str(tmp_path / "none.json"))
    assert str(e.value) == expected
    assert isinstance(e.value, endless.Error)
