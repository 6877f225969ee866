"""Reading instructions (issue 21): negation, numbers with units, conflicts, relations,
words that look like photo words but belong to a noun, and an honest refusal. The
planner tests (test_planner.py) check what the slots become in a scene."""

from __future__ import annotations

import numpy as np
import pytest

from photoagent.errors import InputError
from photoagent.geometry import camera_center
from photoagent.reasoning.offline import plan
from photoagent.reasoning.parsing import read
from tests.test_planner import solved_pose, table  # noqa: F401  (a fixture)


def values(text: str) -> dict[str, object]:
    return {slot: f.value for slot, f in read(text).slots.items()}


def test_a_negation_rules_out_what_follows_it_in_its_clause():
    r = read("Take the teddy bear, not from above, from the side")
    assert [f.value for f in r.excluded["phi_deg"]] == [90.0]
    assert "phi_deg" not in r.slots and r.slots["theta_deg"].value == "profile"
    r = read("Instead of a close-up, give me a wide shot of the cup")
    assert r.slots["shot"].value == "wide" and r.excluded["shot"][0].value == "close-up"


def test_a_ruled_out_default_takes_the_nearest_other_view(table):  # noqa: F811
    p = plan("Photograph the teddy bear, just not from the front", table)
    assert abs(p.g.theta_deg) > 20  # the teddy faces +y: its front is the default
    assert any("ruled out" in n for n in p.notes)


def test_numbers_with_units_fill_their_slots_and_the_rest_are_reported():
    assert values("Shoot the cup from 30 degrees above") == {"phi_deg": 30.0}
    assert values("Shoot the cup from 20\u00b0 below") == {"phi_deg": -20.0}
    # the viewer's left is the subject's right: theta < 0; its own left: theta > 0
    assert values("the cup from 45 degrees to the left") == {"theta_deg": -45.0}
    assert values("the cup from 45 degrees to its left") == {"theta_deg": 45.0}
    r = read("Take the mug from 2 m away so it fills 40% of the frame")
    assert r.distance_m.value == pytest.approx(2.0) and r.fill.value == pytest.approx(0.4)
    assert read("the vase from three feet").distance_m.value == pytest.approx(0.9144)
    assert read("the vase from 50 cm").distance_m.value == pytest.approx(0.5)
    r = read("the vase with a 35 mm lens")
    assert r.distance_m is None and r.unplaced_numbers == ["35 mm (a lens: the camera's is "
                                                           "fixed)"]


def test_conflicting_words_are_reported_and_the_first_kept():
    r = read("Photograph the can from above and from below")
    assert r.slots["phi_deg"].value == 90.0
    assert len(r.conflicts) == 1 and r.conflicts[0].startswith("phi_deg")
    assert read("Centre the lamp in the top-left corner").conflicts[0].startswith("place")


def test_a_compound_shot_size_is_one_shot_not_the_first_word():
    assert values("A medium close-up of the woman") == {"shot": "medium close-up"}
    assert values("Put the vase on the left third") == {}  # a placement, bound later
    assert [p.value for p in read("Put the vase on the left third").placements] == [
        "left third"]


def test_adjectives_of_nouns_and_locatives_set_no_slot():
    r = read("Photograph the low table")
    assert r.slots == {} and [m.noun for m in r.mentions] == ["table"]
    assert [m.words for m in read("Photograph my close friend").mentions] == ["close friend"]
    assert "shot" not in values("Take a photo of the cat sitting close to the window")
    assert values("Take the back door from directly overhead") == {"phi_deg": 90.0}
    assert values("A bird's-eye view of the model railway") == {"phi_deg": 90.0}


def test_relations_between_objects_are_no_viewpoint():
    r = read("Photograph the cup in front of the can")
    assert r.slots == {} and [(x.kind, x.subject.noun, x.other.noun) for x in r.relations] \
        == [("in_front_of", "cup", "can")]
    kinds = {text: [x.kind for x in read(text).relations] for text in (
        "the laptop over the man's shoulder", "the dog with the house in the background",
        "the cup and the can side by side", "the mug behind the bottle")}
    assert kinds == {"the laptop over the man's shoulder": ["over_shoulder"],
                     "the dog with the house in the background": ["in_background"],
                     "the cup and the can side by side": ["side_by_side"],
                     "the mug behind the bottle": ["behind"]}
    # seen over someone's shoulder, the thing is the subject whichever comes first
    assert [m.noun for m in read("Over the man's shoulder, the laptop").principal()][0] \
        == "laptop"
    assert [x.kind for x in read("the bicycle, with the dog in the background").relations] \
        == ["in_background"]


def test_in_front_of_puts_the_camera_on_the_subjects_side_with_both_in_frame(table):  # noqa: F811
    p = plan("Photograph the cup in front of the can", table)
    eye = camera_center(solved_pose(p, table))
    cup, can = (np.array(o.center_world) for o in table.objects[1:3])
    assert np.linalg.norm(eye - cup) < np.linalg.norm(eye - can) - 0.2
    assert "can_1" in p.criteria.in_frame
    p = plan("Photograph the cup behind the can", table)
    eye = camera_center(solved_pose(p, table))
    assert np.linalg.norm(eye - can) < np.linalg.norm(eye - cup) - 0.2


def test_unicode_dashes_and_accents_read_as_ascii():
    assert values("Close\u2011up of the teddy bear") == {"shot": "close-up"}
    assert [m.words for m in read("A wide shot of the ch\u00e2teau").mentions] == ["chateau"]


def test_an_instruction_with_no_usable_meaning_is_refused_with_its_words(table):  # noqa: F811
    with pytest.raises(InputError, match="pop"):
        plan("Make it pop", table)
    assert plan("Take a photo", table).anchor  # plain, and usable: the defaults
    # A named object beside words not understood, and nothing asking for a photo: what is
    # asked of it is unknown, so no default photo of it.
    with pytest.raises(InputError, match=r"not understood: wow; named: lamp\)"):
        plan("Wow me with the lamp", table)
    sofa = read("Make the sofa pop")
    assert [m.words for m in sofa.mentions] == ["sofa"] and sofa.unknown == ["pop"]
    assert not sofa.usable()
    assert read("Photograph the lamp for my catalogue").usable()  # a photo, asked for
    assert read("the lamp").usable()  # every word read


def test_a_noun_phrase_names_one_thing_by_its_last_word():
    bin_, = read("Get the mug standing behind the bread bin.").relations
    assert (bin_.kind, bin_.subject.words, bin_.other.words) == ("behind", "mug", "bread bin")
    assert bin_.other.noun == "tray" and not bin_.other.own_words  # a bread bin is a bin
    train, = read("A bird's-eye shot of the toy train.").mentions
    assert (train.words, train.own_words) == ("toy train", True)  # not a toy
    assert [m.words for m in read("A close-up of grandma's old teapot").mentions] == [
        "grandma's old teapot"]
    assert [m.words for m in read("Shoot the sm\u00f8rrebr\u00f8d from above").mentions] == [
        "sm\u00f8rrebr\u00f8d"]  # no ASCII form: whole, not cut at its first letter
    boat = read("Leave lots of negative space above the little boat.")
    assert [m.words for m in boat.mentions] == ["little boat"]
    assert [p.value for p in boat.placements] == ["bottom"]


def test_notes_name_things_without_articles_and_imperatives_name_none():
    notes = read("Teapot on the left, cup on the right.")
    assert {notes.owner(p).words: p.value for p in notes.placements} == {
        "teapot": "left", "cup": "right"}
    step = read("Step around to my left and shoot the fountain.")
    assert [m.words for m in step.mentions] == ["fountain"]
    assert step.slots["theta_deg"].value == -90.0  # the viewer's left
    assert [m.words for m in read("A photo of grandma and grandpa side by side.").mentions
            ] == ["grandma", "grandpa"]


def test_where_the_camera_goes_is_not_the_subject():
    tree = read("Put the camera on the floor and look up at the Christmas tree.")
    assert [m.words for m in tree.principal()] == ["christmas tree", "floor"]
    grounds = read("The window in the background, the vase in the foreground.")
    assert [m.words for m in grounds.principal()] == ["vase", "window"]
    relation, = grounds.relations
    assert (relation.kind, relation.subject.words) == ("in_background", "vase")
