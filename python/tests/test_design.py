"""The design search (endless.design, docs/design.md): the objective against the CLI, the
cache, and a Dask LocalCluster of two workers that loses one in the middle of a sweep."""
import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

import endless
from endless import design

pytest.importorskip("distributed")


def test_objective_matches_cli(cli, tmp_path):
    x = [2.0, 0.3, 0.5, 0.5, 0.0, 0.0, 0.0]
    cli("design", "robot", "L322-sym", ",".join(map(str, x)), "-o", tmp_path / "d.json")
    robot = endless.design_robot("L322-sym", x)
    robot.save(str(tmp_path / "p.json"))
    assert (tmp_path / "p.json").read_bytes() == (tmp_path / "d.json").read_bytes()
    got = json.loads(cli("design", "evaluate", tmp_path / "d.json", "--cell", "0.4", "--yaw",
                         "8").stdout)
    mine = endless.evaluate_design(robot, cell=0.4, yaw=8)
    for k in ("workspace_cells", "overlap_cells", "interference_cells", "margins"):
        assert got[k] == mine[k], k
    assert got["best_margin_n"] == mine["best_margin_n"]
    # Z9 is endless by the objective, and the same as the exact grid workspace
    z9 = endless.Robot.z9()
    s = endless.evaluate_design(z9, cell=0.25, yaw=12)
    w = endless.grid(z9, endless.OrientationSet("yaw:12"), "exact", cell=0.25)
    assert s["workspace_cells"] == w.feasible_points > 0


def test_bad_input(cli_error):
    with pytest.raises(endless.InputError, match="family: expected"):
        endless.design_parameters("L9-sym")
    assert cli_error("design", "robot", "L322-sym", "1,2") == \
        "parameters: expected 7 numbers separated by ',', found '1,2'"
    p = subprocess.run([sys.executable, "-m", "endless.design", "sweep", "--family", "X",
                        "-o", "unused"], capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.startswith("endless.design: family: expected L<top><middle><bottom>")
    assert not os.path.exists("unused")


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_dask_worker_killed_mid_sweep(tmp_path):
    settings = design.Settings(cell=0.2, yaw=24)
    designs = design.sample("L332-sym", 12, seed=3)
    client = design.connect(workers=2)
    killed = []
    try:
        client.wait_for_workers(2)
        pids = client.run(os.getpid)

        def kill_busy_worker(futures):
            # SIGKILL the process of a worker while it runs one of the tasks (polls the
            # scheduler until one is busy; no time limit on the sweep itself)
            while not killed and not all(f.done() for f in futures.values()):
                busy = [w for w, keys in client.processing().items() if keys]
                if busy:
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed.append(busy[0])
                else:
                    time.sleep(0.005)

        cache = design.Cache(str(tmp_path / "results.csv"))
        objectives = design.run(client, designs, settings, cache, progress=False,
                                on_submitted=kill_busy_worker)
        cache.close()
        assert killed, "every task ended before a worker was seen busy"
        client.wait_for_workers(2)
        assert pids[killed[0]] not in client.run(os.getpid).values()  # the nanny restarted it
    finally:
        client.close()
    rows = _rows(tmp_path / "results.csv")
    assert len(rows) == 12 and len({r["key"] for r in rows}) == 12
    by_key = {r["key"]: r for r in rows}
    for (f, x), j in zip(designs, objectives):
        ref = design.evaluate(f, list(map(float, x)), settings)  # here, in this process
        row = by_key[ref["key"]]
        assert float(row["objective"]) == pytest.approx(ref["objective"], abs=0, rel=1e-15)
        assert float(row["workspace_m3"]) == ref["workspace_m3"]
        assert j == float(row["objective"])

    # resumed: everything comes from the cache, nothing is submitted
    cache = design.Cache(str(tmp_path / "results.csv"))
    submitted = []

    class NoClient:
        def submit(self, *a, **k):
            submitted.append(a)
            raise AssertionError("a cached design was submitted")

    again = design.run(NoClient(), designs, settings, cache, progress=False)
    cache.close()
    assert again == objectives and not submitted
    assert len(_rows(tmp_path / "results.csv")) == 12
