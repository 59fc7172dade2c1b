"""The paper's experiments, re-run by one command: ``hct eval`` or ``python -m hct.eval``.

:func:`run` renders the demo tours, reads the real data sets (Corridor, Pepper) from the
data folder, runs every experiment and writes ``results.md`` and its plots (``img/``)
into ``out_dir``. Every number in the report is computed in that run; nothing is typed
in by hand.

Experiments (one module each):

- :mod:`hct.eval.recognition` -- the paper's recognition protocol (map from one run,
  every frame of another run labelled with its best node, area-level correctness), on
  the demo tours (also with spins) and on Pepper, for the hull code and the census code
  of the camera type (polar / grid), next to trivial baselines;
- :mod:`hct.eval.hmm` -- the HMM sequence filter re-run on those scores over a grid of
  its parameters (why the defaults hurt, which parameters help);
- :mod:`hct.eval.sequence` -- sequence localisation by sequence length against single
  frames and the HMM (demo, Pepper, Corridor, Nordland), a SeqSLAM baseline, the
  calibration of ``confidence`` and "known place" precision-recall;
- :mod:`hct.eval.retrieval` -- frame retrieval on Corridor (recall@K, PR-AUC);
- :mod:`hct.eval.tsunami` -- TSUNAMI panoramas under a random heading (R@1, R@5, AUC);
- :mod:`hct.eval.nordland` -- Nordland winter against summer, single frames (R@1, R@5,
  PR-AUC), next to SeqSLAM's patch-normalised SAD;
- :mod:`hct.eval.defaults` -- the census defaults chosen across the dev sets
  (:mod:`hct.eval.devsets`) by the rule of docs/design.md, with the per-set tables;
- :mod:`hct.eval.storage` -- Table I analogue (bytes per node / frame);
- :mod:`hct.eval.loops` -- loop closure while mapping, maps that grow, known place or
  new place (issue 17);
- :mod:`hct.eval.conditions` -- Table II analogue (similarity distributions, same
  place under changed conditions vs different places);
- :mod:`hct.eval.scene_change` -- scene-change detection against known transitions;
- :mod:`hct.eval.map_threshold` -- the grid kind's scene-change threshold, by its rule;
- :mod:`hct.eval.baselines` -- pHash and descriptor ratio-test matching;
- :mod:`hct.eval.recommend` -- defaults chosen from the measurements;
- :mod:`hct.eval.metrics` -- the metric functions (unit-tested).

The sections run on worker processes (:mod:`hct.eval.parallel`, ``jobs=2``); the numbers do
not depend on it (:mod:`hct.eval.compare` diffs two reports without their timings).
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import sys
import time
from pathlib import Path

__all__ = ["run", "main", "default_out_dir"]


def default_out_dir() -> Path:
    """``docs/`` of the source checkout when running from one, else ``./hct-eval``."""
    from .datasets import checkout_root

    root = checkout_root()
    if root is not None and (root / "docs").is_dir():
        return root / "docs"
    return Path.cwd() / "hct-eval"


def run(out_dir=None, data_dir=None, quick: bool = False, *, progress: bool = True, seed: int = 0,
        command: str | None = None, jobs: int = 2) -> None:
    """Run all experiments and write ``out_dir/results.md`` and ``out_dir/img/*.png``.

    Parameters
    ----------
    out_dir : path, optional
        Where to write (default: the checkout's ``docs/``, else ``./hct-eval``).
    data_dir : path, optional
        The real data folder (``corridor/``, ``pepper/``...). Default ``$HCT_DATA_DIR``,
        else ``../shared/data`` next to the checkout. Sections whose data is missing
        say so and are skipped.
    quick : bool
        A much smaller run (fewer frames and variants, < 2 minutes) for tests.
    progress : bool
        Log each step to stderr.
    seed : int
        Seed of the demo tours and of the random baselines.
    jobs : int
        Worker processes (:mod:`hct.eval.parallel`); 1 runs every section in this process.
        The numbers do not depend on it.
    """
    import shutil
    import tempfile

    import hct

    from . import recognition, recommend, report
    from .common import Context
    from .datasets import default_data_dir
    from .parallel import N_PROTOCOLS, SECTIONS, run_tasks

    t0 = time.perf_counter()
    t0_epoch = time.time()
    c0 = time.process_time()
    started = _dt.datetime.now().astimezone()
    out = Path(out_dir) if out_dir is not None else default_out_dir()
    img = out / "img"
    img.mkdir(parents=True, exist_ok=True)
    data = Path(data_dir) if data_dir is not None else default_data_dir()

    def log(msg: str) -> None:
        if progress:
            print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", file=sys.stderr, flush=True)

    ctx = Context(data_dir=data, img_dir=img, quick=quick, log=log, seed=seed)
    cpu: dict[str, float] = {}
    results = {}
    worker_cpu = 0.0
    if jobs > 1:
        cache = Path(tempfile.mkdtemp(prefix=".hct-eval-cache-", dir=out))
        try:
            done = run_tasks(dict(data_dir=data, img_dir=img, quick=quick, seed=seed, cache_dir=cache),
                             jobs=jobs, t0=t0_epoch, progress=progress)
        finally:
            shutil.rmtree(cache, ignore_errors=True)
        for (name, index), (res, w, c) in done.items():
            ctx.timings[name] = ctx.timings.get(name, 0.0) + w
            cpu[name] = cpu.get(name, 0.0) + c
            worker_cpu += c
            if index is None:
                results[name] = res
        parts = [done[("recognition", i)][0] for i in range(N_PROTOCOLS)]
        if parts[0] is not None and parts[0]["count"] > N_PROTOCOLS:
            raise RuntimeError(f"recognition has {parts[0]['count']} protocols; raise parallel.N_PROTOCOLS")
        t, c = time.perf_counter(), time.process_time()
        results["recognition"] = recognition.run(ctx, parts)  # assembles, fills the HMM study's cases
        ctx.timings["recognition"] += time.perf_counter() - t
        cpu["recognition"] += time.process_time() - c
    import importlib

    sections = []
    for name, mod_name in SECTIONS:
        if name not in results:
            log(f"experiment: {name}")
            t, c = time.perf_counter(), time.process_time()
            results[name] = importlib.import_module(f"hct.eval.{mod_name}").run(ctx)
            ctx.timings[name] = time.perf_counter() - t
            cpu[name] = time.process_time() - c
            log(f"experiment: {name} done in {ctx.timings[name]:.1f} s")
        sections.append(results[name])
    ctx.timings = {name: ctx.timings[name] for name, _ in SECTIONS}  # report order
    rec = recommend.run(ctx, sections)
    sections.insert(0, rec)
    elapsed = time.perf_counter() - t0
    # this process, plus the workers' (user + system, every thread)
    cpu_total = time.process_time() - c0 + worker_cpu

    if command is None and Path(sys.argv[0]).name == "hct":
        command = " ".join(["hct"] + sys.argv[1:])
    cmd = command or ("python -m hct.eval" + (" --quick" if quick else ""))
    from .._datadir import portable

    # No folder of the machine it ran on in the generated text.
    cmd = " ".join(portable(a) if a.startswith("/") else a for a in cmd.split(" "))
    import cv2
    import numpy as np

    timing = ", ".join(f"{k} {v:.0f} s (CPU {cpu[k]:.0f} s)" for k, v in ctx.timings.items())
    preamble = f"""
Generated by `{cmd}` (`hct.eval.run(quick={quick})`) on {started.strftime('%Y-%m-%d %H:%M %Z')};
hct {hct.__version__}, Python {platform.python_version()}, OpenCV {cv2.__version__}, NumPy {np.__version__},
{os.cpu_count()} CPU core(s) ({platform.machine()}). Total runtime **{elapsed:.0f} s** ({timing};
{jobs} worker process(es); CPU time of the sections {cpu_total:.0f} s).
Data folder: `{portable(data) if data is not None else 'not found'}`. {"**Quick run**: subsets only; the numbers are not the full evaluation." if quick else ""}

Every number below is computed by that command in that run (the text around the tables
is generated from the same values). Re-run it to reproduce; the demo tours are rendered
from seed {seed}, and the random baselines use the same seed.
"""
    report.write_report(out / "results.md", "Results", preamble, sections)
    log(f"wrote {out / 'results.md'} in {elapsed:.0f} s")


def main(argv=None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m hct.eval", description=__doc__.split("\n\n")[0])
    p.add_argument("-o", "--out", default=None, help="output folder (default: docs/ of the checkout)")
    p.add_argument("--data", "--data-dir", dest="data", default=None,
                   help="real data folder (default: $HCT_DATA_DIR or ../shared/data)")
    p.add_argument("--quick", action="store_true", help="small run (< 2 min)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default: 2; 1 = no workers)")
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    cmd = "python -m hct.eval" + ("" if argv is None else "") + " ".join([""] + (sys.argv[1:] if argv is None else list(argv)))
    run(out_dir=a.out, data_dir=a.data, quick=a.quick, progress=not a.quiet, seed=a.seed, command=cmd.strip(),
        jobs=a.jobs)
    return 0
