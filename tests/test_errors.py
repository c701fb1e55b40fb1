"""`lfg.errors.check_int`: the one integer check behind every count and size setting."""

import numpy as np
import pytest

from lfg.errors import LfgError, check_int
from lfg.game.config import GameConfig


@pytest.mark.parametrize("value", [1, 7, np.int64(3), np.int32(1)])
def test_integers_at_or_above_the_minimum_pass_as_ints(value):
    n = check_int(value, "games")
    assert n == int(value) and type(n) is int


@pytest.mark.parametrize("value", [0, -2, True, 2.0, "3", None])
def test_anything_else_names_the_field_and_the_minimum(value):
    with pytest.raises(LfgError, match=r"^games: must be an integer >= 1, got "):
        check_int(value, "games")


def test_the_minimum_is_the_callers():
    assert check_int(0, "wanderers", 0) == 0
    with pytest.raises(LfgError, match="wanderers: must be an integer >= 0, got -1"):
        check_int(-1, "wanderers", 0)


def test_a_setting_refuses_a_bool_count():
    # Before the shared check some settings took True as 1.
    with pytest.raises(LfgError, match="n_humans"):
        GameConfig(n_humans=True)


def test_a_numpy_count_is_stored_as_an_int():
    import json
    from dataclasses import asdict

    config = GameConfig(n_humans=np.int64(3), n_goals=np.int32(2))
    assert type(config.n_humans) is int and type(config.n_goals) is int
    assert config == GameConfig(n_humans=3, n_goals=2)
    json.dumps(asdict(config))  # serialises, as a plain int does
