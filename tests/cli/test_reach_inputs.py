"""reach answers with the planner's clearance model: body and table (issue 18 item 4)."""

import json

import pytest
from cli_helpers import assert_clean_refusal, cli, in_tmp  # noqa: F401 (fixtures)


def test_a_point_inside_the_body_is_not_reachable(cli):
    code, out, err = cli(["reach", "0", "0", "0"])
    arms = json.loads(out)["arms"]
    assert code == 2 and "yumi_body" in err
    assert not any(a["reachable"] for a in arms)
    assert all("yumi_body" in a["blocked_by"] for a in arms)


def test_a_point_below_the_table_is_not_reachable(cli):
    code, out, _ = cli(["reach", "0.35", "0.15", "-0.2", "--upright"])
    assert code == 2
    assert not any(a["reachable"] for a in json.loads(out)["arms"])


def test_a_cup_on_the_table_is_reachable(cli):
    code, out, _ = cli(["reach", "0.35", "0.15", "0.05", "--upright"])
    assert code == 0
    assert all(a["reachable"] for a in json.loads(out)["arms"])


@pytest.mark.parametrize("xyz", [["nan", "0", "0"], ["1e300", "0", "0"]])
def test_non_finite_or_absurd_points_are_refused(cli, xyz):
    code, _, err = cli(["reach", *xyz])
    assert_clean_refusal(code, err, "finite")
