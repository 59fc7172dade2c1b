"""hct.eval.parallel and Context.shared: what several worker processes of one run share."""

import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

from hct.eval.common import Context
from hct.eval.parallel import SECTIONS, N_PROTOCOLS, tasks


def _shared_value(cache_dir, counter):
    """In a spawned process: ask for one shared value; its maker counts its calls in a file."""
    ctx = Context(data_dir=None, img_dir=cache_dir, quick=True, log=lambda m: None, cache_dir=cache_dir)

    def make():
        with open(counter, "a") as fh:
            fh.write("x")
        time.sleep(0.5)  # both processes ask while it is being made
        return np.arange(5) * 2

    return ctx.shared(("k", 1), make).tolist()


def test_shared_is_made_once_for_every_process(tmp_path):
    counter = tmp_path / "calls"
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        got = [f.result() for f in [pool.submit(_shared_value, tmp_path, counter) for _ in range(2)]]
    assert got == [[0, 2, 4, 6, 8]] * 2
    assert counter.read_text() == "x"


def test_shared_without_a_folder_is_a_memo(tmp_path):
    ctx = Context(data_dir=None, img_dir=tmp_path, quick=True, log=lambda m: None)
    calls = []
    assert ctx.shared("k", lambda: calls.append(1) or 7) == 7 == ctx.shared("k", lambda: calls.append(1) or 8)
    assert calls == [1] and not list(tmp_path.iterdir())


def test_tasks_cover_every_section_once():
    names = [n for n, _ in SECTIONS]
    t = tasks()
    assert len(t) == len(set(t))
    assert sorted(i for n, i in t if n == "recognition") == list(range(N_PROTOCOLS))
    # HMM needs every recognition protocol, so the caller runs it; every other section is a task
    assert {n for n, _ in t} == set(names) - {"HMM filter"}
