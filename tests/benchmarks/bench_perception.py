"""Perception against the truth on the 11 scene files x 5 seeds, none seen in training:
the learned backend (the default model in data/models/perception) beside the `sim`
oracle, on the same captures.

For each truth object that some capture view sees by at least 200 pixels (the truth's
instance masks), the nearest unmatched detection whose centre lies within half the
object's largest side (at least 10 cm) is its match. Printed per backend: label accuracy
of the matched detections whose truth label names a kind of the object library
(labels compared through photoagent/vocabulary.py, so "mug" matches "cup"; a scene's
story names, such as the cabin that is an open box, are listed apart), the share of
truth objects missed, the facing error (median, 90th percentile) of matched objects that
have a front, the 3D centre error (median), the detections no visible truth object
matched (phantoms, or an object's second piece), the phantoms alone (no truth object
within 10 cm of the centre), and how often a label is right by its score. Where detect
finds nothing, every visible object of that capture is missed, and the capture is listed.

The captures are taken as a pipeline run takes them, with the default config's sensor
model and pose errors (a D435-class camera, the robot's believed poses); `--exact` takes
them with ideal sensing and true poses instead.

    python tests/benchmarks/bench_perception.py [--seeds 5] [--first-seed 0] [--exact]
        [--json OUT]

The usual seeds are 0-4; `--first-seed 100` takes five scene seeds no tuning has seen.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: tests.*

from photoagent.artifacts import DetectionsArtifact  # noqa: E402
from photoagent.config import load_config  # noqa: E402
from photoagent.errors import NothingDetected  # noqa: E402
from photoagent.rundir import RunSpec, load_artifact  # noqa: E402
from photoagent.sim.scene import scene_names  # noqa: E402
from photoagent.sim.synthetic import KIND_NAMES  # noqa: E402
from photoagent.vocabulary import same_object  # noqa: E402
from stages.registry import get_stage, run_stage  # noqa: E402
from tests.conftest import TINY_WORLD, detected_run, worker_pool  # noqa: E402

BACKENDS = ("learned", "sim")
MIN_TRUTH_PIXELS = 200


def measure(run: Path, spec: RunSpec, exact: bool) -> dict[str, list[dict]]:
    """Capture and a tiny world once, then detect with each backend; per backend, one
    record per visible truth object."""
    detected_run(run, spec, exact=exact)  # the sim oracle first
    truth = json.loads((run / "capture/truth/scene.json").read_text())
    pixels = np.zeros(len(truth["objects"]), int)
    for path in sorted((run / "capture/truth/instance").glob("*.png")):
        ids = cv2.imread(str(path), cv2.IMREAD_UNCHANGED).astype(int) - 1
        counts = np.bincount(ids[ids >= 0].ravel(), minlength=len(pixels))
        pixels = np.maximum(pixels, counts[:len(pixels)])
    visible = [o for o in truth["objects"] if pixels[o["index"]] >= MIN_TRUTH_PIXELS]
    out = {}
    for backend in BACKENDS:
        copy = run.parent / f"{run.name}-{backend}"
        shutil.copytree(run, copy)
        config = load_config(cli_overrides=[*TINY_WORLD, f"detect.backend={backend}"])
        try:
            run_stage(get_stage("detect"), copy, config, force=True)
            detected = load_artifact(copy, DetectionsArtifact).objects
        except NothingDetected:  # every visible object is missed
            detected = []
        out[f"{backend}-empty"] = not detected
        out[backend] = match(visible, detected)
        # what no visible truth object took: a phantom, or the second piece of one
        out[f"{backend}-extra"] = len(detected) - sum(r["found"] for r in out[backend])
        out[f"{backend}-phantom"] = [d.label for d in detected
                                     if phantom(d.center_world, truth["objects"])]
        # what detect dropped as no object of its own, and whether it was one
        found = None if not detected else load_artifact(copy, DetectionsArtifact)
        out[f"{backend}-dropped"] = [] if found is None else [
            {**d, "phantom": phantom(d["center_world"], truth["objects"]),
             "from_focus_m": float(np.linalg.norm(np.subtract(d["center_world"],
                                                              found.model_extra["focus_world"])))}
            for d in found.model_extra["dropped"]]
    return out


PHANTOM_M = 0.1


def phantom(center: list[float], truth: list[dict]) -> bool:
    """Whether a detection's centre lies more than PHANTOM_M from every truth object's
    box (seen or not): no object is there."""
    return all(np.linalg.norm(np.maximum(np.abs(np.subtract(center, t["center"]))
                                         - np.array(t["extent"]) / 2, 0)) > PHANTOM_M
               for t in truth)


def match(truth: list[dict], detected: list) -> list[dict]:
    """Greedy nearest matching of truth objects to detections (by centre distance)."""
    pairs = sorted((float(np.linalg.norm(np.subtract(d.center_world, t["center"]))), ti, di)
                   for ti, t in enumerate(truth) for di, d in enumerate(detected))
    taken_t, taken_d, found = set(), set(), {}
    for distance, ti, di in pairs:
        gate = max(0.5 * max(truth[ti]["extent"]), 0.1)
        if ti in taken_t or di in taken_d or distance > gate:
            continue
        taken_t.add(ti)
        taken_d.add(di)
        found[ti] = (di, distance)
    records = []
    for ti, t in enumerate(truth):
        record = {"label": t["label"], "found": ti in found}
        if ti in found:
            d = detected[found[ti][0]]
            record.update(detected=d.label, label_ok=same_object(d.label, t["label"]),
                          centre_error_m=found[ti][1], score=d.score,
                          confident=d.model_extra.get("confident", True))
            if t.get("facing_yaw_deg") is not None:
                record["facing_error_deg"] = (
                    None if d.facing_yaw_deg is None else
                    abs((d.facing_yaw_deg - t["facing_yaw_deg"] + 180) % 360 - 180))
        records.append(record)
    return records


def in_library(label: str) -> bool:
    """Whether a truth label names a kind the model knows; a scene's story names (a box
    called the robot's cabin, a panel called a backdrop) it cannot be asked to say."""
    return any(same_object(label, kind) for kind in KIND_NAMES)


def summary(records: list[dict]) -> dict[str, float | None]:
    found = [r for r in records if r["found"]]
    named = [r for r in found if in_library(r["label"])]
    facing = [r["facing_error_deg"] for r in found if "facing_error_deg" in r]
    facing = [180.0 if f is None else f for f in facing]  # no facing given: the worst
    centre = [r["centre_error_m"] for r in found]
    return {
        "truth_objects": len(records),
        "label_accuracy": round(sum(r["label_ok"] for r in named) / max(len(named), 1), 4),
        "labelled": len(named),
        "missed": round(1 - len(found) / max(len(records), 1), 4),
        "facing_median_deg": round(float(np.median(facing)), 1) if facing else None,
        "facing_p90_deg": round(float(np.percentile(facing, 90)), 1) if facing else None,
        "centre_median_m": round(float(np.median(centre)), 4) if centre else None,
    }


def calibration(records: list[dict]) -> str:
    """How often a label is right, by its score: the share right of the labels scored in
    each band, beside the band's mean score (a calibrated score matches it), and of those
    reported confident (detections.json `confident`) and unsure."""
    bands = []
    for low, high in ((0.0, 0.5), (0.5, 0.8), (0.8, 1.01)):
        band = [r for r in records if low <= r["score"] < high]
        if band:
            bands.append(f"score {low:.1f}-{min(high, 1.0):.1f}: {len(band)}, right "
                         f"{100 * np.mean([r['label_ok'] for r in band]):.0f}% "
                         f"(mean score {np.mean([r['score'] for r in band]):.2f})")
    unsure = [r for r in records if not r["confident"]]
    return ("labels by score: " + "; ".join(bands) + f"; reported unsure {len(unsure)}, of "
            f"them wrong {sum(not r['label_ok'] for r in unsure)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--exact", action="store_true",
                        help="capture with ideal sensing and true poses")
    parser.add_argument("--json", type=Path, help="write every record here")
    args = parser.parse_args()
    jobs = [(name, seed) for name in scene_names()
            for seed in range(args.first_seed, args.first_seed + args.seeds)]
    with tempfile.TemporaryDirectory() as tmp, worker_pool() as pool:
        root = Path(tmp)
        results = list(pool.map(measure, [root / f"{n}-s{s}" for n, s in jobs],
                                [RunSpec(scene=n, seed=s) for n, s in jobs],
                                [args.exact] * len(jobs)))
    model = json.loads((Path(__file__).resolve().parents[2] / "data/models/perception"
                        / "model.json").read_text())
    print(f"perception on {len(scene_names())} scene files x {args.seeds} seeds "
          f"({args.first_seed}-{args.first_seed + args.seeds - 1}) "
          f"(model trained {model['seconds']['total']:.0f} s on {model['data']['layouts']} "
          f"random layouts, no scene file); {'exact' if args.exact else 'sensed'} captures")
    for backend in BACKENDS:
        records = [r for result in results for r in result[backend]]
        s = summary(records)
        name = "sim (oracle)" if backend == "sim" else backend
        extra = sum(result[f"{backend}-extra"] for result in results)
        phantoms = [label for result in results for label in result[f"{backend}-phantom"]]
        print(f"  {name:<13} label accuracy {100 * s['label_accuracy']:5.1f}% of "
              f"{s['labelled']}, extra detections {extra} in {len(results)} captures "
              f"({len(phantoms) / len(results):.2f} phantoms a capture: no true object "
              f"within {100 * PHANTOM_M:.0f} cm), missed "
              f"{100 * s['missed']:4.1f}% of {s['truth_objects']}, facing median "
              f"{s['facing_median_deg']} deg / p90 {s['facing_p90_deg']} deg, centre median "
              f"{100 * s['centre_median_m']:.1f} cm")
        empty = [job for job, result in zip(jobs, results, strict=True)
                 if result[f"{backend}-empty"]]
        if empty:
            print("    found nothing in " + ", ".join(f"{n} seed {s}" for n, s in empty))
        story = sorted({f"{r['label']} -> {r['detected']}" for r in records
                        if r["found"] and not in_library(r["label"])})
        if story:
            print("    scene story names, not scored: " + ", ".join(story))
        wrong: dict[str, int] = {}
        for r in records:
            if r["found"] and not r["label_ok"] and in_library(r["label"]):
                key = f"{r['label']} -> {r['detected']}"
                wrong[key] = wrong.get(key, 0) + 1
        if wrong:
            print("    mislabelled: " + ", ".join(f"{k} x{v}" for k, v in
                                                   sorted(wrong.items(), key=lambda kv: -kv[1])))
        missed = sorted({r["label"] for r in records if not r["found"]})
        if missed:
            print(f"    missed kinds: {', '.join(missed)}")
        if phantoms:
            print("    phantoms: " + ", ".join(f"{k} x{phantoms.count(k)}"
                                             for k in sorted(set(phantoms))))
        dropped = [d for result in results for d in result.get(f"{backend}-dropped", [])]
        if dropped:
            print(f"    dropped as no object of its own: {len(dropped)}, of them phantoms "
                  f"{sum(d['phantom'] for d in dropped)}")
        print("    " + calibration([r for r in records if r["found"] and in_library(r["label"])]))
    if args.json:
        args.json.write_text(json.dumps({"jobs": jobs, "results": results}, indent=1))


if __name__ == "__main__":
    main()
