"""``cgx demo``: the whole pipeline, small, in minutes: assets -> training -> evaluation -> fig5 + table.

Why it runs the real commands (``cgx assets build``, ``cgx run``, ``cgx report``) as child
processes rather than calling their functions: the user sees exactly the commands that make the
full experiment, each printed before it runs, and every stage reads what the previous one wrote
(files and the store), as the real workflow does. Everything goes under one folder (default
``./cgx-demo/``): ``assets/``, ``runs/``, ``results.sqlite``, ``reports/``.

The demo uses the ``smoke`` profile: a few updates of a tiny network. Its numbers show that the
pipeline works end to end; they are not the paper's result (that needs ``cgx run`` with the
``cpu`` or ``paper`` profile).
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

from cgx.errors import CgxError

METHODS = ("ppo", "ppo+ws", "mc", "mc+ws", "mc+ws-noexp")
TASK = "box_push"
PROFILE = "smoke"
SEEDS = 2
BOXES = 2

NOTICE = ("Smoke-profile numbers (a few updates of a tiny network) show that the pipeline works; "
          "they are not the paper's result.")
REAL_COMMANDS = (
    "cgx assets build                      # every asset set: boxes, chairs, IKEA-style, dishwasher",
    "cgx run --method mc+ws --seeds 5      # train + evaluate (profile cpu; --profile paper on a GPU cluster)",
    "cgx report fig5                       # the paper's Fig. 5 from results.sqlite (also: table, curves, stats)",
)


def demo_overrides(out: Path) -> list[str]:
    """The ``--set`` overrides that keep the demo inside ``out`` and small."""
    return [f"assets.out={out / 'assets'}", f"assets.sets.boxes.count={BOXES}", f"paths.runs={out / 'runs'}",
            f"paths.db={out / 'results.sqlite'}", f"paths.reports={out / 'reports'}"]


def stages(out: Path, config: Path | None = None, overrides: list[str] | None = None, jobs: int = 1) -> list[tuple[str, list[str]]]:
    """(name, cgx arguments) of each stage, in order."""
    glob: list[str] = []
    if config is not None:
        glob += ["--config", str(config)]
    for o in list(overrides or []) + demo_overrides(out):
        glob += ["--set", o]
    db, reports = out / "results.sqlite", out / "reports"
    methods = [a for m in METHODS for a in ("--method", m)]
    return [
        ("assets", glob + ["assets", "build", "--only", "boxes"]),
        ("train + evaluate", glob + ["run", "--task", TASK, *methods, "--seeds", str(SEEDS), "--profile", PROFILE,
                                     "--jobs", str(jobs)]),
        ("fig5", glob + ["report", "fig5", "--db", str(db), "--out", str(reports), "--profile", PROFILE]),
        ("table", glob + ["report", "table", "--db", str(db), "--out", str(reports), "--profile", PROFILE]),
    ]


def run_demo(out: Path, config: Path | None = None, overrides: list[str] | None = None, jobs: int = 1,
             echo: Callable[[str], None] = print) -> dict:
    """Run every stage; returns {"seconds": {stage: s}, "total": s, "reports": folder}."""
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    seconds: dict[str, float] = {}
    t_all = time.perf_counter()
    for name, args in stages(out, config, overrides, jobs):
        shown = "cgx " + " ".join(shlex.quote(a) for a in args)
        echo(f"$ {shown}")
        t0 = time.perf_counter()
        res = subprocess.run([sys.executable, "-m", "cgx", *args], env=env)
        seconds[name] = time.perf_counter() - t0
        if res.returncode != 0:
            raise CgxError(f"demo stage '{name}' failed (exit {res.returncode}); the command was: {shown}")
    total = time.perf_counter() - t_all
    return {"seconds": seconds, "total": total, "reports": out / "reports", "out": out}
