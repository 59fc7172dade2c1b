"""Running the experiments of ``hct eval`` in worker processes.

Each task (one section, or one protocol of the recognition section) runs in one of
``jobs`` worker processes started with 'spawn' (the Rust core and OpenCV run threads,
which do not survive a fork). A worker keeps its context between tasks, so what one task
memoised is there for the next task of that worker; what is costly and used by several
sections (the demo tours, every keypoint set) is computed once per run for all workers
through ``Context.shared``. The tasks return plain data; the caller assembles the report
in its fixed order, so which worker ran what changes no number."""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

__all__ = ["SECTIONS", "tasks", "run_tasks"]

#: Report order: (name, module in hct.eval).
SECTIONS = (("recognition", "recognition"), ("HMM filter", "hmm"), ("sequence", "sequence"),
            ("retrieval", "retrieval"), ("scene change", "scene_change"), ("grid threshold", "map_threshold"), ("conditions", "conditions"),
            ("TSUNAMI", "tsunami"), ("Nordland", "nordland"), ("defaults", "defaults"), ("storage", "storage"),
            ("loop closure", "loops"))

#: Recognition protocols (hct.eval.recognition.protocols): four demo tests, two on Pepper.
N_PROTOCOLS = 6


def tasks() -> list[tuple[str, int | None]]:
    """(section, protocol index or None), longest first as measured (docs/design.md), so that
    the last task to finish is a short one. HMM runs after recognition, in the caller.
    The first two are recognition on the demo and TSUNAMI (no demo), so the second worker
    has work while the first renders the demo tours."""
    rec = [("recognition", i) for i in range(N_PROTOCOLS)]
    order = [rec[0], ("TSUNAMI", None), rec[1], rec[4], rec[5], ("defaults", None), rec[2], rec[3],
             ("conditions", None), ("storage", None), ("sequence", None), ("loop closure", None),
             ("Nordland", None), ("grid threshold", None), ("retrieval", None), ("scene change", None)]
    return order


_CTX = None
_T0 = 0.0
_LABEL = [""]


def _init(kwargs: dict, t0: float, progress: bool) -> None:
    global _CTX, _T0
    from .common import Context

    _T0 = t0

    def log(msg: str) -> None:
        if progress:
            print(f"[{time.time() - _T0:7.1f} s] [{_LABEL[0]}] {msg}", file=sys.stderr, flush=True)

    _CTX = Context(log=log, **kwargs)


def _run_task(task):
    import importlib

    name, index = task
    _LABEL[0] = name if index is None else f"{name} {index}"
    mod = importlib.import_module(f"hct.eval.{dict(SECTIONS)[name]}")
    w, c = time.perf_counter(), time.process_time()
    _CTX.log("start")
    out = mod.measure(_CTX, index) if index is not None else mod.run(_CTX)
    w, c = time.perf_counter() - w, time.process_time() - c
    _CTX.log(f"done in {w:.1f} s (CPU {c:.1f} s)")
    return task, out, w, c


def run_tasks(kwargs: dict, *, jobs: int, t0: float, progress: bool) -> dict:
    """Run every task of :func:`tasks` on ``jobs`` spawned workers; ``{task: (result,
    wall seconds, CPU seconds of its process)}``. ``kwargs``: the workers' Context."""
    out = {}
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"), initializer=_init,
                             initargs=(kwargs, t0, progress)) as pool:
        futures = [pool.submit(_run_task, t) for t in tasks()]
        try:
            for f in futures:
                task, res, w, c = f.result()
                out[task] = (res, w, c)
        except BaseException:  # a failed task (or Ctrl-C): do not run the queued ones first
            for f in futures:
                f.cancel()
            raise
    return out
