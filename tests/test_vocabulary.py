"""The object-noun table that instruction words and detection labels meet in."""

from photoagent.vocabulary import canonical, object_mentions, same_object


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
