"""The census defaults chosen across data sets (issue 16) on real data: the default grid
code on Corridor (viewpoint) and on a subset of the Nordland dev slice (season) stays
above stated floors, and beats the default it replaced on both. Needs the real data
(tests/realdata.py; see each set's PROVENANCE.txt)."""

from __future__ import annotations

import numpy as np
from realdata import DATA, needs

import hct
from hct.eval import metrics as M
from hct.eval.datasets import load_corridor, load_nordland
from hct.eval.nordland import OLD_GRID


def _r_at(db, queries, positives, opts, ks=(1, 5)):
    d = [hct.encode_image(im, kind="grid", **opts) for im in db]
    q = [hct.encode_image(im, kind="grid", **opts) for im in queries]
    ids, dist = hct.Index(d).search_batch(q, k=len(d))
    S = np.empty((len(q), len(d)))
    np.put_along_axis(S, np.asarray(ids), -np.asarray(dist, float), axis=1)
    return [M.recall_at_k(S, positives, k) for k in ks]


@needs("corridor", "query")
def test_corridor_default_grid_above_floor():
    c = load_corridor(DATA)
    args = ([i.image for i in c.refs], [i.image for i in c.queries], c.positives)
    r1, r5 = _r_at(*args, {})
    old1, _ = _r_at(*args, OLD_GRID)
    # measured 0.631 / 0.973 (docs/design.md); the targets are 0.62 / 0.90
    assert r1 >= 0.60 and r5 >= 0.90, (r1, r5)
    assert r1 > old1, (r1, old1)


@needs("nordland", "summer")
def test_nordland_subset_default_grid_above_floor():
    nl = load_nordland(DATA, limit=400)
    keep = [i for i in range(len(nl.names)) if not nl.blank[i]]
    args = (nl.summer, [nl.winter[i] for i in keep], [nl.positives(i) for i in keep])
    (r1,) = _r_at(*args, {}, ks=(1,))
    (old1,) = _r_at(*args, OLD_GRID, ks=(1,))
    # first 400 pairs, non-blank winter queries: the old default is near chance here
    assert r1 >= 0.40 and r1 > old1 + 0.2, (r1, old1)
