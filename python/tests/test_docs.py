"""The example of docs/python.md runs as written. Run as a script, it writes the figures into
the current folder (docs/figures)."""
import os
import pathlib
import re

DOC = pathlib.Path(__file__).resolve().parents[2] / "docs" / "python.md"


def run_cells():
    ns = {}
    for cell in re.findall(r"^```python\n(.*?)^```", DOC.read_text(), re.S | re.M):
        exec(compile(cell, str(DOC), "exec"), ns)
    return ns


def test_example_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ns = run_cells()
    assert ns["b"].feasible.all() and ns["b"].forces.shape == (1, 360, 12)
    exact = dict(zip(ns["r_P"], ns["vol"]["exact"]))
    assert round(exact[0.3], 3) == 8.352
    assert all(e >= i for e, i in zip(ns["vol"]["exact"], ns["vol"]["icf"]))
    for png in ("python-forces.png", "python-volume-rp.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


if __name__ == "__main__":
    run_cells()
    print("wrote", *sorted(p for p in os.listdir(".") if p.startswith("python-")))
