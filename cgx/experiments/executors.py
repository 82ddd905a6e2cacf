"""Where runs execute: in this process, a local process pool, or Slurm (job arrays) via submitit.

Why all three share one worker function (:func:`run_one`) taking a JSON-able spec and the store
path: the store file is the only channel back (progress, metrics, episodes, status), so the
parent process never needs the worker's memory, and the same code runs in a pool process, a Slurm
array task on a shared file system, or submitit's local/debug executors (used by the tests).

Threads: on C cores with J parallel runs each run gets ``min(profile threads, max(1, C // J))``
torch threads and MuJoCo threads (set in the worker's environment before torch is imported, and
in its config so the env's rollout uses that many), so J runs never oversubscribe the machine.
"""

from __future__ import annotations

import copy
import multiprocessing as mp
import os
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Callable, Iterable

from cgx.errors import CgxError
from cgx.experiments import stop as stop_flag
from cgx.experiments.identity import RunSpec
from cgx.experiments.lock import RunBusy, run_lock
from cgx.experiments.stop import TimeLimitReached

EXECUTORS = ("local", "slurm", "submitit-local", "submitit-debug")


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def threads_per_run(jobs: int, cores: int | None = None) -> int:
    return max(1, (cores or available_cores()) // max(1, jobs))


def auto_jobs(specs: list[RunSpec], cores: int | None = None) -> int:
    """How many runs to train at once when --jobs is not given: as many as fit on the cores at
    each run's own profile thread count (so every run gets the threads its profile asks for, and
    its numbers do not depend on how many others run beside it), at most the runs to do.

    Why not one run at a time with every core: a run's second thread buys little on 2 cores. Two
    1-thread box runs side by side took 1.66-1.80 s an update each, one 2-thread run alone 1.49 s,
    so the pair finished (evaluations included) in 39.8 min against 33.0 min for the one run: 1.66x
    the runs an hour; a second pair took 47.7 min, 1.38x (reports/tuning.md). Why the
    thread count is the profile's and not "all the cores when a run is alone": a run's last bits
    depend on it, so a run must not change it between its start and a resume.
    """
    if not specs:
        return 1
    want = max(max(1, int(p.torch_threads), int(p.sim_threads)) for p in (s.config().profiles[s.profile] for s in specs))
    return max(1, min(len(specs), (cores or available_cores()) // want))


def cap_threads(spec: RunSpec, limit: int) -> RunSpec:
    """A copy of ``spec`` whose profile uses at most ``limit`` torch and MuJoCo threads."""
    spec = copy.deepcopy(spec)
    prof = spec.raw.setdefault("profiles", {}).setdefault(spec.profile, {})
    parsed = spec.config().profiles[spec.profile]  # the copy's own
    for key in ("torch_threads", "sim_threads"):
        prof[key] = max(1, min(int(prof.get(key, getattr(parsed, key))), limit))
        setattr(parsed, key, prof[key])  # the raw tree and its parsed config stay one
    return spec


def _set_thread_env(threads: int) -> None:
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(threads)


def run_one(spec_json: dict, db_path: str, no_eval: bool = False, eval_kwargs: dict | None = None,
            deadline: float | None = None) -> dict:
    """Train (resuming) and evaluate one run; mark it finished or failed in the store.

    Never raises for a run's own failure (the error is stored and returned), so one bad run does
    not stop a sweep. Returns {"key", "run_id", "status", "error", ...}. ``deadline``
    (``time.time()`` seconds, ``cgx run --time-limit``): a run not started by then is left as it is
    (status "not started"), and one training past it checkpoints and stops (status "stopped"; the
    store row stays running, shown as interrupted, to resume); an evaluation already begun finishes.
    A SIGTERM (:mod:`cgx.experiments.stop`) acts as a deadline that has just passed. The result's
    ``stopped_by`` says which ("time limit" or "SIGTERM") for a stopped or not-started run.
    """
    spec = RunSpec.from_json(spec_json)
    prof = spec.raw.get("profiles", {}).get(spec.profile, {})
    if "torch_threads" in prof:
        _set_thread_env(int(prof["torch_threads"]))
    # Here, not at the top: the thread counts must be in the environment before torch (train) and
    # numpy (the store's pandas) are imported; a spawned pool process imports this module first.
    from cgx.store import Store
    out: dict[str, Any] = {"key": spec.key, "run_id": spec.run_id, "status": "failed", "error": None}
    if stop_flag.requested():
        return out | {"status": "not started", "stopped_by": "SIGTERM",
                      "error": "a SIGTERM stopped the sweep before it started"}
    if deadline is not None and time.time() >= deadline:
        return out | {"status": "not started", "stopped_by": "time limit",
                      "error": "the time limit passed before it started"}
    try:
        with run_lock(spec.run_dir):  # training, evaluation and the final status: one process at a time
            from cgx.experiments.train import train  # torch: after the lock, so a busy run is seen at once

            result = train(spec, db_path, lock=False, deadline=deadline)
            out.update(result)
            if not no_eval:
                from cgx.experiments.evaluate import evaluate_run

                kwargs = dict(eval_kwargs or {}) | {"config": spec.config()}  # the config the run trained with
                with Store(db_path) as store:
                    ev = evaluate_run(store, store.get_run(spec.run_id), **kwargs)
                    out["eval"] = ev
                    if spec.raw.get("evaluation", {}).get("also_stochastic") and ev["deterministic"]:
                        kwargs["deterministic"] = False
                        out["eval_stochastic"] = evaluate_run(store, store.get_run(spec.run_id), **kwargs)
            with Store(db_path) as store:
                store.finish_run(spec.run_id)
        out["status"] = "finished"
    except RunBusy as err:
        out.update(status="busy", error=str(err))
    except TimeLimitReached as err:
        with Store(db_path) as store:
            store.set_run_fields(spec.run_id, error=str(err))  # status stays running: interrupted
        out.update(status="stopped", stopped_by=err.by, error=str(err))
    except KeyboardInterrupt:
        _mark_failed(db_path, spec.run_id, "interrupted (KeyboardInterrupt); re-run to resume")
        raise
    except Exception as err:  # noqa: BLE001 - stored and reported per run
        msg = str(err) if isinstance(err, CgxError) else f"{type(err).__name__}: {err}"
        detail = traceback.format_exc()
        try:
            log = Path(spec.run_dir) / "train.log"
            with open(log, "a") as f:
                f.write(detail)
        except OSError:
            pass
        _mark_failed(db_path, spec.run_id, msg)
        out["error"] = msg
    return out


def _mark_failed(db_path: str, run_id: int | None, msg: str) -> None:
    from cgx.store import Store  # after the thread counts (see run_one)

    if run_id is None:
        return
    with Store(db_path) as store:
        store.fail_run(run_id, msg)


def _worker_init(threads: int, stop_event: Any = None) -> None:
    _set_thread_env(threads)
    if stop_event is not None:
        stop_flag.install_in_worker(stop_event)


def execute(specs: list[RunSpec], db_path: str | Path, *, executor: str = "local", jobs: int = 1,
            no_eval: bool = False, eval_kwargs: dict | None = None, folder: str | Path | None = None,
            slurm: dict | None = None, poll: Callable[[], None] | None = None,
            poll_interval: float = 0.5, deadline: float | None = None) -> list[dict]:
    """Run every spec; ``poll`` is called regularly while runs progress (the progress display).

    ``executor``: ``local`` (in this process when jobs == 1, else a spawn process pool of J
    workers), ``slurm`` (submitit Slurm job array, at most J tasks at once), ``submitit-local`` /
    ``submitit-debug`` (submitit's LocalExecutor / DebugExecutor: the same submission path on
    one machine, for tests).
    """
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r} (known: {', '.join(EXECUTORS)})")
    db_path = str(db_path)
    jobs = max(1, int(jobs))
    if executor == "slurm":  # each array task has its own allocation
        limit = max(1, int((slurm or {}).get("cpus_per_task") or 1))
    elif executor == "submitit-local":  # submitit's LocalExecutor starts every task at once
        limit = threads_per_run(len(specs))
    else:
        limit = threads_per_run(min(jobs, max(1, len(specs))))
    specs = [cap_threads(s, limit) for s in specs]
    payloads = [s.to_json() for s in specs]
    if not payloads:
        return []
    if executor == "local" and jobs == 1:
        return _run_inline(payloads, db_path, no_eval, eval_kwargs, poll, poll_interval, deadline)
    if executor == "local":
        return _run_pool(payloads, db_path, jobs, limit, no_eval, eval_kwargs, poll, poll_interval,
                         deadline=deadline)
    return _run_submitit(payloads, db_path, executor, jobs, no_eval, eval_kwargs, folder, slurm or {},
                         poll, poll_interval, deadline)


def _run_inline(payloads, db_path, no_eval, eval_kwargs, poll, poll_interval, deadline=None) -> list[dict]:
    stop = threading.Event()

    def ticker():
        while not stop.wait(poll_interval):
            try:
                poll()
            except Exception:  # noqa: BLE001 - a display glitch must not stop training
                pass

    thread = None
    if poll:
        thread = threading.Thread(target=ticker, daemon=True)
        thread.start()
    try:
        with stop_flag.stop_on_sigterm():
            results = [run_one(p, db_path, no_eval, eval_kwargs, deadline) for p in payloads]
    finally:
        stop.set()
        if thread:
            thread.join()
    if poll:
        poll()
    return results


def _run_pool(payloads, db_path, jobs, threads, no_eval, eval_kwargs, poll, poll_interval,
              worker: Callable[..., dict] | None = None, deadline: float | None = None) -> list[dict]:
    """The local executor with J > 1: a spawn process pool; ``worker`` (default :func:`run_one`)
    is a parameter for the tests."""
    results: list[dict] = []
    ctx = mp.get_context("spawn")  # a clean interpreter: no forked torch thread pools or locks
    stop_event = ctx.Event()  # SIGTERM to this process sets it; the workers' runs stop at their next update
    with stop_flag.stop_on_sigterm(stop_event), ProcessPoolExecutor(
            max_workers=min(jobs, len(payloads)), mp_context=ctx, initializer=_worker_init,
            initargs=(threads, stop_event)) as pool:
        of = {pool.submit(worker or run_one, p, db_path, no_eval, eval_kwargs, deadline): p for p in payloads}
        pending = set(of)
        while pending:
            done, pending = wait(pending, timeout=poll_interval, return_when=FIRST_COMPLETED)
            for fut in done:
                try:
                    results.append(fut.result())
                except BrokenProcessPool as err:
                    # a worker died (killed, out of memory): run_one could not store the failure,
                    # and the pool fails every run it had not finished; each is marked failed here
                    # and resumes from its checkpoint when the sweep is run again
                    spec = RunSpec.from_json(of[fut])
                    msg = f"worker process died ({err or 'BrokenProcessPool'}); re-run to resume"
                    _mark_failed(db_path, spec.run_id, msg)
                    results.append({"key": spec.key, "run_id": spec.run_id, "status": "failed", "error": msg})
            if poll:
                poll()
    return results


def _run_submitit(payloads, db_path, executor, jobs, no_eval, eval_kwargs, folder, slurm, poll,
                  poll_interval, deadline=None) -> list[dict]:
    import submitit  # an optional dependency (Slurm); only this executor needs it

    folder = Path(folder or "runs/.submitit")
    folder.mkdir(parents=True, exist_ok=True)
    if executor == "submitit-debug":
        ex = submitit.DebugExecutor(folder=str(folder))
    elif executor == "submitit-local":
        ex = submitit.LocalExecutor(folder=str(folder))
        ex.update_parameters(timeout_min=int(slurm.get("timeout_min", 24 * 60)))
    else:
        ex = submitit.AutoExecutor(folder=str(folder), cluster="slurm")
        params: dict[str, Any] = {
            "timeout_min": int(slurm.get("timeout_min", 24 * 60)),
            "cpus_per_task": int(slurm.get("cpus_per_task", 2)),
            "slurm_array_parallelism": jobs,
            "name": "cgx-run",
        }
        if slurm.get("partition"):
            params["slurm_partition"] = slurm["partition"]
        ex.update_parameters(**params)
    n = len(payloads)
    job_list = ex.map_array(run_one, payloads, [db_path] * n, [no_eval] * n, [eval_kwargs] * n, [deadline] * n)
    if executor == "submitit-debug":  # runs in this process when the result is asked for
        return [j.result() for j in job_list]
    results: list[dict | None] = [None] * n
    while any(r is None for r in results):
        for i, job in enumerate(job_list):
            if results[i] is None and job.done():
                try:
                    results[i] = job.result()
                except Exception as err:  # noqa: BLE001 - the job itself died (timeout, node failure)
                    results[i] = {"key": RunSpec.from_json(payloads[i]).key, "status": "failed",
                                  "run_id": payloads[i].get("run_id"), "error": f"submitit job failed: {err}"}
        if poll:
            poll()
        time.sleep(poll_interval)
    return [r for r in results if r is not None]
