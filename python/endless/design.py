"""Design synthesis on Dask: sweeps and CMA-ES searches over the design families (docs/design.md).

Every evaluation is one Dask task (`endless.evaluate_design` on one design), keyed and cached
by a hash of the design and the settings, so a sweep or a search that is stopped resumes
where it was; results are rows of a CSV file, written as they arrive. Without --scheduler a
LocalCluster on 127.0.0.1 runs the tasks; with it, any Dask cluster does.

    python -m endless.design search --family L332-sym --budget 240 -o out/L332-sym
    python -m endless.design sweep --family L322-sym --n 64 -o out/sweep --scheduler tcp://HOST:8786
    python -m endless.design confirm out/L332-sym --top 3        # the fine objective, the gap
"""

import argparse
import csv
import dataclasses
import hashlib
import json
import math
import os
import sys

import numpy as np

import endless

# bumped when the objective's code changes meaning, so that old cache rows are not reused
OBJECTIVE_VERSION = 2

COLUMNS = ["key", "family", "x", "cell", "yaw", "mass_kg", "f_min", "f_max", "interference",
           "margin_min", "critical_yaw", "objective", "workspace_m3", "free_m3", "overlap_m3", "best_margin_n",
           "best_at", "margins", "cpu_seconds"]


@dataclasses.dataclass(frozen=True)
class Settings:
    """What an evaluation depends on besides the design (part of the cache key)."""
    cell: float = 0.2          # grid cell [m] over the 4 x 4 x 3 m frame
    yaw: int = 24              # yaw:N, the full turn
    mass_kg: float = 0.0       # gravity wrench (0, 0, -9.81 mass) at the platform origin
    f_min: float = 1.0
    f_max: float = 10.0
    interference: bool = True  # the interference map of the whole turn (centre rule)
    critical_yaw: bool = True  # also the critical yaws (docs/design.md)
    margin_min: float = 0.0    # required best worst-case capacity margin [N]


def design_key(family, x, settings):
    """sha256 of the design and the settings (x rounded to 1e-12, as the CSV stores it)."""
    text = json.dumps({"v": OBJECTIVE_VERSION, "family": family,
                       "x": [float(f"{v:.12g}") for v in x],
                       "settings": dataclasses.asdict(settings)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def objective(score, settings):
    """What the search maximises: the interference-free full-turn volume [m^3] when the best
    worst-case margin reaches margin_min; otherwise the shortfall of that margin (<= 0, in
    units of 0.01 m^3 per N), so that empty designs still rank by how close they come."""
    if score["best_margin_n"] >= settings.margin_min and score["free_m3"] > 0:
        return score["free_m3"]
    return 0.01 * min(0.0, score["best_margin_n"] - settings.margin_min)


def evaluate(family, x, settings):
    """One evaluation: the row of the CSV (runs on a Dask worker, or here)."""
    robot = endless.design_robot(family, list(x), settings.f_min, settings.f_max,
                                 settings.mass_kg)
    s = endless.evaluate_design(robot, cell=settings.cell, yaw=settings.yaw,
                                interference=settings.interference,
                                critical_yaw=settings.critical_yaw)
    row = {"key": design_key(family, x, settings), "family": family,
           "x": " ".join(f"{v:.12g}" for v in x)}
    row.update({k: v for k, v in dataclasses.asdict(settings).items()})
    row.update({k: s[k] for k in ("workspace_m3", "free_m3", "overlap_m3", "best_margin_n",
                                  "margins", "cpu_seconds")})
    row["best_at"] = " ".join(f"{v:.6g}" for v in s["best_at"])
    row["objective"] = objective(s, settings)
    return row


class Cache:
    """The CSV of results, read at start and appended to (one flushed row per result)."""

    def __init__(self, path):
        self.path = path
        self.rows = {}
        if os.path.exists(path):
            with open(path, newline="") as f:
                for r in csv.DictReader(f):
                    self.rows[r["key"]] = r
        new = not os.path.exists(path) or os.path.getsize(path) == 0
        self.file = open(path, "a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=COLUMNS)
        if new:
            self.writer.writeheader()
            self.file.flush()

    def add(self, row):
        self.writer.writerow(row)
        self.file.flush()
        self.rows[row["key"]] = {k: str(v) for k, v in row.items()}

    def close(self):
        self.file.close()


def connect(scheduler=None, workers=1, threads=1):
    """A Client: of the cluster at `scheduler`, or of a LocalCluster on 127.0.0.1 (processes,
    loopback only, no dashboard)."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler)
    cluster = LocalCluster(n_workers=workers, threads_per_worker=threads, host="127.0.0.1",
                           dashboard_address=None, processes=True)
    return Client(cluster)


def run(client, designs, settings, cache, progress=True, on_submitted=None):
    """Evaluates (family, x) pairs as Dask tasks, the cached ones from the cache; returns
    the objectives in order. A task on a worker that dies is run again by the scheduler."""
    from tqdm import tqdm
    keys = [design_key(f, x, settings) for f, x in designs]
    todo = {}
    for (f, x), k in zip(designs, keys):
        if k not in cache.rows and k not in todo:
            todo[k] = client.submit(evaluate, f, list(map(float, x)), settings,
                                    key=f"design-{k}", pure=False, retries=3)
    if on_submitted is not None:
        on_submitted(todo)
    if todo:
        from dask.distributed import as_completed
        bar = tqdm(total=len(todo), disable=not progress, unit="design", file=sys.stderr,
                   leave=False)
        for fut in as_completed(list(todo.values())):
            cache.add(fut.result())
            bar.update(1)
        bar.close()
    return [float(cache.rows[k]["objective"]) for k in keys]


def sample(family, n, seed):
    """n designs of a family, uniform in its bounds (numpy's PCG64 with the seed)."""
    _, lo, hi, _ = endless.design_parameters(family)
    rng = np.random.default_rng(seed)
    lo, hi = np.array(lo), np.array(hi)
    return [(family, lo + rng.random(len(lo)) * (hi - lo)) for _ in range(n)]


def search(client, family, settings, cache, budget, popsize, seed, progress=True):
    """CMA-ES (the cma package) on the family's parameters scaled to [0, 1], bounded there,
    maximising the objective; every generation is one batch of Dask tasks. Returns
    (best x, best objective)."""
    import cma
    _, lo, hi, _ = endless.design_parameters(family)
    lo, hi = np.array(lo), np.array(hi)
    es = cma.CMAEvolutionStrategy(np.full(len(lo), 0.5), 0.3,
                                  {"bounds": [0, 1], "popsize": popsize, "seed": seed,
                                   "maxfevals": budget, "verbose": -9})
    best = (None, -math.inf)
    while not es.stop():
        zs = es.ask()
        xs = [lo + np.clip(z, 0, 1) * (hi - lo) for z in zs]
        js = run(client, [(family, x) for x in xs], settings, cache, progress)
        es.tell(zs, [-j for j in js])
        for x, j in zip(xs, js):
            if j > best[1]:
                best = (x, j)
        if progress:
            print(f"{family}: {es.countevals} evaluations, best {best[1]:.4f}", file=sys.stderr)
    return best


def _settings(args):
    return Settings(cell=args.cell, yaw=args.yaw, mass_kg=args.mass, f_min=args.fmin,
                    f_max=args.fmax, interference=not args.no_interference,
                    margin_min=args.margin_min, critical_yaw=not args.no_critical_yaw)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m endless.design", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("command", choices=["search", "sweep", "confirm"])
    p.add_argument("dir", nargs="?", help="confirm: the output directory of a search")
    p.add_argument("--family", action="append", help="family (repeatable; default: all)")
    p.add_argument("-o", "--out", help="output directory (results.csv, best-*.json)")
    p.add_argument("--scheduler", help="address of a Dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=int, default=1, help="LocalCluster workers (1)")
    p.add_argument("--budget", type=int, default=240, help="search: evaluations per family")
    p.add_argument("--popsize", type=int, default=12)
    p.add_argument("--n", type=int, default=32, help="sweep: designs per family")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--cell", type=float, default=0.2)
    p.add_argument("--yaw", type=int, default=24)
    p.add_argument("--mass", type=float, default=0.0)
    p.add_argument("--fmin", type=float, default=1.0)
    p.add_argument("--fmax", type=float, default=10.0)
    p.add_argument("--margin-min", type=float, default=0.0)
    p.add_argument("--no-interference", action="store_true")
    p.add_argument("--no-critical-yaw", action="store_true",
                   help="only the yaw:N samples (as endless workspace)")
    p.add_argument("--top", type=int, default=3, help="confirm: best designs per family")
    p.add_argument("--fine-cell", type=float, default=0.1)
    p.add_argument("--fine-yaw", type=int, default=360)
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    out = a.out or a.dir
    if not out:
        p.error("-o DIR is required")
    families = a.family or endless.design_families()
    for f in families:
        endless.design_parameters(f)  # InputError before any work
    os.makedirs(out, exist_ok=True)
    settings = _settings(a)
    client = connect(a.scheduler, a.workers)
    cache = Cache(os.path.join(out, "results.csv"))
    try:
        if a.command == "sweep":
            for f in families:
                run(client, sample(f, a.n, a.seed), settings, cache, not a.quiet)
        elif a.command == "search":
            for f in families:
                x, j = search(client, f, settings, cache, a.budget, a.popsize, a.seed,
                              not a.quiet)
                robot = endless.design_robot(f, list(x), a.fmin, a.fmax, a.mass)
                robot.save(os.path.join(out, f"best-{f}.json"))
                print(f"{f}: objective {j:.4f}, x = {' '.join(f'{v:.6g}' for v in x)}")
        else:
            confirm(client, cache, settings, a, families)
    finally:
        cache.close()
        client.close()
    return 0


def confirm(client, cache, coarse, a, families):
    """The top designs of each family again at the fine settings; prints coarse, fine and the
    gap (coarse - fine) of the interference-free volume, and appends the rows to the cache."""
    fine = dataclasses.replace(coarse, cell=a.fine_cell, yaw=a.fine_yaw)
    rows = [r for r in cache.rows.values()
            if float(r["cell"]) == coarse.cell and int(r["yaw"]) == coarse.yaw]
    for f in families:
        mine = sorted((r for r in rows if r["family"] == f), key=lambda r: -float(r["objective"]))
        top = mine[:a.top]
        designs = [(f, [float(v) for v in r["x"].split()]) for r in top]
        run(client, designs, fine, cache, not a.quiet)
        for r, (_, x) in zip(top, designs):
            fr = cache.rows[design_key(f, x, fine)]
            print(f"{f}: coarse {float(r['free_m3']):.3f} m^3 (margin "
                  f"{float(r['best_margin_n']):.3f} N), fine {float(fr['free_m3']):.3f} m^3 "
                  f"(W {float(fr['workspace_m3']):.3f}, W and I {float(fr['overlap_m3']):.3f}, "
                  f"margin {float(fr['best_margin_n']):.3f} N), gap "
                  f"{float(r['free_m3']) - float(fr['free_m3']):+.3f} m^3, x = {r['x']}")


if __name__ == "__main__":
    try:
        sys.exit(main())
    except endless.InputError as e:
        print(f"endless.design: {e}", file=sys.stderr)
        sys.exit(2)
