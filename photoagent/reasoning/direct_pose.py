"""The Direct-6-DoF baselines of Sec. IV-A: the LMM sees the camera's current photo, the
instruction, the detected objects and the camera pose, and answers the next pose itself
(a position and a point to look at; look-at keeps the camera level). The arm executes it
through the safety checks and the new photo is the next observation, within a budget of
moves. With reflection the model also scores the photo it sees (1-5, why) and may stop
when satisfied; its words go into the next prompt."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from photoagent.geometry import camera_center, look_at
from photoagent.reasoning.lmm import LMM
from photoagent.reasoning.lmm_planner import load_prompt

PROMPT = "direct_pose.v1"


class PoseAnswer(BaseModel):
    model_config = ConfigDict(extra="forbid")

    position: list[float] = Field(min_length=3, max_length=3, description="camera, world m")
    look_at: list[float] = Field(min_length=3, max_length=3, description="world point, m")
    explanation: str


class ReflectivePoseAnswer(PoseAnswer):
    score: int = Field(ge=1, le=5, description="how well the current photo answers it")
    done: bool = Field(description="true: keep the current photo, do not move")


@dataclass
class Move:
    T_world_cam: np.ndarray  # asked for
    executed: bool  # False: the safety checks refused it (no physical step)
    note: str  # the model's explanation, or why it was refused


def direct_6dof(lmm: LMM, instruction: str, objects: list[dict[str, Any]], robot,
                check_and_move, photo: np.ndarray, reflection: bool, budget: int = 3
                ) -> list[Move]:
    """Run the loop on a connected robot. `check_and_move(T)` validates and executes a
    pose (raising safety.Refused when it cannot); `photo` is the first observation."""
    import cv2

    from photoagent.robots.safety import Refused

    system, user, _ = load_prompt(PROMPT)
    schema = ReflectivePoseAnswer if reflection else PoseAnswer
    moves: list[Move] = []
    feedback = "This is the first photo."
    for step in range(1, budget + 1):
        T_now = robot.camera_pose()
        text = user.format(
            instruction=instruction, objects=json.dumps(objects, indent=1), step=step,
            budget=budget, position=np.round(camera_center(T_now), 3).tolist(),
            forward=np.round(T_now[:3, 2], 3).tolist(),
            feedback=feedback + (" Score the current photo and say done when it already "
                                 "answers the instruction." if reflection else ""))
        png = cv2.imencode(".png", cv2.cvtColor(photo, cv2.COLOR_RGB2BGR))[1].tobytes()
        answer, _ = lmm.ask(f"direct-{'reflect-' if reflection else ''}{step}", system, text,
                            [png], schema)
        if reflection and answer.done:
            break
        T = look_at(np.array(answer.position, float), np.array(answer.look_at, float))
        try:
            check_and_move(T)
        except Refused as e:
            moves.append(Move(T, False, str(e)))
            feedback = f"Your last pose was refused, nothing moved: {e}"
            continue
        photo = robot.capture()
        moves.append(Move(T, True, answer.explanation))
        feedback = (f"You moved there ({answer.explanation}); this is the new photo."
                    + (f" Your score of the previous photo: {answer.score}."
                       if reflection else ""))
    return moves
