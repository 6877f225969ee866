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


# Words that say what kind of thing a photo is of: the test's own list, apart from the
# definitions' kinds, so that a phrasing said of the wrong kind of subject is caught.
_KIND_WORDS = {"person": ("portrait", "headshot", "smile", "selfie"),
               "vehicle": ("number plate", "licence plate", "license plate", "wheels",
                           "headlights", "bumper"),
               "animal": ("🐶", "🐱", "paw", "fur", "sleeping", "tail"),
               "building": ("from the street", "façade", "roof", "doorway")}


@pytest.mark.parametrize("seed", [0, 1])
def test_every_missions_instruction_fits_its_subjects_kind(seed):
    """Read with the subject's kind (a humanoid is a person; the definitions' kinds name
    the rest), no instruction asks for what only another kind has, and each names its
    objects with an article."""
    import re

    suite = {**SUITE, "seed": seed}
    for m in pb.draw_missions(suite):
        figure = any(o.label == m.names["A"] and o.shape == "humanoid" for o in m.scene.objects)
        assert m.kind == ("person" if figure else pb.kind_of(suite, m.names["A"])), m.id
        text = m.instruction.lower()
        for kind, words in _KIND_WORDS.items():
            said = [w for w in words if w in text]
            assert not said or m.kind == kind, (m.id, m.kind, said, m.instruction)
        for label in m.names.values():
            assert re.search(rf"\b(the|a|an)\s+(\w+\s+)?{re.escape(label)}\b", text), (
                m.id, m.instruction)


def test_a_phrasing_written_about_a_person_is_said_only_of_a_figure(tmp_path) -> None:
    cases = [{"text": "An up-close portrait of grandma.", "category": "shot_size",
              "expect": {"subject": "grandma", "shot": "close-up"}}]
    (tmp_path / "cases.yaml").write_text(yaml.safe_dump({"cases": cases}))
    suite = yaml.safe_load(pb.SUITE.read_text())
    suite["phrasings_from"] = "cases.yaml"
    (tmp_path / "suite.yaml").write_text(yaml.safe_dump(suite))
    meaning = pb.load_suite(tmp_path / "suite.yaml")["meanings"]["close-up"]
    assert meaning["kind_of"] == {"An up-close portrait of the {A}.": "person"}


def test_the_seed_draws_another_split_and_a_results_folder_keeps_one(tmp_path):
    dev, test = pb.draw_mission(SUITE, 5), pb.draw_mission({**SUITE, "seed": 1}, 5)
    assert dev.id == test.id and dev.scene != test.scene
    plan.plan_missions(tmp_path, {**SUITE, "seed": 1}, 2)
    assert json.loads((tmp_path / "suite.json").read_text())["seed"] == 1
    with pytest.raises(InputError, match="holds the missions of seed 1, not 0"):
        plan.plan_missions(tmp_path, SUITE, 2)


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


@pytest.mark.slow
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
    found = pb_oracle(mission, T0)
    assert found["found"], found
    objects = evaluate_pose(mission.scene, np.array(found["T_world_cam"]), K, T0)["objects"]
    assert all(judge_checks(mission.checks, objects).values())
    subject = mission.names["A"]
    contradiction = [["center", subject], ["top-down", subject], ["low-angle", subject]]
    assert not pb_oracle(mission, T0, contradiction)["found"]


def pb_oracle(mission: pb.Mission, T0: np.ndarray, checks=None, reach=None) -> dict:
    from photoagent.bench.oracle import oracle_search

    return oracle_search(mission.scene, checks or mission.checks, K, T0, reach)


def robot_at_start(mission: pb.Mission):
    """Oracle-reach's robot where the mission's scene puts it, the arm at home."""
    from photoagent.bench.reach import RobotStart, TrueReach
    from photoagent.sim.capture import start_base

    start = RobotStart(start_base(mission.scene), np.array(CONFIG["robot"]["home_joints"]))
    return TrueReach(mission.scene, CONFIG, start)


def test_oracle_reach_takes_only_poses_execute_would_take_in_the_true_world(all_missions):
    """A pose it finds passes the mission's checks on the truth; a pose outside the
    workspace box, one inside the table and one above the arm's reach are refused,
    whatever they show."""
    mission = next(m for m in all_missions if m.meaning == "centre" and m.family == "cup_can")
    T0 = first_view(mission)
    with robot_at_start(mission) as reach:
        found = pb_oracle(mission, T0, reach=reach)
        assert found["found"], found
        T = np.array(found["T_world_cam"])
        objects = evaluate_pose(mission.scene, T, K, T0)["objects"]
        assert all(judge_checks(mission.checks, objects).values())
        subject = mission.scene.capture.focus
        outside = g_look_at([2.3, 0.0, 1.0], subject)
        assert "workspace box" in reach.camera_refusal(outside)
        in_table = g_look_at([0.0, 0.0, mission.scene.support.height - 0.05], [1.0, 0.0, 0.5])
        assert "clearance" in reach.camera_refusal(in_table)
        assert "above the arm's reach" in reach.refusal(g_look_at([0.3, 0.0, 1.95], subject))


def g_look_at(eye: list[float], at) -> np.ndarray:
    from photoagent.geometry import look_at

    return look_at(np.array(eye, float), np.array(at, float))


def test_a_top_down_of_a_standing_person_is_for_a_flying_camera_not_this_robot(all_missions):
    mission = next(m for m in all_missions if m.category == "person")
    T0 = first_view(mission)
    over_the_head = [["top-down", mission.names["A"]]]
    assert pb_oracle(mission, T0, over_the_head)["found"]
    with robot_at_start(mission) as reach:
        reached = pb_oracle(mission, T0, over_the_head, reach)
    assert not reached["found"] and reached["refused"]["count"] == 0  # none even rendered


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
            "perception": "learned", "judge": "v2",
            "methods": {"baseline": method(False, 0), "solve": method(solve, 1),
                        "solve+reflect": method(reflect, 2),
                        "oracle-reach": {**method(oracle, 1), "frame": None},
                        "oracle-free": {**method(True, 1), "frame": None}}}


def test_photobench_results_have_the_documented_shape(tmp_path):
    """The headline is the feasible missions less the moods; an infeasible mission is
    listed and counted, a mood has its own row; the tables carry the seed and commit. A
    mission the agent met is feasible though the search found no pose (pb-000)."""
    (tmp_path / "evals").mkdir()
    (tmp_path / "missions").mkdir()
    cases = [("pb-000", "clutter", False, True, False), ("pb-001", "clutter", True, True, False),
             ("pb-002", "occlusion", False, False, False), ("pb-003", "layout", False, True, True)]
    for key, category, solve, reflect, mood in cases:
        (tmp_path / "evals" / f"{key}.json").write_text(json.dumps(
            fake_mission_eval(key, category, solve, reflect,
                              oracle=key not in ("pb-000", "pb-002"))))
        (tmp_path / "missions" / f"{key}.json").write_text(json.dumps(
            {"id": key, "category": category, "family": "cup_can", "meaning": "centre",
             "instruction": "Center the cup.", "names": {"A": "cup"}, "mood": mood,
             "checks": [["center", "cup"], ["full", "cup"]]}))
    found = tables.collect_photobench(tmp_path, 200, 1)
    assert found["missions_defined"] == 200 and found["perception"] == ["learned"]
    assert found["seed"] == 1 and found["commit"] != "unknown"
    reflect = found["methods"]["solve+reflect"]
    assert (reflect["n"], reflect["successes"], reflect["success_rate"]) == (2, 2, 1.0)
    assert reflect["ci95"] == list(tables.wilson(2, 2)) and reflect["steps_mean"] == 2.0
    assert found["categories"]["clutter"]["solve"] == {
        "n": 2, "successes": 1, "success_rate": 0.5, "ci95": list(tables.wilson(1, 2)),
        "steps_mean": 1.0}
    assert list(found["categories"])[-1] == "mood"
    assert found["categories"]["mood"]["solve+reflect"]["successes"] == 1
    assert found["categories"]["occlusion"]["solve"]["n"] == 0  # its one is infeasible
    assert found["reflect_gain_points"] == {"overall": 50.0, "clutter": 50.0,
                                            "occlusion": 0.0, "mood": 100.0}
    assert found["infeasible"] == ["pb-002"]
    assert found["feasibility"] == {"judged": 4, "feasible": 3, "oracle_reach": 2, "moods": 1}
    assert found["missions"]["pb-002"]["reason"]["solve+reflect"] == "failed: center cup"
    assert found["failure_classes"]["solve"] == {"photo fails: center": 1}
    assert found["failure_classes"]["solve+reflect"] == {}
    assert tables.failure_class("the run failed: error: run.yaml: the instruction 'x' names "
                                "'cup', but the learned backend found only: duck") == (
        "detect: a named object not found")
    assert found["composite"]["solve"]["adherence"] == pytest.approx(3 / 4, abs=1e-4)
    results = {"suite": "photobench", "suites": {"photobench": found}}
    paths = tables.write_results(tmp_path, results)
    assert json.loads((tmp_path / "results.json").read_text()) == results
    table = (tmp_path / "results.md").read_text()
    assert f"Seed 1, commit {found['commit']}" in table
    assert "| clutter | 0/2 (0%, 0-66) | 1/2 (50%, 9-91) | 2/2 (100%, 34-100)" in table
    assert "1 of 4 judged (pb-002)" in table
    for name in ("success_by_category.png", "composite.png", "worst_missions.png"):
        assert tmp_path / name in paths and (tmp_path / name).stat().st_size > 1000
    old = {**fake_mission_eval("pb-004", "edge", True, True), "judge": "v1"}
    (tmp_path / "evals" / "pb-004.json").write_text(json.dumps(old))
    with pytest.raises(InputError, match=r"1 missions \(pb-004\) were judged by another"):
        tables.collect_photobench(tmp_path, 200, 1)


@pytest.mark.slow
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
             "judge failed": ({**record("mission", 0, False), "judge_error": "x"}, False),
             "done": (record("task", 0, True), True)}
    for name, (content, expected) in cases.items():
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(content))
        assert runner.finished(path) is expected, name
    assert not runner.finished(tmp_path / "missing.json")


def smoke_results(successes: int, feasible: int = 11) -> dict:
    """A smoke run's suites.photobench: 12 missions, the first `feasible` feasible, the
    first `successes` met by solve+reflect."""
    missions = {f"pb-{i:03d}": {"feasible": i < feasible,
                                "success": {"solve+reflect": i < successes}}
                for i in range(12)}
    return {"seed": 0, "missions_run": 12, "missions": missions,
            "feasibility": {"judged": 12, "feasible": feasible, "oracle_reach": feasible,
                            "moods": 1}}


def test_the_smoke_check_fails_below_the_floor_and_on_another_oracle_count(tmp_path):
    from photoagent.bench import smoke

    expected = {"seed": 0, "missions": 12, "oracle_reach": 11, "solve_reflect_floor": 5}
    assert smoke.regressions(smoke_results(5), expected) == []
    assert smoke.agent_successes(smoke_results(12)) == 11  # the infeasible one not counted
    [below] = smoke.regressions(smoke_results(4), expected)
    assert "solve+reflect met 4 of the 11 feasible missions, below the floor of 5" in below
    [bound] = smoke.regressions(smoke_results(6, feasible=10), expected)
    assert "oracle-reach met 10 missions; the committed count is 11" in bound
    (tmp_path / "smoke.yaml").write_text("seed: 0\nmissions: 12\noracle_reach: 11\n")
    with pytest.raises(InputError, match="solve_reflect_floor"):
        smoke.load_expected(tmp_path / "smoke.yaml")
    committed = smoke.load_expected()
    assert committed["missions"] == SUITE["smoke"] and committed["seed"] == SUITE["seed"]


@pytest.mark.parametrize("page", ["benchmarks.md", "history.md"])
def test_the_docs_photobench_tables_are_copies_of_committed_results(page):
    """Each PhotoBench-Sim table in the docs follows its stamp (seed, commit), and the
    stamp and the table are a verbatim part of a results.md that `photoagent bench
    --collect` wrote, committed in data/benchmarks/results/."""
    root = plan.ROOT
    committed = [p.read_text() for p in (root / "data" / "benchmarks" / "results").glob("*.md")]
    lines = (root / "docs" / "pages" / page).read_text().splitlines()
    stamps = [i for i, line in enumerate(lines) if line.startswith("Seed ")
              and ", commit " in line and "judge v2" in line]
    assert stamps
    for i in stamps:
        table = next(j for j in range(i, len(lines)) if lines[j].startswith("|"))
        end = next(j for j in range(table, len(lines)) if not lines[j].startswith("|"))
        block = "\n".join(lines[i:end])
        assert any(block in text for text in committed), lines[i]


def test_tables_refuse_to_mix_runs_made_by_different_code(tmp_path):
    from photoagent.code_digest import package_digest

    evals = [{"code": "a" * 64}, {"code": "a" * 64}, {"code": "b" * 64}, {}]
    with pytest.raises(InputError, match=r"different code \(2 by aaaaaaaaaaaa, 1 by "
                                         r"bbbbbbbbbbbb, 1 by unknown\).*--mix-code"):
        tables.agent_code(tmp_path, evals, mix_code=False)
    assert tables.agent_code(tmp_path, evals, mix_code=True) == ["a" * 64, "b" * 64, "unknown"]
    assert tables.agent_code(tmp_path, evals[:2], mix_code=False) == "a" * 64
    assert len(package_digest("stages")) == 64
