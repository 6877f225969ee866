"""The object-noun table that instruction words and detection labels meet in."""

from photoagent.reasoning.parsing import subject_in_own_words
from photoagent.vocabulary import (
    canonical,
    label_id,
    object_mentions,
    same_object,
    with_article,
)


def nouns(text: str) -> list[str]:
    return [noun for _, _, noun in object_mentions(text)]


def test_synonyms_and_plurals_name_one_label():
    assert nouns("Shoot the teddies") == ["teddy bear"]
    assert nouns("a close-up of my mug beside the soda can") == ["cup", "can"]
    assert nouns("the two toys facing off") == ["doll"]
    assert same_object("doll#2", "figurines") and same_object("mug", "cups")
    assert canonical("Bookcases") == "shelf"


def test_longest_phrase_wins_and_order_is_kept():
    assert nouns("photograph the robot vacuum's cabin") == ["cleaning robot", "cabin"]
    assert nouns("a teddy bear, then a bear") == ["teddy bear", "teddy bear"]


def test_verbs_that_look_like_nouns_are_not_objects():
    assert nouns("Can you frame the cup from above?") == ["cup"]
    assert nouns("Please box in the duck") == ["duck"]
    assert nouns("centre the can") == ["can"]


def test_words_outside_the_table_name_nothing():
    assert nouns("a dramatic low-angle shot, rule of thirds") == []


def own_words(text: str) -> str | None:
    found = subject_in_own_words(text)
    return found[1] if found else None


def test_a_subject_outside_the_table_is_named_in_the_users_words():
    assert own_words("Take a full shot of the castle.") == "castle"
    assert own_words("Give the red tractor a close-up shot") == "red tractor"
    assert own_words("photograph grandma's old teapot from above") == "grandma's old teapot"
    assert own_words("Photograph the old lighthouse, low angle") == "old lighthouse"
    assert own_words("center the subject") is None  # names nothing
    assert own_words("a wide shot from the left") is None


def test_ids_are_built_from_the_label():
    assert label_id("grandma's old teapot") == "grandmas_old_teapot"
    assert label_id("Red Tractor") == "red_tractor" and label_id("teddies") == "teddy_bear"


def test_a_label_is_named_with_its_own_determiner_or_the():
    assert with_article("fox") == "the fox" and with_article("theatre") == "the theatre"
    assert with_article("grandma's vase") == "grandma's vase"
    assert with_article("My car") == "My car" and with_article("the castle") == "the castle"
