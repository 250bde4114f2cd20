"""Benchmarks of the Python package (docs/benchmarks.md, "Python package"). Not a test.

  build/python/venv/bin/python python/bench/bench.py [--poses 100000] [--rounds 7] [--json]

overhead: endless.evaluate_many on N poses (Z12, positions x a yaw set, one thread) against
          the same loop run inside C++ alone (endless._endless._reference_loop: no numpy, no argument
          conversion, results in C++ vectors); per method, the median of the rounds.
gil:      the same work split between 2 Python threads (each evaluate_many with threads=1,
          so the GIL must be released for them to overlap) against one thread doing both
          halves, and threads=2 inside one call; CPU/wall of the process during the 2-thread
          run (above 1 only when the threads overlap, whatever the load).
"""
import argparse
import json
import pathlib
import statistics
import threading
import time

import numpy as np

import endless

ROOT = pathlib.Path(__file__).resolve().parents[2]


def poses(n_poses, k):
    rng = np.random.default_rng(1)
    n = n_poses // k
    return rng.uniform([-1.6, -1.6, 0.2], [1.6, 1.6, 2.8], size=(n, 3)), \
        endless.OrientationSet(f"yaw:{k}")


def timed(fn, cpu=None):
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    wall = time.perf_counter() - t0
    if cpu is not None:
        cpu.append((time.process_time() - c0) / wall)
    return wall


def overhead(robot, pos, s, method, rounds):
    py, cpp = [], []
    for _ in range(rounds):  # interleaved, so that load on the machine hits both alike
        py.append(timed(lambda: endless.evaluate_many(robot, pos, s, method)))
        cpp.append(endless._endless._reference_loop(robot, pos, s, method))
    n = len(pos) * len(s)
    p, c = statistics.median(py), statistics.median(cpp)
    return {"method": method, "poses": n, "python_ns_per_pose": p / n * 1e9,
            "cpp_ns_per_pose": c / n * 1e9, "overhead_percent": (p - c) / c * 100}


def gil(robot, pos, s, method, rounds):
    halves = np.array_split(pos, 2)
    seq, par, inner, par_cpu = [], [], [], []
    for _ in range(rounds):
        seq.append(timed(lambda: [endless.evaluate_many(robot, h, s, method) for h in halves]))

        def two_threads():
            th = [threading.Thread(target=endless.evaluate_many, args=(robot, h, s, method))
                  for h in halves]
            for t in th:
                t.start()
            for t in th:
                t.join()

        par.append(timed(two_threads, par_cpu))
        inner.append(timed(lambda: endless.evaluate_many(robot, pos, s, method, threads=2)))
    a, b, c = (statistics.median(x) for x in (seq, par, inner))
    return {"method": method, "poses": len(pos) * len(s), "one_thread_s": a,
            "two_python_threads_s": b, "threads2_s": c, "speedup_python_threads": a / b,
            "speedup_threads2": a / c,
            "two_python_threads_cpu_per_wall": statistics.median(par_cpu)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--poses", type=int, default=100000)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    robot = endless.Robot.load(str(ROOT / "robots" / "z12.json"))
    pos, s = poses(a.poses, 40)
    out = {"overhead": [overhead(robot, pos, s, m, a.rounds) for m in ("cf", "icf")],
           "gil": [gil(robot, pos, s, "icf", a.rounds)]}
    if a.json:
        print(json.dumps(out, indent=1))
        return
    for r in out["overhead"]:
        print(f"overhead {r['method']:4s} {r['poses']} poses: python {r['python_ns_per_pose']:.0f}"
              f" ns/pose, C++ {r['cpp_ns_per_pose']:.0f} ns/pose, "
              f"overhead {r['overhead_percent']:+.1f} %")
    for r in out["gil"]:
        print(f"gil {r['method']} {r['poses']} poses: 1 thread {r['one_thread_s']:.3f} s, "
              f"2 Python threads {r['two_python_threads_s']:.3f} s "
              f"(x{r['speedup_python_threads']:.2f}, CPU/wall "
              f"{r['two_python_threads_cpu_per_wall']:.2f}), threads=2 {r['threads2_s']:.3f} s "
              f"(x{r['speedup_threads2']:.2f})")


if __name__ == "__main__":
    main()
