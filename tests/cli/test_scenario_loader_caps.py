"""The scenario loader's guards (shared with brew): size and nesting caps, not a RecursionError."""

import pytest

from lattebot.task.scenario import MAX_NESTING, ScenarioError, load_scenario, parse_scenario


def test_five_thousand_deep_array_is_refused_by_its_cap():
    with pytest.raises(ScenarioError, match=f"{MAX_NESTING} deep"):
        parse_scenario("milk_ml = " + "[" * 5000 + "]" * 5000)


def test_brackets_in_strings_and_comments_do_not_count():
    text = 'pattern = "heart" # [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\nspeed = 0.5\n'
    assert parse_scenario(text).speed == 0.5


def test_an_endless_scenario_file_is_capped():
    with pytest.raises(ScenarioError, match="MiB cap"):
        load_scenario("/dev/zero")
