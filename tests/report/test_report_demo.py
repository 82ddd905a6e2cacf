"""`cgx demo` end to end (slow): assets, smoke training of every method x 2 seeds, evaluation,
fig5 and the table in under 10 minutes; then the goals and stats reports on the demo's store."""

import os
import subprocess
import sys
import time

import pandas as pd
import pytest


@pytest.mark.slow
def test_demo_end_to_end(tmp_path):
    out = tmp_path / "demo"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "cgx", "demo", "--out", str(out)], env=env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=900)
    seconds = time.perf_counter() - t0
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    assert seconds < 600, f"demo took {seconds:.0f} s"
    print(f"cgx demo: {seconds:.1f} s")
    assert "not the paper's result" in res.stdout and "cgx run --method mc+ws --seeds 5" in res.stdout
    for f in ["fig5.png", "fig5.pdf", "fig5.csv", "table.csv", "table.md", "table.tex", "table.png"]:
        assert (out / "reports" / f).exists(), f
    fig5 = pd.read_csv(out / "reports" / "fig5.csv", keep_default_na=False)
    assert list(dict.fromkeys(fig5["label"])) == ["PPO", "PPO+WS", "MC", "MC+WS", "MC+WS (no exp.)"]
    assert (fig5["n_seeds"] == 2).all() and (fig5["profile"] == "smoke").all()
    assert (fig5.groupby("label")["mean"].sum().round(9) == 1.0).all()
    # the demo's store feeds the other reports too
    db = out / "results.sqlite"
    for name, extra in [("stats", ["--reps", "1000"]), ("goals", ["--goals", "3"]), ("curves", [])]:
        res = subprocess.run([sys.executable, "-m", "cgx", "report", name, "--db", str(db), "--out",
                              str(tmp_path / "more"), *extra], env=env, cwd=tmp_path, capture_output=True, text=True,
                             timeout=600)
        assert res.returncode == 0, name + ": " + res.stderr[-3000:]
        assert (tmp_path / "more" / f"{name}.png").exists()
