"""The benchmark's tables from the evaluations in OUT/evals: results.json, results.md
and the figures of figures.py (plots drawn with matplotlib and, for PhotoBench-Sim, a
contact sheet of the worst missions).

- Table I (`collect_table1`): success per task and method, steps, scenario metrics.
- PhotoBench-Sim (`collect_photobench`): success with 95% Wilson intervals per method
  and category, the gain of reflection over solve, each mission's failure reason, time
  per stage, and a VPhotoBench-style composite (placement, adherence, quality) as a
  secondary figure. The headline rates are over the missions this robot can meet
  (oracle-reach found a pose, or the agent met it) that ask for a composition; the
  others are listed and counted as infeasible for this robot, and the moods (dramatic,
  calm, intimate: a reading of a feeling, not of the words) are a category of their
  own, apart from the headline. Every table is stamped with the commit and the
  seed of the missions.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.bench.figures import bars, contact_sheet
from photoagent.bench.plan import DIRECT_METHODS, METHODS
from photoagent.errors import InputError

ORACLES = ("oracle-reach", "oracle-free")
PHOTOBENCH_METHODS = (*METHODS, *DIRECT_METHODS, *ORACLES)
MOOD = "mood"  # the category a mood's missions are reported in


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95% Wilson score interval of a success rate (0, 0 with no trials)."""
    if n == 0:
        return 0.0, 0.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return round(max(0.0, centre - half), 4), round(min(1.0, centre + half), 4)


def load_evals(out: Path) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted((out / "evals").glob("*.json"))]


def agent_code(out: Path, evals: list[dict[str, Any]], mix_code: bool) -> str | list[str]:
    """The digest of the agent's code that made the evaluations' runs (runner.py records
    it; "unknown" from before it did): one, or with `mix_code` all of them; an InputError
    when they differ and `mix_code` is not given (a table would mix two agents)."""
    counts = Counter(e.get("code", "unknown") for e in evals)
    if len(counts) > 1 and not mix_code:
        made = ", ".join(f"{n} by {code[:12]}" for code, n in sorted(counts.items()))
        raise InputError(f"{out / 'evals'}: the runs were made by different code ({made}); "
                         "rerun the older ones (remove their evaluations), or give --mix-code "
                         "to collect them as they are")
    return next(iter(counts)) if len(counts) == 1 else sorted(counts)


def _succeeded(e: dict[str, Any], method: str) -> bool:
    result = e.get("methods", {}).get(method)  # a method with no pose has no checks
    return bool(result and result["checks"] and all(result["checks"].values()))


def _timings(evals: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    seconds: dict[str, list[float]] = {}
    for e in evals:
        for stage, s in e.get("seconds", {}).items():
            seconds.setdefault(stage, []).append(s)
    return {s: {"mean": round(float(np.mean(v)), 3), "std": round(float(np.std(v)), 3)}
            for s, v in seconds.items()}


def _perception(evals: list[dict[str, Any]]) -> list[str]:
    """Every detector the runs used; `oracle` means the simulator's truth labelled them."""
    return sorted({e["perception"] for e in evals if e.get("perception")})


# ------------------------------------------------------------------------ Table I


def collect_table1(out: Path, defs: dict[str, Any], mix_code: bool = False) -> dict[str, Any]:
    """results.json's content for Table I from every evaluation in out/evals (made by one
    agent's code unless `mix_code`, agent_code)."""
    evals = [e for e in load_evals(out) if e["job"]["kind"] in ("task", "scenario")]
    code = agent_code(out, evals, mix_code)
    tasks: dict[str, Any] = {}
    for name in defs["tasks"]:
        runs = [e for e in evals if e["job"]["kind"] == "task" and e["job"]["name"] == name]
        if not runs:
            continue
        tasks[name] = {}
        done = [e for e in runs if e["exit_code"] == 0]
        for method in [m for m in (*METHODS, *DIRECT_METHODS)
                       if any(m in e["methods"] for e in done) or m in METHODS]:
            ok = [_succeeded(e, method) for e in runs]
            steps = [e["methods"][method]["steps"] for e in done if method in e["methods"]]
            tasks[name][method] = {
                "n": len(runs), "successes": int(sum(ok)),
                "success_rate": round(sum(ok) / len(runs), 4),
                "steps_mean": float(np.mean(steps)) if steps else None,
                "steps_std": float(np.std(steps)) if steps else None,
                "failed_runs": [e["job"]["seed"] for e in runs if e["exit_code"] != 0],
                "failed_checks": _failed_checks(runs, method)}
    scenarios = {e["job"]["name"]: {k: e.get(k) for k in ("subject", "instruction",
                                                          "baseline", "final", "judged")}
                 for e in evals if e["job"]["kind"] == "scenario" and e["exit_code"] == 0}
    verdicts = [s["judged"]["final_wins"] for s in scenarios.values() if s["judged"]]
    memory = [e["peak_memory_mb"] for e in evals if e["peak_memory_mb"] is not None]
    return {
        "suite": "table1", "commit": _commit(), "code": code, "perception": _perception(evals),
        "tasks": tasks, "scenarios": scenarios, "timings": _timings(evals),
        "peak_memory_mb": ({"mean": round(float(np.mean(memory)), 1),
                            "max": round(float(np.max(memory)), 1)} if memory else None),
        "runs": len(evals), "failed": [e["job"] for e in evals if e["exit_code"] != 0],
        "adherence_win_rate": (round(float(np.mean(verdicts)), 4) if verdicts else
                               "not run: needs an LMM backend (config lmm) as the judge"),
        "lmm_baselines": ("run with the configured LMM" if any(
            m in e.get("methods", {}) for e in evals for m in DIRECT_METHODS)
            else "not run: Direct-6-DoF needs an LMM backend (config lmm)"),
    }


def _failed_checks(runs: list[dict[str, Any]], method: str) -> dict[str, int]:
    counts: dict[str, int] = {}
    for e in runs:
        if e["exit_code"] != 0:
            continue
        for name, ok in e["methods"].get(method, {}).get("checks", {}).items():
            if not ok:
                counts[name] = counts.get(name, 0) + 1
    return counts


def table1_markdown(results: dict[str, Any]) -> str:
    lines = ["# PhotoAgent benchmark", "",
             "## Table I: spatial reasoning (ground truth)", "",
             f"Perception: {', '.join(results['perception']) or 'unknown'} (`oracle`: the "
             "simulator's labels and masks, an ablation).", "",
             "| task | method | success | rate | physical steps |",
             "| --- | --- | --- | --- | --- |"]
    for task, methods in results["tasks"].items():
        for method, r in methods.items():
            steps = ("-" if r["steps_mean"] is None
                     else f"{r['steps_mean']:.2f} +- {r['steps_std']:.2f}")
            lines.append(f"| {task} | {method} | {r['successes']}/{r['n']} | "
                         f"{100 * r['success_rate']:.0f}% | {steps} |")
    lines += ["", f"Direct-6-DoF baselines: {results['lmm_baselines']}.", "",
              "## Scenarios: composition of the subject, baseline view -> final photo", "",
              "| scenario | subject | placement error | scale error | cropped | occluded | "
              "objects cut |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, s in results["scenarios"].items():
        b, f = s["baseline"], s["final"]
        cells = " | ".join(f"{b[k]:.2f} -> {f[k]:.2f}" for k in
                           ("placement_error", "scale_error", "cropped", "occluded",
                            "distractors_cut"))
        lines.append(f"| {name} | {s['subject']} | {cells} |")
    lines += ["", "Instruction-adherence win rate of the final photo over the baseline "
              f"(another backend as the judge): {results['adherence_win_rate']}."]
    lines += _timing_lines(results["timings"])
    if results["peak_memory_mb"]:
        m = results["peak_memory_mb"]
        lines += ["", f"Peak memory a run: {m['mean']:.0f} MB mean, {m['max']:.0f} MB max."]
    if results["failed"]:
        lines += ["", "Runs that failed: " + ", ".join(f"{j['name']} seed {j['seed']}"
                                                      for j in results["failed"])]
    return "\n".join(lines) + "\n"


def _timing_lines(timings: dict[str, dict[str, float]]) -> list[str]:
    return (["", "## Timings (s a run)", "", "| stage | mean | std |", "| --- | --- | --- |"]
            + [f"| {s} | {t['mean']:.2f} | {t['std']:.2f} |" for s, t in timings.items()])


# ----------------------------------------------------------------- PhotoBench-Sim


def collect_photobench(out: Path, missions_defined: int, seed: int,
                       mix_code: bool = False) -> dict[str, Any]:
    """suites.photobench of results.json from the missions' evaluations in out/evals (made
    by one agent's code unless `mix_code`, agent_code); `seed` is the one the missions
    were drawn from."""
    from photoagent.sim.evaluate import JUDGE

    evals = [e for e in load_evals(out) if e["job"]["kind"] == "mission"]
    code = agent_code(out, evals, mix_code)
    older = sorted(e["job"]["name"] for e in evals if e.get("judge") != JUDGE)
    if older:
        raise InputError(f"{out / 'evals'}: {len(older)} missions ({', '.join(older[:5])}"
                         f"{', ...' if len(older) > 5 else ''}) were judged by another judge "
                         f"than {JUDGE}; remove their evaluations and run the bench again")
    definitions = {e["job"]["name"]: json.loads(
        (out / "missions" / f"{e['job']['name']}.json").read_text()) for e in evals}
    ran = [m for m in PHOTOBENCH_METHODS if any(m in e.get("methods", {}) for e in evals)]

    def category(e: dict[str, Any]) -> str:
        d = definitions[e["job"]["name"]]
        return MOOD if d.get("mood") else d["category"]

    judged = [e for e in evals if "oracle-reach" in e.get("methods", {})]
    # a mission the agent met is one this robot can meet, whatever the search found
    infeasible = sorted(e["job"]["name"] for e in judged if not _succeeded(e, "oracle-reach")
                        and not _succeeded(e, "solve+reflect"))
    headline = [e for e in evals if category(e) != MOOD and e["job"]["name"] not in infeasible]
    methods = {m: _rate(headline, m) for m in ran}
    categories = {c: {m: _rate([e for e in evals if category(e) == c
                                and e["job"]["name"] not in infeasible], m) for m in ran}
                  for c in dict.fromkeys(sorted(map(category, evals), key=lambda c: c == MOOD))}
    gain = {c: round(100 * (r["solve+reflect"]["success_rate"] - r["solve"]["success_rate"]), 1)
            for c, r in {"overall": methods, **categories}.items()
            if "solve" in r and "solve+reflect" in r}
    missions = {}
    for e in evals:
        key = e["job"]["name"]
        d = definitions[key]
        missions[key] = {
            "category": category(e), "family": d["family"], "meaning": d["meaning"],
            "instruction": d["instruction"], "feasible": key not in infeasible,
            "success": {m: _succeeded(e, m) for m in ran},
            "reason": {m: (e["methods"][m]["reason"] if m in e.get("methods", {})
                           else e.get("reason", "the run failed")) for m in ran},
            "steps": {m: e["methods"][m]["steps"] for m in e.get("methods", {})},
        }
    return {
        "seed": seed, "commit": _commit(), "code": code,
        "missions_defined": missions_defined, "missions_run": len(evals),
        "perception": _perception(evals), "methods": methods, "categories": categories,
        "reflect_gain_points": gain,
        "feasibility": {"judged": len(judged), "feasible": len(judged) - len(infeasible),
                        "oracle_reach": sum(_succeeded(e, "oracle-reach") for e in judged),
                        "moods": sum(category(e) == MOOD and e["job"]["name"] not in infeasible
                                     for e in evals)},
        "infeasible": infeasible,
        "failure_classes": {m: _failure_classes(
            {k: v for k, v in missions.items() if v["feasible"] and v["category"] != MOOD}, m)
            for m in ran},
        "composite": {m: _composite(headline, m) for m in ran if m not in ORACLES},
        "timings": _timings(evals), "missions": missions,
        "lmm_baselines": ("run with the configured LMM" if any(m in ran for m in DIRECT_METHODS)
                          else "not run: Direct-6-DoF needs an LMM backend (config lmm)"),
    }


def _commit() -> str:
    """The repository's commit the tables were collected at (with `+dirty` when its
    tracked files have changes), or "unknown" outside a git checkout."""
    import subprocess

    from photoagent.bench.plan import ROOT

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()

    try:
        head = git("rev-parse", "--short=7", "HEAD")
        return head + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def failure_class(reason: str | None) -> str | None:
    """A mission's failure reason, grouped by what stopped it: the stage whose error
    ended the run, or the kinds of the checks the photo failed."""
    if not reason:
        return None
    if reason.startswith("failed: "):
        kinds = sorted({name.split(" ")[0] for name in reason[len("failed: "):].split(", ")})
        return "photo fails: " + ", ".join(kinds)
    for words, group in (("found only", "detect: a named object not found"),
                         ("no reachable", "solve: no reachable pose"),
                         ("workspace box", "execute: refused, outside the workspace"),
                         ("motion refused", "execute: refused, no collision-free path"),
                         ("refused", "execute: refused")):
        if words in reason:
            return group
    return "run failed: other"


def _failure_classes(missions: dict[str, Any], method: str) -> dict[str, int]:
    counts: dict[str, int] = {}
    for m in missions.values():
        group = failure_class(m["reason"].get(method))
        if group and not m["success"].get(method):
            counts[group] = counts.get(group, 0) + 1
    return dict(sorted(counts.items(), key=lambda kv: -kv[1]))


def _rate(evals: list[dict[str, Any]], method: str) -> dict[str, Any]:
    """A method's successes over the missions; a run that failed fails every agent
    method, and leaves the oracles (which need the run's first view) unjudged."""
    judged = [e for e in evals if method not in ORACLES or method in e.get("methods", {})]
    ok = sum(_succeeded(e, method) for e in judged)
    steps = [e["methods"][method]["steps"] for e in judged if method in e.get("methods", {})
             and not e["methods"][method].get("no_pose")]
    return {"n": len(judged), "successes": int(ok),
            "success_rate": round(ok / len(judged), 4) if judged else 0.0,
            "ci95": list(wilson(int(ok), len(judged))),
            "steps_mean": round(float(np.mean(steps)), 3) if steps else None}


def _composite(evals: list[dict[str, Any]], method: str) -> dict[str, float | None]:
    """VPhotoBench-style scores in [0, 1], means over the judged missions: placement
    (1 at the placed object's target region, 0 half a frame or more from it; missions
    with a placement only), adherence (the share of checks passed), quality (1 minus
    the larger of the subject's hidden share and whether the frame cuts it); the
    composite is their mean."""
    placement, adherence, quality = [], [], []
    for e in evals:
        result = e.get("methods", {}).get(method)
        if not result or not result["frame"]:
            adherence.append(0.0)
            quality.append(0.0)
            continue
        frame = result["frame"]
        if frame["placement_error"] is not None:
            placement.append(1 - min(1.0, frame["placement_error"] / 0.5))
        checks = result["checks"]
        adherence.append(sum(checks.values()) / len(checks) if checks else 0.0)
        quality.append(1 - max(frame["occluded"], frame["cropped"]))
    parts = {"placement": placement, "adherence": adherence, "quality": quality}
    scores = {k: round(float(np.mean(v)), 4) if v else None for k, v in parts.items()}
    scores["composite"] = round(float(np.mean([v for v in scores.values() if v is not None])),
                                4) if any(v is not None for v in scores.values()) else None
    return scores


def photobench_markdown(pb: dict[str, Any]) -> str:
    def cell(r: dict[str, Any]) -> str:
        lo, hi = r["ci95"]
        return (f"{r['successes']}/{r['n']} ({100 * r['success_rate']:.0f}%, "
                f"{100 * lo:.0f}-{100 * hi:.0f})")

    ran = list(pb["methods"])
    f = pb["feasibility"]
    lines = ["# PhotoBench-Sim", "",
             f"Seed {pb['seed']}, commit {pb['commit']}: {pb['missions_run']} of "
             f"{pb['missions_defined']} missions, judged on the ground truth (judge v2). "
             f"Perception: {', '.join(pb['perception']) or 'unknown'} (`oracle`: the "
             "simulator's labels, an ablation). Cells: successes/n (rate, 95% Wilson "
             "interval).", "",
             f"Infeasible for this robot (oracle-reach found no pose execute would take, "
             "and the agent met none either): "
             f"{f['judged'] - f['feasible']} of {f['judged']} judged"
             + (f" ({', '.join(pb['infeasible'])})" if pb["infeasible"] else "")
             + f"; kept out of every rate below. **all**, the headline, is the feasible "
             f"missions less the moods ({f['moods']} missions, the `{MOOD}` row).", "",
             "| category | " + " | ".join(ran) + " | reflect - solve (points) |",
             "| --- |" + " --- |" * (len(ran) + 1)]
    for name, rates in [("**all**", pb["methods"]), *pb["categories"].items()]:
        key = "overall" if name == "**all**" else name
        gain = pb["reflect_gain_points"].get(key)
        lines.append(f"| {name} | " + " | ".join(cell(rates[m]) for m in ran)
                     + f" | {'-' if gain is None else f'{gain:+.1f}'} |")
    lines += ["", "Physical steps a mission (mean): " + ", ".join(
        f"{m} {r['steps_mean']:.2f}" for m, r in pb["methods"].items()
        if r["steps_mean"] is not None) + ".",
        f"Direct-6-DoF baselines: {pb['lmm_baselines']}.",
        "", "## Why solve+reflect failed", "",
        "| reason | missions |", "| --- | --- |",
        *(f"| {k} | {v} |" for k, v in pb["failure_classes"].get("solve+reflect", {}).items()),
        "", "## VPhotoBench-style composite (secondary)", "",
        "| method | placement | adherence | quality | composite |",
        "| --- | --- | --- | --- | --- |"]
    for m, s in pb["composite"].items():
        lines.append(f"| {m} | " + " | ".join("-" if s[k] is None else f"{s[k]:.2f}" for k in
                                              ("placement", "adherence", "quality", "composite"))
                     + " |")
    lines += _timing_lines(pb["timings"])
    lines += ["", "## Every mission", "",
              "| mission | category | family | instruction | solve | solve+reflect | why not |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for key, m in pb["missions"].items():
        mark = {True: "yes", False: "no"}
        lines.append(f"| {key} | {m['category']} | {m['family']} | {m['instruction']} | "
                     f"{mark[m['success'].get('solve', False)]} | "
                     f"{mark[m['success'].get('solve+reflect', False)]} | "
                     f"{m['reason'].get('solve+reflect') or ''} |")
    return "\n".join(lines) + "\n"


def write_results(out: Path, results: dict[str, Any]) -> list[Path]:
    """results.json, results.md and the figures of either suite; their paths."""
    from photoagent.rundir import atomic_write_text

    atomic_write_text(out / "results.json", json.dumps(results, indent=1))
    paths = [out / "results.json", out / "results.md"]
    if results["suite"] == "photobench":
        pb = results["suites"]["photobench"]
        atomic_write_text(out / "results.md", photobench_markdown(pb))
        groups = {c: {m: r["success_rate"] for m, r in rates.items()}
                  for c, rates in [("all", pb["methods"]), *pb["categories"].items()]}
        intervals = {c: {m: tuple(r["ci95"]) for m, r in rates.items()}
                     for c, rates in [("all", pb["methods"]), *pb["categories"].items()]}
        paths.append(bars(out / "success_by_category.png",
                           "PhotoBench-Sim success rate (95% Wilson intervals)", groups, 1.0,
                           intervals))
        composite = {k: {m: s[k] or 0.0 for m, s in pb["composite"].items()}
                     for k in ("placement", "adherence", "quality", "composite")}
        paths.append(bars(out / "composite.png", "VPhotoBench-style composite", composite,
                           1.0))
        sheet = contact_sheet(out, pb, out / "worst_missions.png")
        paths += [sheet] if sheet else []
        return paths
    atomic_write_text(out / "results.md", table1_markdown(results))
    if results["tasks"]:
        groups = {t: {m: r[m]["success_rate"] for m in r} for t, r in results["tasks"].items()}
        paths.append(bars(out / "success.png", "success rate by task", groups, 1.0))
    if results["scenarios"]:
        for metric in ("placement_error", "scale_error"):
            groups = {n: {"baseline": s["baseline"][metric], "final": s["final"][metric]}
                      for n, s in results["scenarios"].items()}
            top = max(v for g in groups.values() for v in g.values()) or 1.0
            paths.append(bars(out / f"scenarios_{metric}.png",
                               f"{metric.replace('_', ' ')} (lower is better)", groups, top))
    return paths
