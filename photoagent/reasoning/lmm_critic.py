"""The LMM critic: the candidate view, the instruction and the criteria go to the model
(photoagent/reasoning/lmm.py) with the versioned critic prompt; it answers a 1-5 score
and a causal explanation, which the next candidates' prompts quote (Sec. III-D)."""

from __future__ import annotations

import json

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from photoagent.reasoning.lmm import LMM
from photoagent.reasoning.lmm_planner import load_prompt


class CriticAnswer(BaseModel):
    model_config = ConfigDict(extra="forbid")

    score: int = Field(ge=1, le=5)
    explanation: str = Field(description="what the change did, then the main fault")


class LMMCritic:
    def __init__(self, lmm: LMM, prompt: str, instruction: str, anchor: str,
                 criteria: dict) -> None:
        self.lmm = lmm
        self.system, self.user, self.prompt_sha256 = load_prompt(prompt)
        self.instruction, self.anchor = instruction, anchor
        self.criteria = json.dumps(criteria, indent=1)

    def judge(self, rgb: np.ndarray, change: str, previous: str | None) -> CriticAnswer:
        import cv2

        text = self.user.format(
            instruction=self.instruction, anchor=self.anchor, criteria=self.criteria,
            change="the current view x*" if change == "x*" else f"x* changed by {change}",
            previous=previous or "none (the first view)")
        png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1].tobytes()
        answer, _ = self.lmm.ask("critic", self.system, text, [png], CriticAnswer)
        return answer
