"""Pictures people look at: contact sheets, bar charts, and the run report
(report.html), one self-contained page (images inline, no scripts, no network) that
reads whatever stages a run has finished: the instruction, the baseline and final
photos side by side, the detection overlay, the intent and its reasoning, the
reflection contact sheet, the execution and the stage timings."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.artifacts import PIPELINE_ARTIFACTS

REPORT = "report.html"


def contact_sheet(
    tiles: list[tuple[str, np.ndarray]], columns: int = 4, tile_width: int = 320
) -> np.ndarray:
    """Tile labelled RGB images [H, W, 3] into one RGB image, each scaled to `tile_width`."""
    import cv2

    if not tiles:
        raise ValueError("contact_sheet: no images")
    h0, w0 = tiles[0][1].shape[:2]
    tile_height = round(tile_width * h0 / w0)
    cells = []
    for label, rgb in tiles:
        cell = cv2.resize(rgb, (tile_width, tile_height), interpolation=cv2.INTER_AREA)
        cv2.rectangle(cell, (0, 0), (tile_width, 22), (255, 255, 255), -1)
        cv2.putText(cell, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                    cv2.LINE_AA)
        cells.append(cell)
    while len(cells) % columns:
        cells.append(np.full_like(cells[0], 255))
    rows = [np.hstack(cells[i:i + columns]) for i in range(0, len(cells), columns)]
    return np.vstack(rows)


def write_report(run_dir: Path) -> Path:
    """Write run_dir/report.html from the artifacts present (atomically); its path."""
    from photoagent.rundir import atomic_write_text

    path = run_dir / REPORT
    atomic_write_text(path, render_report(run_dir))
    return path


def render_report(run_dir: Path) -> str:
    import yaml

    spec_file = run_dir / "run.yaml"
    spec = yaml.safe_load(spec_file.read_text()) if spec_file.exists() else {}
    a = {name: _json(run_dir / cls.FILE) for name, cls in PIPELINE_ARTIFACTS.items()}
    intent, execute, reflect = a["parse-intent"], a["execute"], a["reflect"]
    instruction = (intent or {}).get("instruction") or spec.get("instruction") or ""
    parts = [f"<h1>{_e(instruction) or 'PhotoAgent run'}</h1>",
             f"<p class=meta>{_e(str(run_dir))} &middot; {_e(_captured_from(spec, a['capture']))}"
             "</p>",
             _photos(run_dir, execute, reflect), _detections(run_dir, a["detect"]),
             _sequence(run_dir, intent, execute), _intent(intent),
             _within_reach(a["solve"], reflect), _reflection(run_dir, reflect),
             _coverage(run_dir, a["solve"], reflect), _execution(run_dir, execute),
             _timings(a)]
    return _PAGE.format(title=_e(instruction or "PhotoAgent run"), body="\n".join(parts))


def _json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def _e(text: Any) -> str:
    return html.escape(str(text))


def _image(path: Path, alt: str, max_side: int = 960) -> str:
    """The image inline as a JPEG data URI (PNG photos would make the page heavy)."""
    import cv2

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        return f"<p class=missing>{_e(alt)}: missing ({_e(path.name)})</p>"
    scale = max_side / max(bgr.shape[:2])
    if scale < 1:
        bgr = cv2.resize(bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 88])
    uri = "data:image/jpeg;base64," + base64.b64encode(data.tobytes()).decode()
    return f'<img src="{uri}" alt="{_e(alt)}">'


def _figure(run_dir: Path, rel: str | None, caption: str) -> str:
    if not rel:
        return f"<figure><p class=missing>not taken</p><figcaption>{_e(caption)}"\
               "</figcaption></figure>"
    return f"<figure>{_image(run_dir / rel, caption)}<figcaption>{_e(caption)}</figcaption>"\
           "</figure>"


def _photos(run_dir: Path, execute: dict | None, reflect: dict | None) -> str:
    if execute is None:
        if reflect is None:
            return "<section><h2>Photos</h2><p class=missing>not executed yet</p></section>"
        return ("<section><h2>Photos</h2><div class=pair>"
                + _figure(run_dir, "capture/rgb/0000.png", "baseline: the first captured view")
                + _figure(run_dir, reflect["chosen"]["image"],
                          "reflect's choice in the world model (not executed yet)")
                + "</div></section>")
    final = execute.get("photo")
    caption = (f"PhotoAgent: the photo at the reached pose ({execute['driver']} arm)"
               if final else "dry run: nothing moved, no photo")
    if not final and reflect is not None:
        final, caption = reflect["chosen"]["image"], "dry run: reflect's choice, world model"
    return ("<section><h2>Photos</h2><div class=pair>"
            + _figure(run_dir, execute.get("baseline"), "baseline: the first captured view")
            + _figure(run_dir, final, caption) + "</div></section>")


def _detections(run_dir: Path, detect: dict | None) -> str:
    if detect is None:
        return ""
    rows = "".join(f"<tr><td>{_e(o['id'])}</td><td>{_e(_label(o))}</td>"
                   f"<td>{o['score']:.2f}</td><td>{_e(_fmt(o['center_world']))}</td></tr>"
                   for o in detect["objects"])
    search = detect.get("search") or {}
    if search.get("needed"):
        rows += f"<tr><td colspan=4>looking again: {_e(search['statement'])}</td></tr>"
    return ("<section><h2>Detections</h2><div class=pair>"
            + _figure(run_dir, detect.get("overlay"), f"{detect.get('backend', '')} detections"
                      f" in view {detect.get('view', 0)}")
            + "<table><tr><th>id</th><th>label</th><th>score</th><th>centre (world, m)</th>"
            f"</tr>{rows}</table></div></section>")


def _label(o: dict) -> str:
    """A detection's label; an unsure one with a question mark and its candidates."""
    if o.get("confident", True):
        return o["label"]
    return f"{o['label']}? (" + ", ".join(f"{c['label']} {c['score']:.2f}"
                                          for c in o.get("label_candidates", [])) + ")"


def _fmt(values: list[float]) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in values) + ")"


def _sequence(run_dir: Path, intent: dict | None, execute: dict | None) -> str:
    """A follow-up's runs in order: each earlier photo with the words that made it, then
    this run's."""
    refinement = (intent or {}).get("refinement")
    if not refinement:
        return ""
    steps = []
    for step in refinement.get("chain", []):
        earlier = Path(step["run"])
        words = step.get("words") or (intent or {}).get("instruction", "")
        photo = earlier / step["photo"] if step.get("photo") else None
        steps.append(f"<figure>{_image(photo, words) if photo and photo.exists() else ''}"
                     f"<figcaption>{_e(words)} ({_e(str(earlier))})</figcaption></figure>")
    mine = (execute or {}).get("photo")
    steps.append(_figure(run_dir, mine, f"{refinement['words']} (this run)"))
    return ("<section><h2>Follow-ups</h2><div class=pair>" + "".join(steps)
            + "</div></section>")


def _intent(intent: dict | None) -> str:
    if intent is None:
        return ""
    g = intent["g"]
    r = intent.get("reasoning") or {}
    if isinstance(r, str):  # a follow-up's, or an LMM's free text
        r = {"intent_scene_alignment": r}
    diagnosis = r.get("diagnosis") or {}
    items = [("intent and scene", r.get("intent_scene_alignment")),
             *((f"diagnosis: {k.replace('_', ' ')}", v) for k, v in diagnosis.items()),
             ("2D constraints", r.get("constraints_2d")),
             ("3D constraints", r.get("constraints_3d"))]
    reasoning = "".join(f"<dt>{_e(k)}</dt><dd>{_e(v)}</dd>" for k, v in items if v)
    notes = "".join(f"<li>{_e(n)}</li>" for n in intent.get("notes", []))
    return (f"<section><h2>Intent ({_e(intent.get('backend', ''))})</h2>"
            f"<p>anchor <b>{_e(intent['anchor'])}</b>; g = (u* {g['u']:.2f}, v* {g['v']:.2f},"
            f" s {g['s']:.2f}, theta {g['theta_deg']:.0f} deg, phi {g['phi_deg']:.0f} deg)</p>"
            f"<dl>{reasoning}</dl>" + (f"<ul class=notes>{notes}</ul>" if notes else "")
            + "</section>")


def _captured_from(spec: dict, capture: dict | None) -> str:
    """What the views came from: the capture's own record (a sim scene, or the folder or
    camera it read), else run.yaml's source, then its scene (a run.yaml made by `init` for
    the default scene keeps `scene` when a later command gives a source)."""
    if capture is not None:
        source = capture.get("source") or "sim"
        return (capture.get("scene") or "sim") if source == "sim" else source
    return spec.get("source") or spec.get("scene") or "no capture yet"


def _reflection(run_dir: Path, reflect: dict | None) -> str:
    if reflect is None:
        return ""
    chosen = reflect["chosen"]
    return (f"<section><h2>Reflection ({_e(reflect.get('critic', ''))} critic)</h2>"
            f"<p>score {reflect.get('initial_score') or 0:.2f} &rarr; {chosen['score']:.2f} "
            f"in {len(reflect['iterations'])} iteration(s); stopped: "
            f"{_e(reflect.get('stopped', ''))}. Chosen: {_e(chosen['explanation'])}</p>"
            + _gate(reflect.get("gate"))
            + _figure(run_dir, reflect.get("sheet"), "one row per iteration, the best outlined")
            + "</section>")


def _gate(gate: dict | None) -> str:
    """Whether reflect kept solve's view, and why the better-ranked candidates were refused
    (reflect.json `gate`, v2)."""
    if not gate:
        return ""
    refused = [d for d in gate["decisions"] if d["outcome"] == "refused"]
    traded = next((d["reason"] for d in gate["decisions"]
                   if d["outcome"] == "chosen" and d["reason"]), "")
    head = ("Solve's view kept" if gate["kept_solve"] else
            f"<strong>A view the gate refused was {_e(traded)}</strong>" if traded else
            f"A candidate beat solve's view by at least {gate['margin']:.2f}")
    return (f"<p>{head}; {len(refused)} better-ranked candidate(s) refused"
            + (": " + "; ".join(_e(f"{d['change']}: {d['reason']}") for d in refused[:5])
               if refused else "") + ".</p>")


def _within_reach(solve: dict | None, reflect: dict | None) -> str:
    """What the photo trades of the worded view because the robot cannot take it
    (solve.json's `tradeoff`), and what reflect refused for the path (reflect.json's
    `refused`)."""
    tradeoff = (solve or {}).get("tradeoff") or {}
    refused = (reflect or {}).get("refused") or []
    if tradeoff.get("worded_view_met", True) and not refused:
        return ""
    parts = []
    if not tradeoff.get("worded_view_met", True):
        parts.append("<p><strong>The worded view is out of the robot's reach; the photo is "
                     f"taken from the best view within it.</strong> {_e(tradeoff['statement'])}"
                     "</p>")
    if refused:
        which = "candidates were" if len(refused) > 1 else "candidate was"
        parts.append(f"<p>Reflect's best {which} refused for the path, and the next best "
                     "taken: "
                     + "; ".join(_e(f"{r['change']}: {r['reason']}") for r in refused) + "</p>")
    return f"<section><h2>Within reach</h2>{''.join(parts)}</section>"


def _coverage(run_dir: Path, solve: dict | None, reflect: dict | None) -> str:
    """Where the world model can be trusted: the coverage of T* (reflect's, else solve's)
    and of T0, whether the instruction was met inside covered space or plainly that it
    could not be, and the next-best views solve proposes to capture."""
    solved = (solve or {}).get("coverage") or {}
    if not solved.get("enabled"):
        return ""
    reflected = ((reflect or {}).get("coverage") or {})
    final = reflected if reflected.get("enabled") else solved
    share, least = final["T_star"]["share"], solved["min_share"]
    met = share >= least
    verdict = (f"met inside covered space: {share:.0%} of T*'s frame was seen by at least "
               f"{solved['min_views']} capture views (needed {least:.0%})" if met else
               f"T* lies partly outside covered space: {share:.0%} of its frame was seen by "
               f"at least {solved['min_views']} capture views, below {least:.0%}; what the "
               "world model shows there was not seen enough to trust")
    look = (solve or {}).get("look_first") or {}
    if look.get("statement"):
        verdict += f". {look['statement']}"
    figures = _figure(run_dir, final.get("figure"), f"T*: coverage {share:.0%} (amber: "
                      "one view saw it, red: none)")
    if solved.get("figure_T0"):
        figures += _figure(run_dir, solved["figure_T0"],
                           f"T0, as solved: coverage {solved['T0']['share']:.0%}")
    rows = "".join(f"<tr><td>{i + 1}</td><td>{_e(_fmt(v['camera_world']))}</td>"
                   f"<td>{_e(v['why'])}</td><td>{v['coverage_after']:.0%}</td></tr>"
                   for i, v in enumerate(solved.get("next_best_views", [])))
    views = ("<p>Capture these next (<code>photoagent capture RUN --more</code>), then rerun:"
             "</p><table><tr><th>#</th><th>camera (world, m)</th><th>view</th>"
             f"<th>T*'s coverage after</th></tr>{rows}</table>" if rows and not met else "")
    return (f"<section><h2>Coverage</h2><p><strong>{_e(verdict)}</strong></p>"
            f"<div class=pair>{figures}</div>{views}</section>")


def _execution(run_dir: Path, execute: dict | None) -> str:
    if execute is None:
        return ""
    if execute.get("guidance"):
        return _handheld(run_dir, execute)
    if execute["dry_run"]:
        outcome = "dry run: every waypoint validated, nothing moved (add --yes to move)"
    else:
        outcome = (f"reached within {1000 * execute['pos_err_m']:.3f} mm and "
                   f"{execute['rot_err_deg']:.4f} deg")
    rows = "".join(
        f"<tr><td>{w['waypoint']}</td><td>{_e(_fmt(w['camera_m']))}</td>"
        f"<td>{_clearance(w['clearance_m'])}</td>"
        f"<td>{_e(w.get('validation', ''))}</td></tr>" for w in execute.get("waypoints", []))
    planned = ""
    if execute.get("trajectory"):
        t = execute["trajectory"]
        planned = (f"<p>{_e(t['planner'])}: {t['states']} states, {t['duration_s']:.2f} s "
                   f"within the joint limits, {t['samples']} samples checked</p>"
                   + _figure(run_dir, execute.get("path_figure"), "the planned path"))
    return (f"<section><h2>Execution ({_e(execute['driver'])} arm)</h2><p>{_e(outcome)}</p>"
            f"{planned}<table><tr><th>waypoint</th><th>camera (world, m)</th>"
            f"<th>clearance</th><th>validation</th></tr>{rows}</table></section>")


def _handheld(run_dir: Path, execute: dict) -> str:
    """No arm: where to stand in words and numbers, the preview at T* and the map."""
    g = execute["guidance"]
    unit = "m" if g["unit"] == "m" else "d"
    rows = "".join(f"<tr><td>{name}</td><td>{g[key]:+.2f} {u}</td></tr>"
                   for name, key, u in (("right", "right", unit), ("forward", "forward", unit),
                                        ("up", "up", unit),
                                        ("turn right", "turn_right_deg", "deg"),
                                        ("tilt up", "tilt_up_deg", "deg")))
    return ("<section><h2>Execution (handheld: no arm)</h2>"
            f"<p><strong>{_e(g['text'])}</strong></p>"
            "<table><tr><th>from the first photo's camera</th><th></th></tr>"
            f"{rows}</table><div class=pair>"
            + _figure(run_dir, execute.get("preview"), "the world model's view from there (T*)")
            + _figure(run_dir, execute.get("map"), "top view: the capture's cameras, the "
                      "first photo (blue), the subject (star) and where to stand (red)")
            + "</div></section>")


def _clearance(metres: float | None) -> str:
    return "" if metres is None else f"{100 * metres:.1f} cm"


def _timings(artifacts: dict[str, dict | None]) -> str:
    rows, total = [], 0.0
    for name, data in artifacts.items():
        if data is None:
            rows.append(f"<tr><td>{name}</td><td class=missing>not run</td></tr>")
            continue
        total += data.get("seconds", 0.0)
        rows.append(f"<tr><td>{name}</td><td>{data.get('seconds', 0.0):.1f} s</td></tr>")
    return ("<section><h2>Stage timings</h2><table><tr><th>stage</th><th>time</th></tr>"
            + "".join(rows) + f"<tr><th>total</th><th>{total:.1f} s</th></tr></table>"
            "</section>")


_PAGE = """<!doctype html>
<html lang=en><head><meta charset=utf-8><title>{title}</title>
<style>
body {{ font: 15px/1.45 system-ui, sans-serif; margin: 24px auto; max-width: 1280px;
       color: #222; padding: 0 16px; }}
h1 {{ font-size: 24px; margin-bottom: 2px; }} h2 {{ font-size: 18px; margin-top: 28px; }}
.meta {{ color: #666; margin-top: 0; }}
.pair {{ display: flex; gap: 16px; align-items: flex-start; flex-wrap: wrap; }}
figure {{ margin: 0; flex: 1 1 480px; }} img {{ width: 100%; border: 1px solid #ccc; }}
figcaption {{ color: #555; font-size: 13px; }}
table {{ border-collapse: collapse; font-size: 13px; }}
td, th {{ border-bottom: 1px solid #ddd; padding: 3px 10px; text-align: left; }}
dt {{ font-weight: 600; margin-top: 6px; }} dd {{ margin-left: 16px; }}
.missing {{ color: #a33; }} .notes {{ color: #555; font-size: 13px; }}
</style></head><body>
{body}
</body></html>
"""
