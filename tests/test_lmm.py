"""The openai backend against a local chat-completions server: images and the JSON schema
are sent, a malformed answer is retried, a refusal and timeouts end with a clear error,
every call is recorded, and a replayed run reproduces intent.json exactly."""

from __future__ import annotations

import base64
import json
import shutil

import cv2
import numpy as np
import pytest
from pydantic import BaseModel

from photoagent.artifacts import IntentArtifact
from photoagent.config import load_config
from photoagent.errors import InputError, LMMError
from photoagent.reasoning.lmm import LMM
from photoagent.rundir import load_artifact
from stages.registry import get_stage, run_stage
from tests.chat_server import ChatServer, completion


class Answer(BaseModel):
    word: str
    count: int


def lmm_conf(server: ChatServer, **changes) -> dict:
    conf = dict(load_config()["lmm"], base_url=server.base_url, model="test-model",
                backoff_s=0.01, timeout_s=1.0)
    conf.update(changes)
    return conf


def png() -> bytes:
    return cv2.imencode(".png", np.full((8, 8, 3), 127, np.uint8))[1].tobytes()


def test_a_malformed_answer_is_retried_and_every_call_recorded(tmp_path):
    replies = [lambda r: completion("not json at all"),
               lambda r: completion('{"word": "teddy", "count": 2}')]
    with ChatServer(replies) as server:
        lmm = LMM(lmm_conf(server), tmp_path / "lmm")
        answer, summary = lmm.ask("probe", "system text", "user text", [png()], Answer)
    assert answer == Answer(word="teddy", count=2) and summary["attempts"] == 2
    sent = server.requests[0]
    assert sent["response_format"]["type"] == "json_schema"
    assert sent["response_format"]["json_schema"]["schema"]["required"] == ["word", "count"]
    image = sent["messages"][1]["content"][1]["image_url"]["url"]
    assert base64.b64decode(image.split(",", 1)[1]) == png()
    records = sorted((tmp_path / "lmm").glob("*.json"))
    assert [json.loads(p.read_text())["attempt"] for p in records] == [1, 2]
    assert json.loads(records[0].read_text())["request"]["messages"][1]["content"][1][
        "image_url"]["url"].startswith("sha256:")


def test_a_refusal_is_final(tmp_path):
    with ChatServer([lambda r: completion(None, refusal="I cannot help with that.")]) as server:
        lmm = LMM(lmm_conf(server), tmp_path / "lmm")
        with pytest.raises(LMMError, match="refused: I cannot help with that"):
            lmm.ask("probe", "s", "u", [], Answer)
    assert len(server.requests) == 1


def test_timeouts_are_retried_a_bounded_number_of_times(tmp_path):
    with ChatServer([], hang_s=2.0) as server:
        lmm = LMM(lmm_conf(server, timeout_s=0.3, max_attempts=2), tmp_path / "lmm")
        with pytest.raises(LMMError, match="in 2 attempts: attempt 1: APITimeoutError"):
            lmm.ask("probe", "s", "u", [], Answer)
    errors = [json.loads(p.read_text())["error"] for p in sorted((tmp_path / "lmm").glob("*"))]
    assert len(errors) == 2 and all("Timeout" in e for e in errors)


def test_an_answer_wrong_for_the_scene_counts_as_malformed(tmp_path):
    def check(answer: Answer) -> None:
        if answer.count < 0:
            raise ValueError("count must be >= 0")

    replies = [lambda r: completion('{"word": "a", "count": -1}')] * 2
    with ChatServer(replies) as server:
        lmm = LMM(lmm_conf(server, max_attempts=2), tmp_path / "lmm")
        with pytest.raises(LMMError, match="malformed answer \\(count must be >= 0\\)"):
            lmm.ask("probe", "s", "u", [], Answer, check)


def intent_answer(anchor: str) -> str:
    return json.dumps({
        "reasoning": {
            "intent_scene_alignment": "A close-up of the teddy bear.",
            "diagnosis": {"anchor_choice": f"{anchor} is the subject",
                          "occlusions": "none", "distractions": "the mug on the left",
                          "correction": "move closer and centre the bear"},
            "constraints_2d": "centred, twice as large",
            "constraints_3d": "from the front, slightly above"},
        "anchor": anchor,
        "g": {"u": 0.5, "v": 0.45, "s": 1.6, "theta_deg": 0.0, "phi_deg": 15.0},
        "criteria": {"shot": "close-up", "target_fill": 0.75, "anchor_whole": True,
                     "in_frame": [anchor], "placements": [
                         {"object": anchor, "u": 0.5, "v": 0.45}]},
    })


def test_parse_intent_through_the_server_then_replayed_offline(scenes, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(scenes["teddy_lab"], run)
    instruction = "Give the teddy bear a close-up shot."
    replies = [lambda r: completion(intent_answer("bear_that_is_not_there")),
               lambda r: completion(intent_answer("teddy_bear_1"))]
    with ChatServer(replies) as server:
        config = load_config(cli_overrides=[
            "parse-intent.backend=openai", f"lmm.base_url={server.base_url}",
            "lmm.backoff_s=0.01", f"parse-intent.instruction={instruction}"])
        run_stage(get_stage("parse-intent"), run, config)
    sent = server.requests[1]
    assert "Intent-scene alignment" in sent["messages"][0]["content"]
    user_text = sent["messages"][1]["content"][0]["text"]
    assert instruction in user_text and '"teddy_bear_1"' in user_text
    first = load_artifact(run, IntentArtifact)
    assert first.backend == "openai" and first.anchor == "teddy_bear_1"
    assert first.g.s == 1.6 and first.model_extra["lmm"]["attempts"] == 2
    assert first.reasoning["diagnosis"]["distractions"] == "the mug on the left"

    config = load_config(cli_overrides=["parse-intent.backend=replay",
                                        f"parse-intent.instruction={instruction}"])
    run_stage(get_stage("parse-intent"), run, config)  # the server is gone
    replayed = load_artifact(run, IntentArtifact)
    fields = ("anchor", "g", "criteria", "reasoning", "anchor_point_world", "instruction")
    assert ({f: getattr(replayed, f) for f in fields}
            == {f: getattr(first, f) for f in fields})
    assert replayed.model_extra["lmm"]["replayed"] is True
    assert len(list((run / "parse-intent/lmm").glob("*.json"))) == 1  # kept for the next replay

    config = load_config(cli_overrides=["parse-intent.backend=replay",
                                        "parse-intent.instruction=Something else entirely."])
    with pytest.raises(InputError, match="no recorded answer for this 'parse-intent' request"):
        run_stage(get_stage("parse-intent"), run, config)
