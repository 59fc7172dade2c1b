"""Experiment 7: choose the defaults from this run's measurements, as generated text.

Rule (the same for every choice): the option with the highest **mean area-level
recognition rate** over the recognition tests of this run (the paper's task; settings
sweep: map criterion ``distance``, rule ``hamming``, no filter), with the Corridor
recall@5 (mean over the matching variants) shown beside it as a second opinion. When
the best option is within the noise of the current default (one standard error of a
rate over the test frames), the current default is kept."""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

import hct
from hct.scene import DEFAULT_MIN_SIMILARITY

from .report import Section, pct


def _mean_by(rows, key, value, where=lambda r: True):
    acc = defaultdict(list)
    for r in rows:
        if where(r):
            acc[r[key]].append(r[value])
    return {k: float(np.mean(v)) for k, v in acc.items()}


def _pick(options: dict, current, noise: float):
    if not options:
        return current, "no evidence"
    best = max(options, key=lambda k: (options[k], str(k) == str(current)))
    cur = options.get(current)
    if cur is not None and options[best] - cur <= noise:
        return current, (f"keep: the best option ({best}, {pct(options[best])}) is within the noise "
                         f"({pct(noise)}) of the current default ({pct(cur)})") if best != current else "keep: best"
    return best, "change" if best != current else "keep: best"


def run(ctx, sections) -> Section:
    sec = Section("Recommended defaults (generated from this run)")
    by = {s.title: s for s in sections}
    rec = next((s for s in sections if s.title.startswith("Recognition")), None)
    ret = next((s for s in sections if s.title.startswith("Frame retrieval")), None)
    scn = next((s for s in sections if s.title.startswith("Scene-change")), None)
    sweep = rec.data.get("sweep", []) if rec else []
    main = rec.data.get("main", []) if rec else []
    cor = [r for r in (ret.data.get("rows", []) if ret else []) if r.get("kind") == "hct"]
    n_test = np.mean([r["query_frames"] for r in sweep]) if sweep else 1
    n_prot = len({r["protocol"] for r in sweep}) or 1
    mean_rate = float(np.mean([r["rate"] for r in sweep])) if sweep else 0.5
    # standard error of a mean over n_prot protocols of rates over n_test frames
    noise = math.sqrt(max(mean_rate * (1 - mean_rate), 1e-9) / (n_test * n_prot))
    det0, L0, st0 = hct.DEFAULT_DETECTOR, hct.DEFAULT_LAYERS, hct.DEFAULT_STRENGTH
    decisions = []

    def cor_mean(key, where):
        return _mean_by(cor, key, "R@5", lambda r: r["mask"] == "none" and r["rule"] == "hamming" and where(r))

    # strength (default detector only: 'norm' exists for it)
    opts = _mean_by(sweep, "strength", "rate", lambda r: r["detector"] == det0)
    c5 = cor_mean("strength", lambda r: r["detector"] == det0 and r["layers"] in (1, 2, 3))
    choice, why = _pick(opts, st0, noise)
    decisions.append(("strength (hct._encode.DEFAULT_STRENGTH)", st0, choice, opts, c5, why))
    # layers
    opts = _mean_by(sweep, "layers", "rate")
    c5 = cor_mean("layers", lambda r: True)
    choice, why = _pick(opts, L0, noise)
    decisions.append(("layers (hct._encode.DEFAULT_LAYERS)", L0, choice, opts, c5, why))
    # detector
    opts = _mean_by(sweep, "detector", "rate")
    c5 = cor_mean("detector", lambda r: r["layers"] in (1, 2, 3))
    choice, why = _pick(opts, det0, noise)
    decisions.append(("detector (hct.features.DEFAULT_DETECTOR)", det0, choice, opts, c5, why))
    # rule
    sel = lambda r: r["criterion"] == "distance" and r["filter"] == "none"  # noqa: E731
    opts = _mean_by(main, "rule", "rate", sel)
    c5 = _mean_by(cor, "rule", "R@5", lambda r: r["detector"] == "sift" and r["strength"] == "response"
                  and r["mask"] == "none" and r["layers"] in (1, 2, 3))
    choice, why = _pick(opts, "hamming", noise)
    decisions.append(("similarity rule (Localizer rule=)", "hamming", choice, opts, c5, why))
    # filter
    sel = lambda r: r["criterion"] == "distance" and r["rule"] == "hamming"  # noqa: E731
    opts = _mean_by(main, "filter", "rate", sel)
    choice, why = _pick(opts, "none", noise)
    decisions.append(("sequence filter (Localizer filter=)", "none", choice, opts, {}, why))
    # map criterion
    sel = lambda r: r["rule"] == "hamming" and r["filter"] == "none" and r["criterion"] != "every frame"  # noqa: E731
    opts = _mean_by(main, "criterion", "rate", sel)
    choice, why = _pick(opts, "paper", noise)
    decisions.append(("map criterion (build_map criterion=)", "paper", choice, opts, {}, why))
    sec.data["decisions"] = decisions

    sec.text(f"""
How: for each setting, the mean area-level recognition rate over the {n_prot} recognition
tests of this run (see the recognition section; sweep with map criterion `distance`, rule
`hamming`, no filter, unless the row is about those), next to the mean Corridor recall@5 of
the HCT variants with that setting (frame retrieval; chance R@5 = {pct(ret.data['chance']['R@5']) if ret and 'chance' in ret.data else 'n/a'}).
Noise level: one standard error of such a mean rate, about **{pct(noise)}**; a better option
within that margin of the current default does not change the default.
""")
    rows = []
    for name, cur, choice, opts, c5, why in decisions:
        ev = "; ".join(f"{k}: {pct(v)}" for k, v in sorted(opts.items(), key=lambda kv: -kv[1]))
        ev5 = "; ".join(f"{k}: {v:.3f}" for k, v in sorted(c5.items(), key=lambda kv: -kv[1])) or "-"
        rows.append([name, str(cur), f"**{choice}**", ev, ev5, why])
    sec.table(["setting", "current default", "recommended", "mean recognition rate by option",
               "Corridor mean R@5 by option", "decision"], rows)

    lines = []
    for name, cur, choice, opts, c5, why in decisions:
        if str(choice) != str(cur):
            lines.append(f"- change **{name}** from `{cur}` to `{choice}` ({pct(opts[choice])} vs {pct(opts.get(cur, float('nan')))}).")
    if ret and ret.data.get("best"):
        b = ret.data["best"]
        lines.append(f"- best R@1 on Corridor: {b['method']} ({b['R@1']:.3f}; chance {ret.data['chance']['R@1']:.3f}, "
                     f"95 % random band up to {ret.data['r1_hi']:.3f}).")
    if scn and scn.data.get("rows"):
        zero = [r for r in scn.data["rows"] if r["method"].startswith("paper") and r["nodes"] <= 1]
        if zero:
            lines.append(f"- the paper's Eq. 10 thresholds made a one-node map in {len(zero)} of "
                         f"{sum(1 for r in scn.data['rows'] if r['method'].startswith('paper'))} scene-change runs: "
                         f"`build_map` should not default to `criterion=\"paper\"` with eta1 = 0.75 (the `distance` "
                         f"criterion with min_similarity {DEFAULT_MIN_SIMILARITY} made maps with more than one node).")
    if sweep:
        best = max(sweep, key=lambda r: r["rate"])
        lines.append(f"- best single recognition result of the sweep: {best['protocol']}, {best['detector']} "
                     f"L={best['layers']} {best['strength']}: {pct(best['rate'])} (majority {pct(best['majority'])}).")
    sec.text("Summary (generated):\n\n" + ("\n".join(lines) if lines else "- keep every current default."))
    return sec
