"""PhotoBench-Sim: missions fixed by seed and redrawn (not jittered), physically sound
layouts, the oracle search judged by the truth, Wilson intervals, the suite's results
and figures, and the Ray executor writing the same results folder as -j."""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from photoagent.bench import missions as pb
from photoagent.bench import plan, runner, tables
from photoagent.config import load_config
from photoagent.errors import InputError
from photoagent.geometry import spherical_to_look_at
from photoagent.sim.capture import arc_views, camera_intrinsics
from photoagent.sim.evaluate import evaluate_pose, judge_checks
from photoagent.sim.world import SimWorld

SUITE = pb.load_suite()
CONFIG = load_config()
K = camera_intrinsics(CONFIG["camera"])


@pytest.fixture(scope="module")
def all_missions() -> list[pb.Mission]:
    return pb.draw_missions(SUITE)


def first_view(mission: pb.Mission) -> np.ndarray:
    """T_world_cam of the capture arc's first view (the baseline) of a mission."""
    x = arc_views(mission.scene, CONFIG["capture"])[0]
    return spherical_to_look_at(np.array(mission.scene.capture.focus), x, 0.0)


def test_two_hundred_missions_fixed_by_seed_cover_the_categories_and_vocabulary(all_missions):
    assert len(all_missions) == 200 and len({m.id for m in all_missions}) == 200
    again = pb.draw_mission(SUITE, 37)
    assert again == all_missions[37]  # the same mission on every draw
    assert set(Counter(m.category for m in all_missions).values()) <= {33, 34}
    assert len({m.family for m in all_missions}) == 11
    assert {m.meaning for m in all_missions} == set(SUITE["meanings"])
    by_meaning: dict[str, set[str]] = {}
    for m in all_missions:
        by_meaning.setdefault(m.meaning, set()).add(m.instruction.split(" the ")[0])
    assert all(len(v) >= 2 for v in by_meaning.values())  # several phrasings a meaning
    for m in all_missions:
        labels = [o.label for o in m.scene.objects]
        named = {c[1] for c in m.checks}
        assert all(labels.count(n) == 1 for n in named), m.id  # each names one object
        if m.category == "clutter":
            movable = [o for o in m.scene.objects if o.jitter and o.rests_on is None
                       and len(o.position) == 2]
            assert 3 <= len(movable) <= 10, m.id
        if m.category == "person":
            assert m.names["A"] == "person"


def test_meanings_take_the_evaluation_sets_phrasings_that_say_them_alone(tmp_path) -> None:
    cases = [  # only the first says the close-up alone, with its subject word for word
        {"text": "Get real close on the ladybug {now}!", "category": "shot_size",
         "expect": {"subject": "ladybug", "shot": "close-up"}},
        {"text": "A close-up of the kettle from above.", "category": "shot_size",
         "expect": {"subject": "kettle", "shot": "close-up", "phi": "top-down"}},
        {"text": "A close-up of his hat.", "category": "shot_size",
         "expect": {"subject": "hat", "shot": "close-up"}},
        {"text": "A tight shot of the teapots.", "category": "shot_size",
         "expect": {"subject": "teapot", "shot": "close-up"}},
        {"text": "Give the lamp a close-up shot.", "category": "shot_size",
         "expect": {"subject": "lamp", "shot": "close-up"}},  # a phrasing it has
    ]
    (tmp_path / "cases.yaml").write_text(yaml.safe_dump({"cases": cases}))
    suite = yaml.safe_load(pb.SUITE.read_text())
    suite["phrasings_from"] = "cases.yaml"
    (tmp_path / "suite.yaml").write_text(yaml.safe_dump(suite))
    before = suite["meanings"]["close-up"]["say"]
    after = pb.load_suite(tmp_path / "suite.yaml")["meanings"]["close-up"]["say"]
    assert after == [*before, "Get real close on the {A} {{now}}!"]  # braces escaped
    assert after[-1].format(A="mug") == "Get real close on the mug {now}!"
    suite["phrasings_from"] = "missing.yaml"
    (tmp_path / "suite.yaml").write_text(yaml.safe_dump(suite))
    with pytest.raises(InputError, match="phrasings_from"):
        pb.load_suite(tmp_path / "suite.yaml")


def test_layouts_are_redrawn_across_the_table_not_jittered(all_missions):
    bananas = [next(o for o in m.scene.objects if o.label == "banana") for m in all_missions
               if m.family == "banana"]
    xy = np.array([o.position for o in bananas])
    assert np.ptp(xy[:, 0]) > 0.6 and np.ptp(xy[:, 1]) > 0.3  # the table is 1.2 x 0.8
    assert np.ptp([o.yaw_deg for o in bananas]) > 270


def test_an_occluder_stands_between_the_capture_arc_and_the_subject(all_missions):
    for m in [m for m in all_missions if m.category == "occlusion"][:6]:
        board = next(o for o in m.scene.objects if o.label == "board")
        subject = next(o for o in m.scene.objects if o.label == m.names["A"])
        c = m.scene.capture
        el, az = math.radians(c.elevation_deg), math.radians(c.azimuth_deg)
        eye = np.array(c.focus[:2]) + c.radius * math.cos(el) * np.array(
            [math.cos(az), math.sin(az)])
        to_eye = eye - np.array(subject.position[:2])
        to_board = np.array(board.position[:2]) - np.array(subject.position[:2])
        assert to_board @ to_eye / (np.linalg.norm(to_board) * np.linalg.norm(to_eye)) > 0.99
        assert np.linalg.norm(to_board) < np.linalg.norm(to_eye)


def test_no_two_objects_of_a_mission_interpenetrate(all_missions):
    """Checked by pybullet, not by the generator's own circles: no two bodies of
    different objects standing on the support are more than 5 mm into each other."""
    for m in all_missions:
        with SimWorld(m.scene) as world:
            pb_, c = world.pb, world.client
            owners = [(i, b) for i, o in enumerate(world.objects) for b in o.bodies
                      if m.scene.objects[i].rests_on is None
                      and len(m.scene.objects[i].position) == 2]
            for i, a in owners:
                for j, b in owners:
                    if i < j:
                        points = pb_.getClosestPoints(a, b, 0.0, physicsClientId=c)
                        deepest = min((p[8] for p in points), default=0.0)
                        assert deepest > -0.005, (m.id, m.scene.objects[i].label,
                                                  m.scene.objects[j].label, deepest)


def test_the_oracle_finds_a_pose_the_judge_passes_and_rejects_a_contradiction(all_missions):
    mission = next(m for m in all_missions if m.meaning == "centre-and-place")
    T0 = first_view(mission)
    reference = evaluate_pose(mission.scene, T0, K, T0)["objects"]
    found = pb_oracle(mission, T0, reference)
    assert found["found"], found
    objects = evaluate_pose(mission.scene, np.array(found["T_world_cam"]), K, T0)["objects"]
    assert all(judge_checks(mission.checks, objects, reference).values())
    subject = mission.names["A"]
    contradiction = [["center", subject], ["top-down", subject], ["low-angle", subject]]
    assert not pb_oracle(mission, T0, reference, contradiction)["found"]


def pb_oracle(mission: pb.Mission, T0: np.ndarray, reference: dict, checks=None) -> dict:
    from photoagent.bench.oracle import oracle_search

    return oracle_search(mission.scene, checks or mission.checks, K, T0, reference)


def test_wilson_intervals():
    assert tables.wilson(0, 10) == (0.0, 0.2775)
    assert tables.wilson(10, 10) == (0.7225, 1.0)
    lo, hi = tables.wilson(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    assert tables.wilson(0, 0) == (0.0, 0.0)


def fake_mission_eval(key: str, category: str, solve: bool, reflect: bool,
                      oracle: bool = True, code: int = 0) -> dict:
    def method(ok: bool, steps: int) -> dict:
        return {"checks": {"center cup": ok, "full cup": True}, "steps": steps,
                "reason": None if ok else "failed: center cup",
                "frame": {"placement_error": 0.0 if ok else 0.2, "occluded": 0.1,
                          "cropped": 0.0}}

    return {"job": {"kind": "mission", "name": key, "scene": "x.yaml", "seed": 0,
                    "category": category},
            "exit_code": code, "peak_memory_mb": 900.0, "seconds": {"solve": 2.0},
            "perception": "learned",
            "methods": {"baseline": method(False, 0), "solve": method(solve, 1),
                        "solve+reflect": method(reflect, 2),
                        "oracle": {**method(oracle, 1), "frame": None}}}


def test_photobench_results_have_the_documented_shape(tmp_path):
    (tmp_path / "evals").mkdir()
    (tmp_path / "missions").mkdir()
    cases = [("pb-000", "clutter", False, True), ("pb-001", "clutter", True, True),
             ("pb-002", "occlusion", False, False)]
    for key, category, solve, reflect in cases:
        (tmp_path / "evals" / f"{key}.json").write_text(json.dumps(
            fake_mission_eval(key, category, solve, reflect, oracle=key != "pb-002")))
        (tmp_path / "missions" / f"{key}.json").write_text(json.dumps(
            {"id": key, "category": category, "family": "cup_can", "meaning": "centre",
             "instruction": "Center the cup.", "names": {"A": "cup"},
             "checks": [["center", "cup"], ["full", "cup"]]}))
    found = tables.collect_photobench(tmp_path, 200)
    assert found["missions_defined"] == 200 and found["perception"] == ["learned"]
    reflect = found["methods"]["solve+reflect"]
    assert (reflect["n"], reflect["successes"], reflect["success_rate"]) == (3, 2, 0.6667)
    assert reflect["ci95"] == list(tables.wilson(2, 3)) and reflect["steps_mean"] == 2.0
    assert found["categories"]["clutter"]["solve"] == {
        "n": 2, "successes": 1, "success_rate": 0.5, "ci95": list(tables.wilson(1, 2)),
        "steps_mean": 1.0}
    assert found["reflect_gain_points"] == {"overall": 33.3, "clutter": 50.0, "occlusion": 0.0}
    assert found["infeasible"] == ["pb-002"]
    assert found["missions"]["pb-002"]["reason"]["solve+reflect"] == "failed: center cup"
    assert found["failure_classes"]["solve+reflect"] == {"photo fails: center": 1}
    assert tables.failure_class("the run failed: error: run.yaml: the instruction 'x' names "
                                "'cup', but the learned backend found only: duck") == (
        "detect: a named object not found")
    assert found["composite"]["solve+reflect"]["adherence"] == pytest.approx(5 / 6, abs=1e-4)
    results = {"suite": "photobench", "suites": {"photobench": found}}
    paths = tables.write_results(tmp_path, results)
    assert json.loads((tmp_path / "results.json").read_text()) == results
    table = (tmp_path / "results.md").read_text()
    assert "| clutter | 0/2 (0%, 0-66) | 1/2 (50%, 9-91) | 2/2 (100%, 34-100)" in table
    assert "infeasible): pb-002" in table
    for name in ("success_by_category.png", "composite.png", "worst_missions.png"):
        assert tmp_path / name in paths and (tmp_path / name).stat().st_size > 1000


def test_ray_runs_a_job_into_the_same_results_folder(tmp_path):
    """A one-machine Ray cluster (Ray 2.60 dropped `local_mode`) runs the job's processes
    (a mission whose scene file is broken, so the run stops at once); its judge records
    why, as under -j."""
    import ray

    (tmp_path / "missions").mkdir()
    scene = tmp_path / "missions" / "pb-900.yaml"
    scene.write_text("name: [not, a, scene\n")
    (tmp_path / "missions" / "pb-900.json").write_text(json.dumps(
        {"id": "pb-900", "instruction": "Center the cup.", "checks": [["center", "cup"]]}))
    job = plan.Job("mission", "pb-900", str(scene), 0, "layout")
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        runner.run_jobs([job], tmp_path, 1, [], executor="ray")
    finally:
        ray.shutdown()
    record = json.loads((tmp_path / "evals" / "pb-900.json").read_text())
    assert record["exit_code"] != 0 and "pb-900.yaml" in record["reason"]
    assert "methods" not in record  # nothing was captured, so nothing is judged


def test_the_bench_cli_plans_the_suite_and_rejects_an_unknown_one(tmp_path):
    from stages.cli import app

    result = CliRunner().invoke(app, ["bench", str(tmp_path), "--suite", "photobench",
                                      "--missions", "3", "--collect"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "missions").glob("*.json")) == [
        "pb-000.json", "pb-001.json", "pb-002.json"]
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["suites"]["photobench"]["missions_defined"] == 200
    result = CliRunner().invoke(app, ["bench", str(tmp_path), "--suite", "table2"])
    assert result.exit_code != 0 and "expected one of table1, photobench" in result.output


def test_a_mission_the_agent_failed_is_finished_a_crashed_one_is_not(tmp_path):
    def record(kind: str, code: int, judged: bool) -> dict:
        return {"job": {"kind": kind}, "exit_code": code,
                **({"methods": {"baseline": {}}} if judged else {})}

    cases = {"refused": (record("mission", 1, True), True),
             "stopped before capture": (record("mission", 1, False), False),
             "killed": (record("mission", -9, True), False),
             "table1 run failed": (record("task", 1, False), False),
             "done": (record("task", 0, True), True)}
    for name, (content, expected) in cases.items():
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(content))
        assert runner.finished(path) is expected, name
    assert not runner.finished(tmp_path / "missing.json")
