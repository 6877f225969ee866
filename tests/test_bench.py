"""photoagent bench: the jobs a sweep plans (tasks x seeds, scenarios, shards), the tables
and results.json it writes from the evaluations, a real run judged by the truth, and the
Direct-6-DoF baselines against a scripted OpenAI-compatible server."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from photoagent.bench import lmm, plan, runner, tables
from photoagent.errors import InputError
from photoagent.rundir import load_artifact
from tests.chat_server import ChatServer, completion
from tests.conftest import ORACLE, TINY_WORLD

DEFS = plan.load_definitions()
STEPS = {"baseline": 0, "solve": 1, "solve+reflect": 1}


def test_jobs_cover_tasks_times_seeds_then_scenarios_and_shards_split_them():
    jobs = plan.plan_jobs(DEFS, ["easy", "hard"], 3, scenarios=True)
    assert [j.key for j in jobs[:4]] == ["easy-s00", "easy-s01", "easy-s02", "hard-s00"]
    assert len(jobs) == 6 + 8 and {j.scene for j in jobs[6:]} == set(DEFS["scenarios"])
    shards = [plan.plan_jobs(DEFS, ["easy", "hard"], 3, True, (k, 3)) for k in range(3)]
    assert sorted(j.key for s in shards for j in s) == sorted(j.key for j in jobs)
    with pytest.raises(InputError, match="unknown extreme"):
        plan.plan_jobs(DEFS, ["extreme"], 1, False)


def fake_eval(name: str, seed: int, passed: dict[str, bool], code: int = 0) -> dict:
    return {"job": {"kind": "task", "name": name, "scene": "banana", "seed": seed},
            "exit_code": code, "peak_memory_mb": 800.0 + seed,
            "seconds": {"reconstruct": 30.0 + seed},
            "methods": {m: {"checks": {"center banana": ok}, "steps": STEPS[m]}
                        for m, ok in passed.items()} if code == 0 else {}}


def test_results_json_has_the_documented_shape(tmp_path):
    (tmp_path / "evals").mkdir()
    runs = [fake_eval("easy", 0, {"baseline": False, "solve": True, "solve+reflect": True}),
            fake_eval("easy", 1, {"baseline": False, "solve": False, "solve+reflect": True}),
            fake_eval("easy", 2, {}, code=1)]
    for r in runs:
        (tmp_path / "evals" / f"easy-s{r['job']['seed']:02d}.json").write_text(json.dumps(r))
    results = tables.collect_table1(tmp_path, DEFS)
    easy = results["tasks"]["easy"]
    assert easy["solve+reflect"] == {"n": 3, "successes": 2, "success_rate": 0.6667,
                                     "steps_mean": 1.0, "steps_std": 0.0, "failed_runs": [2],
                                     "failed_checks": {}}
    assert easy["baseline"]["successes"] == 0 and easy["baseline"]["steps_mean"] == 0
    assert easy["solve"]["failed_checks"] == {"center banana": 1}
    assert results["peak_memory_mb"] == {"mean": 801.0, "max": 802.0}
    paths = tables.write_results(tmp_path, results)
    assert json.loads((tmp_path / "results.json").read_text()) == results
    table = (tmp_path / "results.md").read_text()
    assert "| easy | solve+reflect | 2/3 | 67% | 1.00 +- 0.00 |" in table
    assert "Runs that failed: easy seed 2" in table
    assert (tmp_path / "success.png") in paths


@pytest.fixture(scope="module")
def banana_run(tmp_path_factory):
    """One easy-task job run by the bench, tiny world model, no LMM."""
    out = tmp_path_factory.mktemp("bench")
    job = plan.Job("task", "easy", "banana", 3)
    runner.run_jobs([job], out, 1, TINY_WORLD + ORACLE)
    return out, job


def test_a_sweep_judges_each_method_by_the_truth_and_resumes(banana_run, monkeypatch):
    out, job = banana_run
    record = json.loads((out / "evals" / f"{job.key}.json").read_text())
    assert record["exit_code"] == 0, record.get("error")
    methods = record["methods"]
    assert set(methods) == {"baseline", "solve", "solve+reflect"}
    assert all(methods["solve+reflect"]["checks"].values())  # centred, whole
    from photoagent.artifacts import CaptureArtifact, ExecuteArtifact

    moves = load_artifact(out / "runs" / job.key, ExecuteArtifact).moves
    looked = sum(len(m["taken"]) for m in load_artifact(
        out / "runs" / job.key, CaptureArtifact).model_extra.get("more") or [])
    # Counted, not assumed: the motions and the views taken to look first.
    assert moves >= 1 and methods["solve+reflect"]["steps"] == moves + looked
    assert methods["solve"]["steps"] == 1 + looked
    assert record["peak_memory_mb"] > 100 and record["seconds"]["reconstruct"] > 0
    assert record["perception"] == "oracle"  # the sim backend's truth labels, said so
    assert tables.collect_table1(out, plan.load_definitions())["perception"] == ["oracle"]
    called = []
    monkeypatch.setattr(runner, "run_job", lambda *a: called.append(a))
    runner.run_jobs([job], out, 1, TINY_WORLD + ORACLE)
    assert called == []  # finished: skipped


def test_rejudge_judges_a_finished_run_again_without_running_it(banana_run, monkeypatch):
    """After a change to the judge: the evaluation is written anew from the run as it
    is, with the run's own record (its timings) kept."""
    out, job = banana_run
    path = out / "evals" / f"{job.key}.json"
    before = json.loads(path.read_text())
    path.write_text(json.dumps({**before, "judge": "v1", "methods": {
        m: {**r, "checks": {"stale": False}} for m, r in before["methods"].items()}}))
    monkeypatch.setattr(runner, "run_job", lambda *a: pytest.fail("the run ran again"))
    runner.rejudge([job], out, 1)
    after = json.loads(path.read_text())
    assert after["judge"] == "v2" and after["seconds"] == before["seconds"]
    assert after["methods"]["solve+reflect"]["checks"] == before["methods"]["solve+reflect"][
        "checks"]
    assert not (out / "pending" / f"{job.key}.json").exists()


def test_the_oracles_are_searched_once_per_mission_and_robot(banana_run, tmp_path,
                                                               monkeypatch):
    """Upper bounds depend on the mission and the robot, not on the agent: a second
    judgement of the same inputs reads them back; another check searches again."""
    from photoagent.artifacts import CaptureArtifact
    from photoagent.bench import judge, oracle
    from photoagent.sim.evaluate import true_cameras
    from photoagent.sim.scene import load_scene

    out, job = banana_run
    run = out / "runs" / job.key
    capture = load_artifact(run, CaptureArtifact)
    cameras = true_cameras(run, json.loads((run / capture.truth).read_text()))
    scene = load_scene(capture.scene, capture.seed)
    searched = []

    def search(scene, checks, K, reference, reach=None):
        searched.append(reach is not None)
        return {"found": False, "checks": {"visible banana": False}, "rendered": 1}

    monkeypatch.setattr(oracle, "oracle_search", search)
    checks = [["visible", "banana"]]
    first, kept = judge.upper_bounds(run, capture, scene, checks, cameras.lens,
                                     cameras.views[0], tmp_path)
    assert searched == [True, False] and not kept  # oracle-reach, then oracle-free
    again, kept = judge.upper_bounds(run, capture, scene, checks, cameras.lens,
                                     cameras.views[0], tmp_path)
    assert kept and again == first and searched == [True, False]
    judge.upper_bounds(run, capture, scene, [["full", "banana"]], cameras.lens,
                       cameras.views[0], tmp_path)
    assert searched == [True, False, True, False]


def test_direct_6dof_moves_the_arm_where_the_model_says(banana_run, tmp_path):
    """Against a scripted server: move 1 looks at the banana from above the table, move 2
    asks for a pose inside the table (refused by the safety checks, not a step), then the
    reflective model is satisfied."""
    from photoagent.artifacts import DetectionsArtifact

    out, job = banana_run
    run = tmp_path / "run"
    shutil.copytree(out / "runs" / job.key, run)
    banana = next(o for o in load_artifact(run, DetectionsArtifact).objects
                  if o.label == "banana")
    center = np.array(banana.center_world)
    above = {"position": (center + [0.35, 0.0, 0.25]).tolist(), "look_at": center.tolist(),
             "explanation": "in front of the banana, a little above", "score": 2,
             "done": False}
    inside = {**above, "position": (center - [0.0, 0.0, 0.2]).tolist(), "score": 4}
    done = {**above, "score": 5, "done": True}
    replies = [lambda body, a=a: completion(json.dumps(a)) for a in (above, inside, done)]
    with ChatServer(replies) as server:
        result_file = tmp_path / "direct.json"
        lmm.run_direct(run, result_file, True, [f"lmm.base_url={server.base_url}"])
    result = json.loads(result_file.read_text())
    assert [m["executed"] for m in result["moves"]] == [True, False]
    assert result["steps"] == 1 and "refused" in result["moves"][1]["note"]
    assert np.allclose(np.array(result["final_T_world_cam"])[:3, 3], above["position"],
                       atol=0.005)
    assert len(server.requests) == 3
    prompt = server.requests[1]["messages"][1]["content"][0]["text"]
    assert "in front of the banana" in prompt and "Move 2 of 3" in prompt


def test_the_adherence_judge_sees_both_photos_and_knows_which_is_final(banana_run, tmp_path):
    import base64

    out, job = banana_run
    run = out / "runs" / job.key
    final = base64.b64encode((run / "execute/photo.png").read_bytes()).decode()

    def pick_final(body: dict) -> dict:
        images = [c["image_url"]["url"] for c in body["messages"][1]["content"]
                  if c["type"] == "image_url"]
        assert len(images) == 2
        letter = "A" if images[0].endswith(final) else "B"
        return completion(json.dumps({"better": letter, "explanation": "centred"}))

    with ChatServer([pick_final]) as server:
        lmm.judge_pair(run, tmp_path / "judged.json", [f"lmm.base_url={server.base_url}"])
    verdict = json.loads((tmp_path / "judged.json").read_text())
    assert verdict["final_wins"] == 1.0 and verdict["better"] == verdict["final_is"]
