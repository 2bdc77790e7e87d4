"""core/object_category.py: an object's furniture category from its name, size and tag."""

import pytest

from furniture_colorizer.core import object_category as oc
from furniture_colorizer.core import roles


@pytest.mark.parametrize("name, category", [
    # English, Spanish, French, German, Italian, Portuguese
    ("Chair", "chair"), ("silla_comedor", "chair"), ("Chaise", "chair"), ("Stuhl.001", "chair"),
    ("sedia", "chair"), ("cadeira", "chair"), ("bar stool", "chair"),
    ("Armchair", "armchair"), ("sillón", "armchair"), ("Fauteuil", "armchair"), ("Sessel", "armchair"),
    ("poltrona", "armchair"),
    ("Sofa", "sofa"), ("couch", "sofa"), ("Canapé", "sofa"), ("divano", "sofa"), ("sofá 3 plazas", "sofa"),
    ("Bed", "bed"), ("cama", "bed"), ("lit double", "bed"), ("letto", "bed"), ("Doppelbett", "bed"),
    ("Lamp", "lamp"), ("lampe", "lamp"), ("lámpara de mesa", "lamp"), ("Stehlampe", "lamp"),
    ("desklamp", "lamp"), ("floor lamp", "lamp"), ("bedside lamp", "lamp"), ("Lampe de chevet", "lamp"),
    ("Bookcase", "bookcase"), ("shelf", "bookcase"), ("estantería", "bookcase"), ("Wandregal", "bookcase"),
    ("wall shelf", "bookcase"),
    ("Wardrobe", "wardrobe"), ("armario", "wardrobe"), ("Kleiderschrank", "wardrobe"), ("armoire", "wardrobe"),
    ("Cabinet", "cabinet"), ("dresser", "cabinet"), ("cómoda", "cabinet"), ("Kommode", "cabinet"),
    ("Nightstand", "nightstand"), ("bedside table", "nightstand"), ("mesita de noche", "nightstand"),
    ("table de chevet", "nightstand"), ("Nachttisch", "nightstand"), ("comodino", "nightstand"),
    ("Desk", "desk"), ("escritorio", "desk"), ("Schreibtisch", "desk"), ("scrivania", "desk"),
    ("Coffee table", "coffee_table"), ("mesa de centro", "coffee_table"), ("table basse", "coffee_table"),
    ("Couchtisch", "coffee_table"),
    ("Side table", "side_table"), ("end table", "side_table"), ("mesa auxiliar", "side_table"),
    ("Dining table", "dining_table"), ("Esstisch", "dining_table"),
    ("Rug", "rug"), ("carpet", "rug"), ("tatami_mat", "rug"), ("alfombra", "rug"), ("Teppich", "rug"),
    ("Curtain", "curtain"), ("cortina", "curtain"), ("rideau", "curtain"), ("Vorhang", "curtain"),
    ("TV stand", "tv_stand"), ("mueble tv", "tv_stand"),
    ("Wall Back", "wall"), ("pared", "wall"), ("mur", "wall"), ("Floor", "floor"), ("suelo", "floor"),
    ("Fußboden", "floor"),
])
def test_names_in_several_languages(name, category):
    assert oc.guess_category(name) == category


@pytest.mark.parametrize("name", ["Cube", "Mesh.004", "", "Object", "little thing", "Split", "camera rig"])
def test_names_that_say_nothing(name):
    guess = oc.guess(name)
    assert guess.category is None and guess.source == "none"


def test_short_keywords_must_be_whole_words():
    # "lit" (bed), "mur" (wall) and "rug" are no prefixes of other words.
    assert oc.guess_category("little") is None
    assert oc.guess_category("mural") is None
    assert oc.guess_category("rugby ball") is None
    assert oc.guess_category("lits jumeaux") == "bed"


def test_implausible_dimensions_refuse_the_name():
    # A 0.45 m tall box 2 m wide is not a chair.
    guess = oc.guess("Chair", (2.0, 0.9, 0.45))
    assert guess.category is None and "chair" in guess.reason and "0.45 m tall" in guess.reason
    assert oc.guess_category("Chair", (0.5, 0.55, 0.9)) == "chair"
    assert oc.guess_category("Sofa", (0.4, 0.4, 0.4)) is None   # too small for a sofa
    assert oc.guess_category("Lamp", (3.0, 3.0, 0.1)) is None   # a lamp three metres wide
    assert oc.guess_category("Rug", (2.0, 1.4, 0.9)) is None    # a rug 0.9 m thick
    assert oc.guess_category("Wardrobe", (1.0, 0.6, 0.5)) is None
    assert oc.guess_category("Wall", (4.0, 0.1, 2.6)) == "wall"
    assert oc.guess_category("Wall", (1.0, 1.0, 1.0)) is None


def test_a_bare_table_is_placed_by_its_size():
    assert oc.guess_category("Table", (1.6, 0.9, 0.75)) == "dining_table"
    assert oc.guess_category("Table", (1.1, 0.6, 0.4)) == "coffee_table"
    assert oc.guess_category("mesa", (0.5, 0.5, 0.55)) == "side_table"
    assert oc.guess_category("Tisch", None) == "dining_table"
    assert oc.guess_category("table", (3.0, 3.0, 3.0)) is None


def test_next_reading_when_the_first_does_not_fit():
    # The head noun first ("bed lamp" is a lamp), the other word when the size says no.
    assert oc.guess_category("Bed lamp", (0.2, 0.2, 0.4)) == "lamp"
    assert oc.guess_category("Bed lamp", (2.0, 1.6, 0.5)) == "bed"
    assert oc.guess_category("Sofa bed", (2.0, 0.9, 0.85)) == "bed"
    assert oc.guess_category("Sofa bed", (2.0, 0.9, 2.9)) is None
    assert oc.guess_category("chair table", (1.5, 0.9, 0.74)) == "dining_table"


def test_the_tag_wins_and_must_be_a_category():
    assert oc.guess("Cube", (2, 2, 2), tag="sofa") == oc.Guess("sofa", "tag", "tagged sofa")
    assert oc.guess_category("Chair", (2.0, 0.9, 0.45), tag="coffee_table") == "coffee_table"
    assert oc.guess_category("Chair", None, tag="spaceship") == "chair"
    assert oc.guess_category("Chair", None, tag=3) == "chair"


def test_thin_planes_are_surfaces_whatever_their_name():
    assert oc.guess("Plane", (4.0, 3.5, 0.0)).category == "floor"
    assert oc.guess("Plane.001", (0.0, 3.5, 2.6)).category == "wall"
    assert oc.guess_category("Plane", (0.5, 0.5, 0.0)) is None


def test_every_guess_is_a_known_category_and_every_category_has_words_and_sizes():
    assert set(oc.KEYWORDS) == set(roles.NAMES) == set(oc.SIZES)
    for name in ("Sofa", "mesa", "Plane", "lit", "Stehlampe"):
        category = oc.guess_category(name)
        assert category is None or category in roles.BY_NAME


def test_bad_dimensions_are_ignored():
    assert oc.guess_category("Chair", (float("nan"), 1, 1)) == "chair"
    assert oc.guess_category("Chair", ("a", 1, 1)) == "chair"
    assert oc.guess_category("Chair", (1, 2)) == "chair"


def test_base_name_drops_blender_duplicate_suffix():
    assert oc.base_name("Chair.001") == "Chair"
    assert oc.base_name("Chair.1") == "Chair.1"
