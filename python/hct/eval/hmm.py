"""Experiment 5: the HMM sequence filter (``Localizer(filter="hmm")``) re-measured with
every code kind, why it hurts with its default parameters, and which parameters help.

Input: the recognition experiment keeps, for every (test, code, map) it ran, each test
frame's per-node rule scores (``Localizer.scores``). The filter is re-run here on those
scores with :class:`hct.localize.HMMFilter` itself (the class ``Localizer`` uses), for a
grid of ``beta`` (emission sharpness), ``p_stay`` and ``p_jump``; the default parameters
reproduce ``Localizer(filter="hmm")`` exactly (checked below against the recognition
experiment's own rates).

The parameters are chosen per code kind by **leave-one-test-out**: for each test, the
parameter set with the best mean rate over the *other* tests of that kind is applied
to it, so the reported "chosen" rate is never measured on the data it was chosen on."""

from __future__ import annotations

import itertools

import numpy as np

from hct.localize import HMMFilter

from .report import Section, pct

#: The defaults of ``Localizer`` / ``HMMFilter``.
DEFAULT = dict(beta=10.0, p_stay=0.9, p_jump=0.01)


def grid(quick: bool):
    betas = (3.0, 10.0, 30.0, 100.0) if quick else (3.0, 10.0, 30.0, 60.0, 100.0, 200.0)
    stays = (0.5, 0.9) if quick else (0.3, 0.6, 0.9)
    jumps = (0.01, 0.1, 0.3) if quick else (0.01, 0.05, 0.15, 0.3, 0.5)
    out = [dict(beta=b, p_stay=s, p_jump=j) for b, s, j in itertools.product(betas, stays, jumps) if s + j <= 1.0]
    if DEFAULT not in out:
        out.append(dict(DEFAULT))
    return out


def run_filter(case, beta, p_stay, p_jump) -> float:
    """Area-level rate of the HMM filter with these parameters on one case."""
    f = HMMFilter(case["nodes"], case["edges"], p_stay=p_stay, p_jump=p_jump, beta=beta)
    labels = case["node_labels"]
    ok = 0
    for s, t in zip(case["scores"], case["truth"]):
        node = int(np.argmax(f.step(s)))  # the first maximum: ties to the smaller id, as Localizer
        ok += labels[node] == t
    return ok / max(1, len(case["truth"]))


def raw_rate(case) -> float:
    labels = case["node_labels"]
    best = np.argmax(case["scores"], axis=1)
    return float(np.mean([labels[int(j)] == t for j, t in zip(best, case["truth"])]))


def diagnose(case) -> dict:
    """Why the filter helps or hurts on a case: the score margin (best minus second best
    node) and what it is worth as an emission ratio at the default beta, and -- where poses
    are known -- how the test frame's true node (that of the nearest mapping frame) moves
    between consecutive frames: stay, to a neighbour in the map, or further (a jump, which
    the default model gives probability p_jump / nodes)."""
    S = case["scores"]
    srt = np.sort(S, axis=1)
    margin = srt[:, -1] - srt[:, -2] if S.shape[1] > 1 else np.zeros(len(S))
    out = dict(margin=float(np.median(margin)), spread=float(np.median(srt[:, -1] - np.median(S, axis=1))))
    out["ratio"] = float(np.exp(DEFAULT["beta"] * out["margin"]))
    if case.get("map_xy") is not None and case.get("query_xy") is not None and case["assignment"]:
        mxy, qxy = case["map_xy"], case["query_xy"]
        near = np.argmin(((qxy[:, None, :] - mxy[None, :, :]) ** 2).sum(axis=2), axis=1)
        node = np.asarray(case["assignment"])[near]
        adj = {(a, b) for a, b in case["edges"]} | {(b, a) for a, b in case["edges"]}
        steps = list(zip(node[:-1], node[1:]))
        stay = sum(a == b for a, b in steps)
        nb = sum((int(a), int(b)) in adj for a, b in steps)
        out.update(stay=stay / len(steps), neighbour=nb / len(steps), jump=1 - (stay + nb) / len(steps))
    return out


def run(ctx) -> Section:
    sec = Section("Sequence filter (HMM) re-measured")
    cases = ctx.memo(("hmm-cases",), list)
    if not cases:
        sec.text("Skipped: no recognition results to filter.")
        return sec
    params = grid(ctx.quick)
    key = lambda p: (p["beta"], p["p_stay"], p["p_jump"])  # noqa: E731
    rates = {}  # (case index, params) -> rate
    for i, c in enumerate(cases):
        c["raw"] = raw_rate(c)
        for p in params:
            rates[(i, key(p))] = run_filter(c, **p)
    kinds = sorted({c["kind"] for c in cases}, key=lambda k: ("polar", "grid", "hull", "panorama").index(k))
    summary = {}
    rows = []
    for kind in kinds:
        idx = [i for i, c in enumerate(cases) if c["kind"] == kind]
        protos = sorted({cases[i]["protocol"] for i in idx})

        def mean_over(ii, p):
            return float(np.mean([rates[(i, key(p))] for i in ii]))

        best_in = max(params, key=lambda p: (mean_over(idx, p), -p["beta"]))
        loo, chosen = {}, {}
        for pr in protos:
            train = [i for i in idx if cases[i]["protocol"] != pr]
            test = [i for i in idx if cases[i]["protocol"] == pr]
            pick = max(params, key=lambda p: (mean_over(train, p), -p["beta"])) if train else best_in
            chosen[pr] = pick
            for i in test:
                loo[i] = rates[(i, key(pick))]
        raw = [cases[i]["raw"] for i in idx]
        dflt = [rates[(i, key(DEFAULT))] for i in idx]
        cv = [loo[i] for i in idx]
        ins = [rates[(i, key(best_in))] for i in idx]

        def paired(a, b):
            d = np.asarray(a) - np.asarray(b)
            se = float(np.std(d, ddof=1) / np.sqrt(len(d))) if len(d) > 1 else float("inf")
            return float(np.mean(d)), se

        summary[kind] = dict(cases=len(idx), tests=len(protos), raw=float(np.mean(raw)), default=float(np.mean(dflt)),
                             loo=float(np.mean(cv)), best=best_in, best_rate=float(np.mean(ins)),
                             d_default=paired(dflt, raw), d_loo=paired(cv, raw), d_best=paired(ins, raw),
                             chosen={pr: chosen[pr] for pr in protos})
        for i in idx:
            c = cases[i]
            dg = diagnose(c)
            rows.append([c["protocol"], c["code"], c["map"], c["nodes"], pct(c["raw"]), pct(rates[(i, key(DEFAULT))]),
                         pct(loo[i]), pct(rates[(i, key(best_in))]), dg["margin"], dg["ratio"],
                         pct(dg["stay"]) if "stay" in dg else "-", pct(dg["neighbour"]) if "stay" in dg else "-",
                         pct(dg["jump"]) if "stay" in dg else "-"])
            c["diag"] = dg
    sec.data.update(summary=summary, cases=[{k: v for k, v in c.items() if k not in ("scores", "map_xy", "query_xy")}
                                            for c in cases], params=params, rates=rates)

    # check: the default parameters reproduce Localizer(filter="hmm")
    checked = [(rates[(i, key(DEFAULT))], c["localizer_hmm"]) for i, c in enumerate(cases) if c.get("localizer_hmm") is not None]
    same = sum(abs(a - b) < 1e-12 for a, b in checked)
    sec.data["check"] = (same, len(checked))
    sec.text(f"""
The filter (`hct.localize.HMMFilter`, as used by `Localizer(filter="hmm")`) is re-run on
the per-node scores of every recognition result above ({len(cases)} results: every test x
code x map kind, HCT with its default `distance` map and the every-frame map), for
{len(params)} parameter sets: beta in {sorted({p['beta'] for p in params})}, p_stay in
{sorted({p['p_stay'] for p in params})}, p_jump in {sorted({p['p_jump'] for p in params})}
(the defaults are beta {DEFAULT['beta']:g}, p_stay {DEFAULT['p_stay']:g}, p_jump {DEFAULT['p_jump']:g}).
**chosen (LOO)** = for each test, the parameter set with the best mean rate on the *other*
tests of the same code kind, applied to it (leave one test out); **best in-sample** = the
single set with the best mean over all tests of the kind (optimistic). Check: with the
default parameters this re-run gives exactly the rate of `Localizer(filter="hmm")` in
{same} of {len(checked)} results.
""")
    srows = []
    for kind, s in summary.items():
        b = s["best"]
        srows.append([kind, s["cases"], s["tests"], pct(s["raw"]), pct(s["default"]),
                      f"{100 * s['d_default'][0]:+.1f} +/- {100 * s['d_default'][1]:.1f}", pct(s["loo"]),
                      f"{100 * s['d_loo'][0]:+.1f} +/- {100 * s['d_loo'][1]:.1f}",
                      f"beta {b['beta']:g}, p_stay {b['p_stay']:g}, p_jump {b['p_jump']:g}", pct(s["best_rate"])])
    sec.table(["code kind", "results", "tests", "no filter", "HMM defaults", "defaults - none (pts +/- SE)",
               "HMM chosen (LOO)", "LOO - none (pts +/- SE)", "best in-sample parameters", "best in-sample rate"],
              srows, title="HMM filter per code kind: mean area-level rate over the results of that kind")
    sec.table(["test", "code", "map", "nodes", "no filter", "HMM defaults", "HMM chosen (LOO)", "HMM best in-sample",
               "median score margin", f"emission ratio at beta {DEFAULT['beta']:g}", "true node stays",
               "moves to a neighbour", "jumps further"], rows, digits=3,
              title="Per result, with the diagnosis")

    # generated reading
    lines = []
    for kind, s in summary.items():
        verdict = ("helps" if s["d_loo"][0] > 2 * s["d_loo"][1] else
                   "hurts" if s["d_loo"][0] < -2 * s["d_loo"][1] else "makes no clear difference")
        lines.append(f"- **{kind}**: no filter {pct(s['raw'])}, HMM defaults {pct(s['default'])} "
                     f"({100 * s['d_default'][0]:+.1f} pts); with parameters chosen leave-one-test-out "
                     f"{pct(s['loo'])} ({100 * s['d_loo'][0]:+.1f} +/- {100 * s['d_loo'][1]:.1f} pts): it {verdict}. "
                     f"Best single set: beta {s['best']['beta']:g}, p_stay {s['best']['p_stay']:g}, "
                     f"p_jump {s['best']['p_jump']:g} ({pct(s['best_rate'])}).")
    jumps = [c["diag"]["jump"] for c in cases if "jump" in c.get("diag", {}) and c["map"] == "every frame"]
    jumps_d = [c["diag"]["jump"] for c in cases if "jump" in c.get("diag", {}) and c["map"] != "every frame"]
    marg = {k: float(np.median([c["diag"]["margin"] for c in cases if c["kind"] == k])) for k in kinds}
    why = (f"Why the defaults hurt: the transition model lets the belief move only to a map neighbour per frame "
           f"(p_stay {DEFAULT['p_stay']:g}; any other node gets p_jump / nodes). Where the poses are known (demo), the "
           f"test frame's true node (that of the nearest mapping frame) moves further than a neighbour in "
           + (f"{pct(float(np.mean(jumps)))} of the steps on the every-frame maps" if jumps else "an unknown share of the steps")
           + (f" and {pct(float(np.mean(jumps_d)))} on the default maps" if jumps_d else "")
           + " -- the second tour drives the other way, on another lane, at another pace, and turns on the spot -- "
           "so a belief that follows map edges lags behind or locks onto the wrong branch. The emission cannot "
           "pull it back: the median margin between the best and the second-best node is "
           + ", ".join(f"{marg[k]:.3f} ({k})" for k in kinds)
           + f", worth a likelihood ratio of only exp({DEFAULT['beta']:g} x margin) per frame, while a wrong "
           "jump is penalised by the prior by a factor of about nodes x p_stay / p_jump. A sharper emission "
           "(larger beta) and a larger p_jump let the frame's own evidence win when it is clear.")
    sec.text("Reading (generated):\n\n" + "\n".join(lines) + "\n\n" + why)
    return sec
