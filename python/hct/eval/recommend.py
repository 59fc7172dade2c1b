"""Experiment 7: choose the defaults from this run's measurements, as generated text.

Rule for the encoding and recognition settings: compare each option with the current
default on **paired** results -- the same recognition test, with every other setting
equal -- and take the mean difference of the area-level recognition rate (the paper's
task) and its standard error over the pairs. A default changes only when the best
option beats it by more than two standard errors. The Corridor recall@5 (frame
retrieval) is shown beside it as a second opinion, paired the same way. The map
criterion and the scene-change threshold are chosen by scene-change F1 against the known
transitions instead, because a one-node map scores the constant answer in recognition."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

import hct
from hct.scene import DEFAULT_MIN_SIMILARITY as _MIN_SIM

DEFAULT_MIN_SIMILARITY = _MIN_SIM["hull"]

from .report import Section, pct


def paired(rows, key, value, current, match, where=lambda r: True):
    """Per option: (mean difference to ``current``, standard error, pairs, mean value).

    Rows are paired on the fields in ``match``."""
    table = defaultdict(dict)
    for r in rows:
        if where(r):
            table[tuple(r[m] for m in match)][r[key]] = r[value]
    options = sorted({o for d in table.values() for o in d}, key=str)
    out = {}
    for o in options:
        diffs = [d[o] - d[current] for d in table.values() if o in d and current in d]
        vals = [d[o] for d in table.values() if o in d]
        if not diffs:
            continue
        se = float(np.std(diffs, ddof=1) / np.sqrt(len(diffs))) if len(diffs) > 1 else float("inf")
        out[o] = (float(np.mean(diffs)), se, len(diffs), float(np.mean(vals)))
    return out


def decide(stats, current):
    """The option to use and why (change only when better by more than 2 standard errors)."""
    if not stats:
        return current, "no evidence"
    best = max(stats, key=lambda o: (stats[o][0], o == current))
    d, se, n, _ = stats[best]
    if best == current or d <= 0:
        return current, "keep: no option is better on average"
    if d > 2 * se:
        return best, f"change: +{100 * d:.1f} points over {n} paired results (2 SE = {200 * se:.1f})"
    return current, f"keep: {best} is +{100 * d:.1f} points, within 2 SE ({200 * se:.1f}) over {n} pairs"


def _fmt_stats(stats, current, as_pct=True):
    parts = []
    for o, (d, se, n, v) in sorted(stats.items(), key=lambda kv: -kv[1][3]):
        val = pct(v) if as_pct else f"{v:.3f}"
        if o == current:
            parts.append(f"{o}: {val} (current)")
        else:
            dd = f"{100 * d:+.1f} pts +/- {100 * se:.1f}" if as_pct else f"{d:+.3f} +/- {se:.3f}"
            parts.append(f"{o}: {val} ({dd})")
    return "; ".join(parts)


def f1(p, r):
    return 0.0 if p + r == 0 else 2 * p * r / (p + r)


def run(ctx, sections) -> Section:
    sec = Section("Recommended defaults (generated from this run)")
    rec = next((s for s in sections if s.title.startswith("Recognition")), None)
    ret = next((s for s in sections if s.title.startswith("Frame retrieval")), None)
    scn = next((s for s in sections if s.title.startswith("Scene-change")), None)
    sweep = rec.data.get("sweep", []) if rec else []
    main = rec.data.get("main", []) if rec else []
    cor = [r for r in (ret.data.get("rows", []) if ret else []) if r.get("kind") == "hct"]
    cor_h = [r for r in cor if r["mask"] == "none" and r["rule"] == "hamming"]
    det0, L0, st0 = hct.DEFAULT_DETECTOR, hct.DEFAULT_LAYERS, hct.DEFAULT_STRENGTH
    decisions = []

    st = paired(sweep, "strength", "rate", st0, ("protocol", "detector", "layers"))
    st_c = paired(cor_h, "strength", "R@5", st0, ("detector", "layers"))
    decisions.append(("strength (`hct.codes.hull.DEFAULT_STRENGTH`)", st0, *decide(st, st0), st, st_c))

    ly = paired(sweep, "layers", "rate", L0, ("protocol", "detector", "strength"))
    ly_c = paired(cor_h, "layers", "R@5", L0, ("detector", "strength"))
    decisions.append(("layers (`hct.codes.hull.DEFAULT_LAYERS`)", L0, *decide(ly, L0), ly, ly_c))

    dt = paired(sweep, "detector", "rate", det0, ("protocol", "layers", "strength"))
    dt_c = paired(cor_h, "detector", "R@5", det0, ("layers", "strength"))
    decisions.append(("detector (`hct.features.DEFAULT_DETECTOR`)", det0, *decide(dt, det0), dt, dt_c))

    multi = lambda r: r["criterion"] != "paper"  # noqa: E731  (the one-node maps say nothing about rules)
    ru = paired(main, "rule", "rate", "hamming", ("protocol", "criterion", "filter"), multi)
    ru_c = paired([r for r in cor if r["mask"] == "none" and r["detector"] == "sift" and r["strength"] == "response"
                   and r["layers"] in (1, 2, 3)], "rule", "R@5", "hamming", ("layers",))
    decisions.append(("similarity rule (`Localizer(rule=)`)", "hamming", *decide(ru, "hamming"), ru, ru_c))

    fi = paired(main, "filter", "rate", "none", ("protocol", "criterion", "rule"), multi)
    decisions.append(("sequence filter (`Localizer(filter=)`)", "none", *decide(fi, "none"), fi, {}))
    sec.data["decisions"] = decisions

    # scene change: criterion and threshold by F1
    crit_rows, thr_choice, thr_f1 = [], None, {}
    if scn and scn.data.get("rows"):
        f1s = defaultdict(list)
        for r in scn.data["rows"]:
            f1s["paper" if r["method"].startswith("paper") else "distance"].append(f1(r["P"], r["R"]))
        crit_rows = {k: float(np.mean(v)) for k, v in f1s.items()}
        for (set_name, L), cur in scn.data["curves"].items():
            if L != L0:
                continue
            for th, n, p, r in cur:
                thr_f1.setdefault(th, []).append(f1(p, r))
        thr_f1 = {k: float(np.mean(v)) for k, v in thr_f1.items()}
        thr_choice = max(thr_f1, key=lambda k: (thr_f1[k], -abs(k - DEFAULT_MIN_SIMILARITY)))

    sec.text(f"""
How: each option is compared with the current default on **paired** results (the same
recognition test with every other setting equal; {len({r['protocol'] for r in sweep})} recognition tests,
settings sweep with map criterion `distance`, rule `hamming`, no filter). The table gives
each option's mean area-level recognition rate, and its mean difference to the current
default +/- the standard error of that difference. A default changes only when the best
option is ahead by more than two standard errors. (An option's mean rate is over the results
where it exists -- `norm` only with SIFT -- so compare options by the paired difference.) The Corridor recall@5 (frame retrieval;
chance {ret.data['chance']['R@5']:.3f}) is paired the same way and shown as a second opinion. The
map criterion and the scene-change threshold are chosen by the mean F1 of node positions
against the known transitions (scene-change section), because a one-node map scores
exactly the constant answer in the recognition test.
""" if ret and "chance" in ret.data else "Some experiments were skipped; recommendations use what ran.")
    rows = []
    for name, cur, choice, why, stats, cstats in decisions:
        rows.append([name, f"`{cur}`", f"**`{choice}`**", _fmt_stats(stats, cur),
                     _fmt_stats(cstats, cur, as_pct=False) or "-", why])
    if crit_rows:
        best_c = max(crit_rows, key=crit_rows.get)
        from hct.scene import DEFAULT_MAP_CRITERION

        rows.append(["map criterion (`build_map(criterion=)`)", f"`{DEFAULT_MAP_CRITERION}`", f"**`{best_c}`**",
                     "; ".join(f"{k}: mean F1 {v:.2f}" for k, v in crit_rows.items()), "-",
                     "by scene-change F1" + (" (Eq. 10 never fired)" if crit_rows.get("paper", 1) == 0 else "")])
        rows.append(["scene-change threshold (`hct.scene.DEFAULT_MIN_SIMILARITY`)", f"`{DEFAULT_MIN_SIMILARITY}`",
                     f"**`{thr_choice}`**",
                     "; ".join(f"{k}: F1 {v:.2f}" for k, v in sorted(thr_f1.items())), "-",
                     f"by mean scene-change F1 at layers={L0}" + ("" if thr_choice != DEFAULT_MIN_SIMILARITY else " (keep)")])
    sec.table(["setting", "current default", "recommended", "recognition rate by option (paired difference)",
               "Corridor R@5 by option (paired difference)", "decision"], rows)

    lines = []
    for name, cur, choice, why, stats, cstats in decisions:
        if str(choice) != str(cur):
            lines.append(f"- change {name} from `{cur}` to `{choice}` ({why}).")
        else:
            lines.append(f"- keep {name} = `{cur}` ({why}).")
    if crit_rows:
        lines.append(f"- map criterion: `{max(crit_rows, key=crit_rows.get)}` "
                     f"(mean F1 {max(crit_rows.values()):.2f} vs Eq. 10 {crit_rows.get('paper', float('nan')):.2f}).")
        lines.append(f"- scene-change threshold: min_similarity {thr_choice} (mean F1 {thr_f1[thr_choice]:.2f}; "
                     f"current {DEFAULT_MIN_SIMILARITY}: {thr_f1.get(DEFAULT_MIN_SIMILARITY, float('nan')):.2f}).")
    if ret and ret.data.get("best"):
        b = ret.data["best"]
        lines.append(f"- best R@1 on Corridor: {b['method']} ({b['R@1']:.3f}; chance {ret.data['chance']['R@1']:.3f}, "
                     f"95 % random band up to {ret.data['r1_hi']:.3f}) -- one of many variants, so partly luck.")
    if sweep:
        best = max(sweep, key=lambda r: r["rate"])
        lines.append(f"- best single recognition result of the sweep: {best['protocol']}, {best['detector']} "
                     f"L={best['layers']} {best['strength']}: {pct(best['rate'])} (majority {pct(best['majority'])}).")
    sec.text("Summary (generated), hull code:\n\n" + "\n".join(lines))
    sec.data["criterion"] = crit_rows
    sec.data["threshold"] = (thr_choice, thr_f1)
    _per_camera(sec, rec, ret, scn, next((s for s in sections if s.title.startswith("Sequence filter")), None),
                next((s for s in sections if s.title.startswith("Storage")), None))
    return sec


#: Scene-change F1 a default threshold must reach (the issue's target).
F1_FLOOR = 0.6
CAMERAS = (("mirror-ring (catadioptric) camera", "mirror", "polar (estimated ring)", "polar"),
           ("ordinary (perspective / fisheye) camera", "perspective", "grid", "grid"))


def _per_camera(sec, rec, ret, scn, hmm_sec, sto) -> None:
    """Defaults of build_map / hct map per camera type, from paired comparisons."""
    from hct.pipeline import DEFAULT_CODE
    from hct.scene import DEFAULT_MIN_GAP

    if rec is None or not rec.data.get("census"):
        return
    census, main = rec.data["census"], rec.data["main"]
    csweep = rec.data.get("census_sweep", [])
    hull = [dict(protocol=r["protocol"], camera=None, code="hull", map="default" if r["criterion"] == "distance" else r["criterion"],
                 filter=r["filter"], rate=r["rate"]) for r in main if r["rule"] == "hamming" and r["criterion"] != "paper"]
    summary = hmm_sec.data.get("summary", {}) if hmm_sec else {}
    rows, lines, chosen = [], [], {}
    for cam_name, cam, code_default, kind in CAMERAS:
        cr = [r for r in census if r["camera"] == cam]
        if not cr:
            continue
        protos = {r["protocol"] for r in cr}
        arms = [dict(r) for r in cr] + [dict(h) for h in hull if h["protocol"] in protos]
        # 1) code kind: census (library-default form) vs hull, paired on test x map kind x filter
        st = paired(arms, "code", "rate", "hull", ("protocol", "map", "filter"),
                    where=lambda r: r["code"] in (code_default, "hull"))
        choice, why = decide(st, "hull")
        extra = ""
        if cam == "perspective" and ret is not None and ret.data.get("grid_default"):
            # Corridor frame retrieval, paired per query: did the code put a true match in its top 5?
            g = ret.data["grid_default"]
            hd = next((r for r in ret.data["rows"] if r["detector"] == hct.DEFAULT_DETECTOR and r["layers"] == hct.DEFAULT_LAYERS
                       and r["strength"] == hct.DEFAULT_STRENGTH and r["mask"] == "none" and r["rule"] == "hamming"), None)
            if hd is not None:
                pos = ret.data["positives"]
                hits = {}
                for name, r in (("census", g), ("hull", hd)):
                    top = np.argsort(-r["_S"], axis=1, kind="stable")[:, :5]
                    hits[name] = np.array([bool(set(top[q].tolist()) & set(pos[q])) for q in range(len(pos))], float)
                dq = hits["census"] - hits["hull"]
                dm, dse = float(dq.mean()), float(dq.std(ddof=1) / np.sqrt(len(dq)))
                extra = (f"Corridor R@5, paired per query: grid {g['R@5']:.3f}, hull {hd['R@5']:.3f} "
                         f"({dm:+.3f} +/- {dse:.3f} over {len(dq)} queries)")
                if choice == "hull" and dm > 2 * dse:
                    choice = code_default
                    why = (f"change: recognition inconclusive ({why.replace('keep: ', '')}), so the Corridor per-query "
                           f"comparison decides: grid ahead by {dm:.3f} R@5, beyond 2 SE ({2 * dse:.3f})")
        rows.append([cam_name, "code kind (`build_map(code=)`)", f"`{DEFAULT_CODE}` (all cameras)",
                     f"**`{kind if choice != 'hull' else 'hull'}`**",
                     _fmt_stats(st, "hull").replace("(current)", "(baseline)"), extra or "-", why])
        chosen[cam] = dict(code=kind if choice != "hull" else "hull")
        # 2) threshold of the distance criterion: paired recognition by threshold, F1 floor
        th0 = _MIN_SIM[kind]
        sw = [r for r in csweep if r["camera"] == cam]
        f1_by = defaultdict(list)
        if scn is not None:
            for (set_name, code), cur in scn.data.get("census_curves", {}).items():
                if code.startswith(kind):
                    for th, k, p, r in cur:
                        f1_by[round(th, 2)].append(f1(p, r))
        f1m = {k: float(np.mean(v)) for k, v in f1_by.items()}
        ok = {r["threshold"] for r in sw if f1m.get(round(r["threshold"], 2), 0.0) >= F1_FLOOR}
        st_t = paired(sw, "threshold", "rate", th0, ("protocol", "code"), where=lambda r: r["threshold"] in ok or
                      abs(r["threshold"] - th0) < 1e-9)
        t_choice, t_why = decide(st_t, th0)
        if not ok:
            t_why = f"no threshold reaches mean scene-change F1 {F1_FLOOR}; " + t_why
        elif th0 not in ok:
            t_why = f"the current {th0} misses the F1 floor (mean F1 {f1m.get(round(th0, 2), float('nan')):.2f}); " + t_why
        shown = {k: v for k, v in st_t.items()}
        rows.append([cam_name, "threshold (`hct.scene.DEFAULT_MIN_SIMILARITY`)", f"`{th0}`", f"**`{t_choice}`**",
                     _fmt_stats(shown, th0),
                     "scene-change F1: " + ", ".join(f"{k:.2f}: {v:.2f}" for k, v in sorted(f1m.items())), 
                     t_why + f" (only thresholds with mean scene-change F1 >= {F1_FLOOR} compete)"])
        chosen[cam].update(threshold=t_choice)
        rows.append([cam_name, "map criterion (`build_map(criterion=)`)", "`distance`", "**`distance`**", "-", "-",
                     f"Eq. 10 (`criterion='paper'`) needs the hull code's rank products; min_gap stays {DEFAULT_MIN_GAP} (not swept here)"])
        # 3) filter
        s_ = summary.get(kind)
        if s_:
            b = s_["best"]
            d, se = s_["d_loo"]
            use = d > 2 * se
            dd, sd = s_["d_default"]
            rows.append([cam_name, "sequence filter (`Localizer(filter=)`)", "`none`",
                         f"**`hmm` with beta {b['beta']:g}, p_stay {b['p_stay']:g}, p_jump {b['p_jump']:g}**" if use else "**`none`**",
                         f"none: {pct(s_['raw'])}; hmm defaults: {pct(s_['default'])} ({100 * dd:+.1f} pts +/- {100 * sd:.1f}); "
                         f"hmm, parameters chosen leave-one-test-out: {pct(s_['loo'])} ({100 * d:+.1f} pts +/- {100 * se:.1f})",
                         "-", ("change: " if use else "keep: ") + f"LOO gain {100 * d:+.1f} pts, 2 SE = {200 * se:.1f} over "
                         f"{s_['cases']} results ({s_['tests']} tests)"])
            chosen[cam].update(filter=("hmm", b) if use else None)
    if not rows:
        return
    sec.text("""
### Per camera type: code kind, threshold, filter

Same rule as above (paired results, change only beyond two standard errors). **Code kind**:
the census code of the camera type in its library-default form (polar with the ring that
`build_map` estimates from the first frame; grid) against the hull code, paired on the same
test, the same kind of map (the kind's default map, or every frame a node) and the same
filter. **Threshold**: the census default map's recognition rate by `min_similarity`
(gap 5, no filter; recognition section), paired on test x code variant, among the
thresholds whose mean scene-change F1 on that camera's runs (scene-change section) reaches
the issue's 0.6 -- without that floor the most nodes would always win. **Filter**: the HMM
section's leave-one-test-out result; when it wins, the recommended parameters are the best
single set over all tests of the kind (its honest estimate is the LOO rate).
""")
    sec.table(["camera", "setting", "current default", "recommended", "evidence (recognition rate, paired difference)",
               "second opinion", "decision"], rows)
    sec.data["per_camera"] = chosen
    lines = []
    for cam_name, cam, _, kind in CAMERAS:
        c = chosen.get(cam)
        if not c:
            continue
        filt = c.get("filter")
        fs = (f"`Localizer(filter='hmm', beta={filt[1]['beta']:g}, p_stay={filt[1]['p_stay']:g}, p_jump={filt[1]['p_jump']:g})`"
              if filt else "no filter")
        lines.append(f"- **{cam_name}**: `build_map(frames, code='{c['code']}')` with criterion `distance`, "
                     f"min_similarity {c.get('threshold')}, min_gap {DEFAULT_MIN_GAP}; localise with rule `hamming` and {fs}.")
    paper = [r for r in main if r["criterion"] == "paper" and r["rule"] == "paper" and r["filter"] == "none"]
    lines.append("- **the paper's own pipeline** stays available and is measured in the recognition section: "
                 "`build_map(frames, code='hull', criterion='paper')` (Eq. 10, eta1 0.75, eta2 0.25) and "
                 "`Localizer(map, rule='paper')` (min Psi, Eq. 11), CLI `hct map --code hull --criterion paper` / "
                 "`hct localize --rule paper`: " + "; ".join(f"{r['protocol']}: {r['nodes']} node(s), {pct(r['rate'])}"
                                                            for r in paper) + ".")
    sec.text("Recommended defaults per camera type (generated):\n\n" + "\n".join(lines))
