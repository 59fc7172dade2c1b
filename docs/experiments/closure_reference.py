"""Issue 17 round 8: after a closure, the scene-change detector compares with the frame
the closure matched (R1) instead of the node's first frame (docs/design.md, "After a
closure, compare with the frame it matched"). A monkeypatch of ``Mapper.add``; prints
JSON per seed: the map (closure recall, precision, nodes, mislabelled frames) and per
tour the percent right at ``hct localize``'s defaults and single frame, today and R1::

    PYTHONPATH=python python3 docs/experiments/closure_reference.py 0 1 2 3

Not part of the package: a record of the experiment.
"""
import json
import sys
from pathlib import Path

import hct
import hct.mapping as hm
from hct.eval import sequence as S
from hct.eval.common import Context
from hct.eval.datasets import demo
from hct.eval.loops import closure_recall_precision

_add, _step = hm.Mapper.add, hm.LoopCloser.step
R1 = {"on": False}


def step(self, code):
    self._last_hit = _step(self, code)
    return self._last_hit


def add(self, code):
    _add(self, code)
    hit = getattr(self.closer, "_last_hit", None) if self.closer is not None else None
    if R1["on"] and hit is not None:
        pos, n = hit.path[-1], len(self._history_node)
        self.scene.rejoin(self._codes[pos - n])  # demo maps: no base map, n == 0


hm.LoopCloser.step, hm.Mapper.add = step, add


def main(seeds):
    out = {}
    for seed in seeds:
        ctx = Context(data_dir=None, img_dir=Path(f"/tmp/hct-r8/img{seed}"), quick=False, seed=seed,
                      log=lambda *_: None)
        d = demo(ctx)
        for cand in ("today", "R1"):
            R1["on"] = cand == "R1"
            m = hct.build_map(d.mapping)
            R1["on"] = False
            rc = closure_recall_precision(m.assignment, [f.pose for f in d.mapping])
            out[f"s{seed} {cand} map"] = [round(rc["recall"], 3), round(rc["precision"], 3), len(m.nodes),
                                          sum(1 for a, f in zip(m.assignment, m.frames)
                                              if m.nodes[a].label != f.label)]
            for light in ("night", "night+spin", "day", "day+spin"):
                frames = d.frames(light)
                qs = S._labelled([f.image for f in frames], [f.label for f in frames], m.settings)
                case = S.Case(light, "polar", "polar", m, qs, S._by_label)
                out[f"s{seed} {cand} {light}"] = [round(100 * S.run_case(case, dict(filter="sequence"))["rate"], 1),
                                                  round(100 * S.run_case(case, dict(filter=None))["rate"], 1)]
        print(json.dumps({k: v for k, v in out.items() if k.startswith(f"s{seed} ")}), flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]])
