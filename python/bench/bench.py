"""Benchmarks of the Python package (docs/benchmarks.md, "Python package"). Not a test.

  build/python/venv/bin/python python/bench/bench.py [--poses 100000] [--rounds 7] [--json]

overhead: endless.evaluate_many on N poses (Z12, positions x a yaw set, one thread) against
          the same loop run inside C++ alone (endless._endless._reference_loop: no numpy, no
          argument conversion, results in C++ vectors); per method, the medians of the
          rounds of the calling thread's CPU time (robust to load) and of the wall time.
gil:      the same work split between 2 Python threads (each evaluate_many with threads=1,
          so the GIL must be released for them to overlap) against one thread doing both
          halves, and threads=2 inside one call; CPU/wall of the process during the 2-thread
          run (above 1 only when the threads overlap); and the rate of a pure-Python
          thread while a call runs, over its rate alone (near 0 if the call held the GIL;
          region_mesh, which holds it, for contrast).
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
    wall, cpu, ref_wall, ref_cpu = [], [], [], []
    for _ in range(rounds):  # interleaved, so that load on the machine hits both alike
        t0, c0 = time.perf_counter(), time.thread_time()
        endless.evaluate_many(robot, pos, s, method)  # threads=1: runs in this thread
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - t0)
        w, c = endless._endless._reference_loop(robot, pos, s, method)
        ref_wall.append(w)
        ref_cpu.append(c)
    n = len(pos) * len(s)
    med = statistics.median
    return {"method": method, "poses": n, "rounds": rounds,
            "python_cpu_ns_per_pose": med(cpu) / n * 1e9,
            "cpp_cpu_ns_per_pose": med(ref_cpu) / n * 1e9,
            "overhead_cpu_percent": (med(cpu) - med(ref_cpu)) / med(ref_cpu) * 100,
            "python_wall_ns_per_pose": med(wall) / n * 1e9,
            "cpp_wall_ns_per_pose": med(ref_wall) / n * 1e9,
            "overhead_wall_percent": (med(wall) - med(ref_wall)) / med(ref_wall) * 100}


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


def spinner_share(call):
    """Iterations per second of a pure-Python thread while `call` runs in the main thread,
    over its rate while the main thread sleeps: about 1 (or, on a free core, more) when the
    call releases the GIL, near 0 when it holds it."""
    count, done = [0], threading.Event()

    def spin():
        while not done.is_set():
            count[0] += 1

    t = threading.Thread(target=spin)
    t.start()
    try:
        c0, t0 = count[0], time.perf_counter()
        time.sleep(0.3)
        alone = (count[0] - c0) / (time.perf_counter() - t0)
        c0, t0 = count[0], time.perf_counter()
        call()
        during = (count[0] - c0) / (time.perf_counter() - t0)
    finally:
        done.set()
        t.join()
    return during / alone


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--poses", type=int, default=100000)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    robot = endless.Robot.load(str(ROOT / "robots" / "z12.json"))
    pos, s = poses(a.poses, 40)
    out = {"overhead": [overhead(robot, pos, s, m, a.rounds) for m in ("cf", "icf")],
           "gil": [gil(robot, pos, s, "icf", max(3, a.rounds // 3))]}
    turn = endless.OrientationSet("yaw:3000")
    out["spinner"] = {
        "evaluate_many": spinner_share(lambda: endless.evaluate_many(robot, pos, s, "icf")),
        "grid": spinner_share(lambda: endless.grid(robot, s, "icf", cell=0.1)),
        "region_mesh (holds the GIL)": spinner_share(lambda: endless.region_mesh(robot, turn))}
    if a.json:
        print(json.dumps(out, indent=1))
        return
    for r in out["overhead"]:
        print(f"overhead {r['method']:4s} {r['poses']} poses, CPU: python "
              f"{r['python_cpu_ns_per_pose']:.0f} ns/pose, C++ {r['cpp_cpu_ns_per_pose']:.0f} "
              f"ns/pose, {r['overhead_cpu_percent']:+.1f} %; wall: python "
              f"{r['python_wall_ns_per_pose']:.0f}, C++ {r['cpp_wall_ns_per_pose']:.0f}, "
              f"{r['overhead_wall_percent']:+.1f} %")
    for r in out["gil"]:
        print(f"gil {r['method']} {r['poses']} poses: 1 thread {r['one_thread_s']:.3f} s, "
              f"2 Python threads {r['two_python_threads_s']:.3f} s "
              f"(x{r['speedup_python_threads']:.2f}, CPU/wall "
              f"{r['two_python_threads_cpu_per_wall']:.2f}), threads=2 {r['threads2_s']:.3f} s "
              f"(x{r['speedup_threads2']:.2f})")

    for name, v in out["spinner"].items():
        print(f"python thread during {name}: {v:.2f} of its rate alone")


if __name__ == "__main__":
    main()
