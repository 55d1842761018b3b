"""A model file that is not compiled into the module, run through
``fj.Model.load``, against the same model compiled in; and how much slower
the interpreted law is.

``python examples/python/load_model.py [MODEL]`` (default ``panda``) copies
``models/MODEL.toml`` under another name to a temporary folder, loads the
copy (its law and arm evaluated from fj's expression graph), then

* steps it and the compiled MODEL from the same 100 seeded random states
  and prints the largest torque difference relative to the torque;
* times ``Controller.step`` of both (the median of 2000 steps) and
  ``fj.simulate`` of both (rate 1 kHz, 2 s), and prints the ratios.

The timings are this machine's, one run: a figure to read, not a test.
The file is also the typed usage example CI checks with ``mypy --strict``
against the wheel's stubs.
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import sys
import tempfile
import time

import numpy as np
import numpy.typing as npt

import fj

REPO = pathlib.Path(__file__).resolve().parents[2]


def copy_of(model: str, folder: pathlib.Path) -> pathlib.Path:
    """models/<model>.toml as folder/my_<model>.toml, renamed inside."""
    text = (REPO / "models" / f"{model}.toml").read_text()
    path = folder / f"my_{model}.toml"
    path.write_text(text.replace(f'name = "{model}"', f'name = "my_{model}"', 1))
    return path


def random_states(
    c: fj.Controller, count: int, seed: int
) -> list[tuple[float, npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
    """(t, q1, x1) within the position limits (±π without), x1 near q1."""
    rng = np.random.default_rng(seed)
    limits = c.position_limits
    lower, upper = limits if limits is not None else (np.full(c.n, -np.pi), np.full(c.n, np.pi))
    states = []
    for _ in range(count):
        q1 = rng.uniform(lower, upper)
        states.append((float(rng.uniform(0.0, c.scenario["duration"])), q1, q1 + rng.normal(0.0, 0.02, c.n)))
    return states


def largest_difference(a: fj.Controller, b: fj.Controller, count: int = 100) -> float:
    """max over `count` random states of |u_a − u_b| / max(1, |u_a|)."""
    a.torque_limits = None
    b.torque_limits = None
    worst = 0.0
    for t, q1, x1 in random_states(a, count, seed=26):
        for c in (a, b):
            c.reset(q1, x1, t=t)
        ua, ub = a.step(1e-3, q1, x1), b.step(1e-3, q1, x1)
        worst = max(worst, float(np.abs(ua - ub).max()) / max(1.0, float(np.abs(ua).max())))
    return worst


def step_time(c: fj.Controller, steps: int = 2000) -> float:
    """The median wall time of one `step` (s), from the scenario's start."""
    s = c.scenario
    c.reset(s["q1"], s["x1"])
    q1, x1 = np.asarray(s["q1"]), np.asarray(s["x1"])
    times = []
    for _ in range(steps):
        t0 = time.perf_counter()
        c.step(1e-3, q1, x1)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def simulate_time(model: str | fj.Model, duration: float) -> float:
    """The wall time of one sampled run at 1 kHz (s)."""
    t0 = time.perf_counter()
    fj.simulate(model, rate=1000.0, duration=duration)
    return time.perf_counter() - t0


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("model", nargs="?", default="panda", choices=fj.models())
    parser.add_argument("--duration", type=float, default=2.0, help="fj.simulate's run, s")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        loaded = fj.Model.load(copy_of(args.model, pathlib.Path(folder)))
    compiled = fj.Model(args.model)
    print(f"{loaded!r}: {loaded.n} joints, interpreted = {loaded.interpreted}")
    d = largest_difference(fj.Controller(compiled), fj.Controller(loaded))
    print(f"largest torque difference at 100 random states: {d:.3e} (relative)")
    ts, ti = step_time(fj.Controller(compiled)), step_time(fj.Controller(loaded))
    print(f"Controller.step: compiled {ts * 1e6:.2f} µs, interpreted {ti * 1e6:.2f} µs ({ti / ts:.1f}x)")
    ss, si = simulate_time(compiled, args.duration), simulate_time(loaded, args.duration)
    print(
        f"fj.simulate at 1 kHz for {args.duration} s: compiled {ss:.3f} s, "
        f"interpreted {si:.3f} s ({si / ss:.1f}x)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
