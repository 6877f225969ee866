"""The offline planner's reasoning in the sections of the Sec. III-B prompt (intent and
scene, diagnosis, 2D and 3D constraints), from what it read and chose."""

from __future__ import annotations

from photoagent.artifacts import Constraints, DetectedObject
from photoagent.geometry import Spherical
from photoagent.reasoning.intent import Diagnosis, Reasoning
from photoagent.reasoning.reading import Filled
from photoagent.reasoning.solver import AnchorFrame
from photoagent.reasoning.subjects import Subject


def reasoning_prose(instruction: str, subject: Subject, others: list[DetectedObject],
               slots: dict[str, Filled], placed: dict[str, Filled], g: Constraints,
               x: Spherical, frame: AnchorFrame, shot: str, place: str, blocked: float,
               view_notes: list[str], has_front: bool) -> Reasoning:
    anchor = subject.anchor
    if len(subject.members) > 1:
        who = f"the group {', '.join(o.id for o in subject.members)}"
    else:
        who = anchor.id
    alignment = (f"'{instruction}' asks for a {shot} of {who} ({subject.named})"
                 + (f"; not among the detections: {', '.join(subject.not_found)}"
                    if subject.not_found else ""))
    in_view = [o.id for o in others if o.in_reference_view]
    words = "; ".join(slots[k].why for k in ("shot", "phi_deg", "theta_deg", "place")
                      if k in slots) or "no composition words: the defaults"
    diagnosis = Diagnosis(
        anchor_choice=f"{anchor.id} ({anchor.label}) is the principal subject: "
                      f"{subject.named}",
        occlusions=(f"{blocked:.0%} of the sight lines from the worded view to the anchor "
                    "are blocked" if blocked > 0 else "nothing found in the way of the "
                    "worded view (sight lines to the anchor's box, the captured depth)"),
        distractions=("also in the first view: " + ", ".join(in_view)) if in_view
        else "nothing else in the first view",
        correction=words + "".join(f"; {oid} goes to the {f.value} ({f.why})"
                                   for oid, f in placed.items())
        + "".join(f"; {note}" for note in view_notes[1 if blocked > 0 else 0:]),
    )
    return Reasoning(
        intent_scene_alignment=alignment,
        diagnosis=diagnosis,
        constraints_2d=(f"anchor at ({g.u:.2f}, {g.v:.2f}) ({place}); s = rho0 / rho = "
                        f"{frame.rho0:.3f} / {x.rho:.3f} = {g.s:.3f} for a {shot} shot"),
        constraints_3d=(f"theta {g.theta_deg:.0f} deg from "
                        + ("the subject's front" if has_front else "the first view's side")
                        + f", phi {g.phi_deg:.0f} deg"),
    )
